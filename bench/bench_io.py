"""Writing gaze data: ``eyeviewer simulate`` against the simulation alone.

Prints, side by side in one run, the in-process simulation time
(``eyeviewer.sim.simulate`` in a fresh interpreter, timed inside it, imports
excluded) and the wall time of the ``eyeviewer simulate`` command (a
subprocess, start-up included) for each format, with each process's peak
memory (``ru_maxrss`` of the child, from ``os.wait4``) and the ratio of the
command's time to the simulation's.  Medians of ``--repeats`` runs, interleaved
so that machine load hits all alike.  The goal (issue 13): the command within
2x of the simulation, at a memory that does not grow with the duration.

    python bench/bench_io.py [--duration 3600] [--repeats 3] [--formats bids,csv,asc]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SIM = ("import sys, time\nfrom eyeviewer.sim import simulate\nt = time.perf_counter()\n"
       "rec = simulate(float(sys.argv[1]), seed=1)\nprint(time.perf_counter() - t, len(rec))")
CLI = "import sys; from eyeviewer.cli import main; sys.exit(main(sys.argv[1:]))"


def _run(cmd: list[str], env: dict[str, str]) -> tuple[float, float, str]:
    """(wall s, peak RSS MB, stdout) of one child process."""
    t = time.perf_counter()
    p = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    out, err = p.stdout.read(), p.stderr.read()    # type: ignore[union-attr]
    _, status, usage = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t
    p.returncode = os.waitstatus_to_exitcode(status)
    if p.returncode:
        raise SystemExit(f"{' '.join(cmd)} failed: {err.decode().strip()}")
    rss_mb = usage.ru_maxrss / 1024 if sys.platform != "darwin" else usage.ru_maxrss / 2**20
    return wall, rss_mb, out.decode()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=3600.0,
                    help="simulated seconds (default 3600)")
    ap.add_argument("--repeats", type=int, default=3, help="runs of each (default 3)")
    ap.add_argument("--formats", default="bids,csv,asc", help="default bids,csv,asc")
    a = ap.parse_args()
    formats = a.formats.split(",")
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    sim_s: list[float] = []
    sim_mb: list[float] = []
    cli: dict[str, tuple[list[float], list[float], list[int]]] = {f: ([], [], []) for f in formats}
    n = 0
    with tempfile.TemporaryDirectory(prefix="bench_io_") as tmp:
        for _ in range(a.repeats):
            _, mb, out = _run([sys.executable, "-c", SIM, str(a.duration)], env)
            s, count = out.split()
            sim_s.append(float(s))
            sim_mb.append(mb)
            n = int(count)
            for f in formats:
                folder = Path(tmp) / f
                wall, mb, _ = _run([sys.executable, "-c", CLI, "simulate", "--duration",
                                    str(a.duration), "--out", str(folder), "--format", f,
                                    "--overwrite"], env)
                size = sum(p.stat().st_size for p in folder.iterdir())
                cli[f][0].append(wall)
                cli[f][1].append(mb)
                cli[f][2].append(size)
    base = statistics.median(sim_s)
    print(f"{a.duration:g} s simulated ({n} samples), medians of {a.repeats} runs, "
          f"{os.cpu_count()} CPUs")
    print(f"{'':34} {'time s':>8} {'peak MB':>8} {'output MB':>10} {'ratio':>6}")
    print(f"{'simulate() in-process (batch)':34} {base:8.2f} {statistics.median(sim_mb):8.0f} "
          f"{'':>10} {1.0:6.2f}")
    for f in formats:
        t, mb, size = (statistics.median(v) for v in cli[f])
        print(f"{'eyeviewer simulate --format ' + f:34} {t:8.2f} {mb:8.0f} {size / 1e6:10.1f} "
              f"{t / base:6.2f}")


if __name__ == "__main__":
    main()
