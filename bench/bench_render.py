"""Renderer and export benchmark (software GL: Mesa llvmpipe through EGL).

Measured side by side in one run:

1. off-screen render + readback at 1280x720 (frames/s; median of repeated runs),
   target >= 60 frames/s;
2. the whole export pipeline (simulate, render, read back, encode H.264 in the
   writer thread) against encoding the same, pre-rendered frames alone,
   target: export time <= 1.3x the encode-only time.

Usage: ``python bench/bench_render.py [--size 1280x720] [--frames 60] [--repeat 5]
[--export-frames 150] [--export-repeat 3]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from eyeviewer.io import video  # noqa: E402
from eyeviewer.render import OffscreenRenderer, read_rgb  # noqa: E402
from eyeviewer.sim import Params, Simulator  # noqa: E402


def _spin(n: int) -> int:
    s = 0
    for i in range(n):
        s += i
    return s


def parallel_capacity(n: int = 4_000_000) -> float:
    """How many CPUs this run really gets now (2 = both cores of a free 2-core box).

    Times one pure-Python spin alone and then one per CPU in parallel processes;
    other work on a shared machine lowers the figure, and every timing below with it.
    """
    import multiprocessing as mp
    k = os.cpu_count() or 1
    t0 = time.perf_counter()
    _spin(n)
    one = time.perf_counter() - t0
    with mp.Pool(k) as pool:
        pool.map(_spin, [1000] * k)            # start the workers first
        t0 = time.perf_counter()
        pool.map(_spin, [n] * k)
        par = time.perf_counter() - t0
    return k * one / par


def states(n: int, fps: int, seed: int = 0) -> list:
    sim = Simulator(Params(), seed=seed)
    return list(video.iter_states(sim, n, fps))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--fps", type=int, default=30)
    ap.add_argument("--export-frames", type=int, default=150, help="frames in the export test")
    ap.add_argument("--export-repeat", type=int, default=3)
    a = ap.parse_args()
    w, h = (int(v) for v in a.size.split("x"))
    seq = states(a.frames, a.fps)

    with OffscreenRenderer((w, h)) as r:
        print(f"GL renderer: {r.ctx.info['GL_RENDERER']}; {os.cpu_count()} CPUs, of which "
              f"{parallel_capacity():.2f} free now; load average {os.getloadavg()[0]:.2f}")
        for s in seq[:5]:                      # warm-up: shader variants, caches
            r.render(s)
        runs = []
        for _ in range(a.repeat):
            t0 = time.perf_counter()
            for s in seq:
                r.render(s)
            runs.append((time.perf_counter() - t0) / len(seq))
        fps = 1.0 / statistics.median(runs)
        print(f"render + readback {w}x{h}: {fps:6.1f} frames/s (median of {a.repeat} runs of "
              f"{len(seq)} frames; best {1 / min(runs):.1f}, worst {1 / max(runs):.1f}); "
              f"target >= 60: {'OK' if fps >= 60 else 'MISSED'}")
        # for comparison: every frame drawn and read back whole (no reuse of the
        # last frame: what a target shared with other drawing gets)
        full = []
        for _ in range(a.repeat):
            t0 = time.perf_counter()
            for s in seq:
                r.renderer.render(s, r.fbo)
                read_rgb(r.fbo)
            full.append((time.perf_counter() - t0) / len(seq))
        print(f"  (whole frames, no reuse: {1.0 / statistics.median(full):6.1f} frames/s)")

    n_exp = a.export_frames
    seq = states(n_exp, a.fps)
    with OffscreenRenderer((w, h)) as r:
        frames = [r.render(s) for s in seq]
    enc, exp, steady = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(a.export_repeat):
            out = Path(tmp) / f"enc{k}.mp4"
            t0 = time.perf_counter()
            video.export_frames(iter(frames), out, "mp4", (w, h), a.fps, len(frames))
            enc.append(time.perf_counter() - t0)

            # the whole export as `eyeviewer export` runs it: set-up, simulate,
            # render, read back, encode in the writer thread
            out = Path(tmp) / f"exp{k}.mp4"
            t0 = time.perf_counter()
            sim = Simulator(Params(), seed=0)
            with OffscreenRenderer((w, h)) as r:
                t1 = time.perf_counter()
                gen = (r.render(s) for s in video.iter_states(sim, n_exp, a.fps))
                video.export_frames(gen, out, "mp4", (w, h), a.fps, n_exp)
                t2 = time.perf_counter()
            exp.append(t2 - t0)
            steady.append(t2 - t1)
    e, x, xs = statistics.median(enc), statistics.median(exp), statistics.median(steady)
    print(f"encode only ({n_exp} frames {w}x{h}, libx264 {video.H264_OPTIONS}): {e:6.2f} s "
          f"({n_exp / e:5.1f} frames/s)")
    print(f"whole export (set-up + simulate + render + encode, overlapped): {x:6.2f} s "
          f"({n_exp / x:5.1f} frames/s); without the {x - xs:.2f} s GL set-up: {xs:6.2f} s")
    print(f"export / encode-only = {x / e:4.2f}x (steady state {xs / e:4.2f}x); target <= 1.3x: "
          f"{'OK' if x / e <= 1.3 else 'MISSED'}  (medians of {a.export_repeat} runs; "
          f"CPUs free now {parallel_capacity():.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
