"""Start-up time of the command line, against ``python -c "import numpy"``.

Prints the median wall time of each command (run as subprocesses, ``--repeats``
times each, interleaved so that machine load hits all alike) and its ratio to
the numpy import.  The goal (issue 13): ``--help``, ``presets`` and
``--version`` within 1.5x of importing numpy.

    python bench/bench_startup.py [--repeats 15]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CLI = "import sys; from eyeviewer.cli import main; sys.exit(main(sys.argv[1:]))"
COMMANDS = {
    'python -c "import numpy"': [sys.executable, "-c", "import numpy"],
    "eyeviewer --help": [sys.executable, "-c", CLI, "--help"],
    "eyeviewer presets": [sys.executable, "-c", CLI, "presets"],
    "eyeviewer --version": [sys.executable, "-c", CLI, "--version"],
    "eyeviewer simulate --help": [sys.executable, "-c", CLI, "simulate", "--help"],
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=15, help="runs per command (default 15)")
    a = ap.parse_args()
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    times: dict[str, list[float]] = {k: [] for k in COMMANDS}
    for _ in range(a.repeats):
        for name, cmd in COMMANDS.items():
            t = time.perf_counter()
            # cwd: ``python -c`` puts the working folder ahead of PYTHONPATH
            subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, check=True, cwd=ROOT)
            times[name].append(time.perf_counter() - t)
    base = statistics.median(times['python -c "import numpy"'])
    print(f"{'command':<28} {'median s':>9} {'ratio':>6}   ({a.repeats} runs each, "
          f"{os.cpu_count()} CPUs)")
    for name, ts in times.items():
        m = statistics.median(ts)
        print(f"{name:<28} {m:9.3f} {m / base:6.2f}")


if __name__ == "__main__":
    main()
