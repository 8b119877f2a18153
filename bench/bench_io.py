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
                             [--compare ../an-earlier-checkout]
"""

from __future__ import annotations

import argparse
import os
import shutil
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


def _run(cmd: list[str], env: dict[str, str], cwd: str) -> tuple[float, float, float, str]:
    """(wall s, CPU s, peak RSS MB, stdout) of one child process.

    ``cwd`` is a neutral folder: ``python -c`` puts the working folder first on
    the path, ahead of PYTHONPATH.
    """
    t = time.perf_counter()
    p = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=cwd)
    out, err = p.stdout.read(), p.stderr.read()    # type: ignore[union-attr]
    _, status, usage = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t
    p.returncode = os.waitstatus_to_exitcode(status)
    if p.returncode:
        raise SystemExit(f"{' '.join(cmd)} failed: {err.decode().strip()}")
    rss_mb = usage.ru_maxrss / 1024 if sys.platform != "darwin" else usage.ru_maxrss / 2**20
    return wall, usage.ru_utime + usage.ru_stime, rss_mb, out.decode()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=3600.0,
                    help="simulated seconds (default 3600)")
    ap.add_argument("--repeats", type=int, default=3, help="runs of each (default 3)")
    ap.add_argument("--formats", default="bids,csv,asc", help="default bids,csv,asc")
    ap.add_argument("--compare", metavar="CHECKOUT",
                    help="also run the command of another checkout of eyeviewer (an earlier "
                         "version), in the same rounds")
    a = ap.parse_args()
    formats = a.formats.split(",")
    trees = {"": ROOT} | ({" (compare)": Path(a.compare).resolve()} if a.compare else {})
    envs = {k: dict(os.environ, PYTHONPATH=str(root) + os.pathsep
                    + os.environ.get("PYTHONPATH", "")) for k, root in trees.items()}
    sim: list[tuple[float, float, float]] = []
    cli: dict[str, list[tuple[float, float, float, float]]] = {
        f + k: [] for k in trees for f in formats}
    n = 0
    with tempfile.TemporaryDirectory(prefix="bench_io_") as tmp:
        for _ in range(a.repeats):
            _, cpu, mb, out = _run([sys.executable, "-c", SIM, str(a.duration)], envs[""], tmp)
            s, count = out.split()
            sim.append((float(s), cpu, mb))
            n = int(count)
            for k, env in envs.items():
                for f in formats:
                    folder = Path(tmp) / (f + k.strip(" ()"))
                    argv = ["simulate", "--duration", str(a.duration), "--out", str(folder),
                            "--format", f] + ([] if k else ["--overwrite"])
                    if k:
                        shutil.rmtree(folder, ignore_errors=True)
                    wall, cpu, mb, _ = _run([sys.executable, "-c", CLI, *argv], env, tmp)
                    size = sum(p.stat().st_size for p in folder.iterdir())
                    cli[f + k].append((wall, cpu, mb, size))
    base = statistics.median(r[0] for r in sim)
    print(f"{a.duration:g} s simulated ({n} samples), medians of {a.repeats} runs, "
          f"{os.cpu_count()} CPUs, load average before the last run "
          f"{os.getloadavg()[0]:.1f}")
    print(f"{'':44} {'time s':>7} {'CPU s':>7} {'peak MB':>8} {'output MB':>10} {'ratio':>6}")
    print(f"{'simulate() in-process (batch)':44} {base:7.2f} "
          f"{statistics.median(r[1] for r in sim):7.2f} "
          f"{statistics.median(r[2] for r in sim):8.0f} {'':>10} {1.0:6.2f}")
    for name, rows in cli.items():
        t, cpu, mb, size = (statistics.median(r[i] for r in rows) for i in range(4))
        print(f"{'eyeviewer simulate --format ' + name:44} {t:7.2f} {cpu:7.2f} {mb:8.0f} "
              f"{size / 1e6:10.1f} {t / base:6.2f}")
    print("time: wall time of the command (start-up included) or of the simulate() call "
          "(imports excluded); CPU: user + system time of the whole process; ratio: time / "
          "the simulate() call's time")


if __name__ == "__main__":
    main()
