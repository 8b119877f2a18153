"""Renderer and export benchmark (software GL: Mesa llvmpipe through EGL).

Measured side by side in one run:

1. off-screen render + readback at 1280x720 (frames/s; median of repeated runs),
   target >= 60 frames/s;
2. the whole export pipeline (simulate, render, read back, encode H.264 in the
   writer thread) against encoding the same, pre-rendered frames alone,
   target: export time <= 1.3x the encode-only time.

Usage: ``python bench/bench_render.py [--size 1280x720] [--frames 60] [--repeat 5]
[--export-frames 150] [--export-repeat 5]``
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from eyeviewer.io import video
from eyeviewer.pipelines import export as export_pipeline
from eyeviewer.render import OffscreenRenderer, read_rgb
from eyeviewer.sim import Params, Simulator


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


def child_export(size: tuple[int, int], fps: int, n_exp: int, export_first: bool
                 ) -> dict[str, float]:
    """In a fresh process: the whole export as `eyeviewer export` runs it (after the
    imports) and encoding the same frames alone (seconds), in the order given."""
    w, h = size
    out: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        # set-up, paid once per export: GL context, textures, meshes, programs,
        # the first frame's shader compilation and static-skin cache, the encoder
        # library's import
        t0 = time.perf_counter()
        r = OffscreenRenderer((w, h))
        r.render(states(1, fps)[0])
        import av  # noqa: F401
        out["setup"] = time.perf_counter() - t0

        def export() -> None:
            # simulate, render, read back, convert what changed to yuv420p, encode
            # in the writer thread: the export's steady state (its throughput)
            t1, c1 = time.perf_counter(), _cpu()
            sim = Simulator(Params(), seed=0)
            gen = video.rendered_frames(r, video.iter_states(sim, n_exp, fps), "mp4")
            video.export_frames(gen, Path(tmp) / "exp.mp4", "mp4", (w, h), fps, n_exp)
            out["export"], out["export_cpu"] = time.perf_counter() - t1, _cpu() - c1

        def encode_only() -> None:
            frames = [r.render(s) for s in states(n_exp, fps)]
            yuv = video.Yuv420Frames((w, h))
            planes = [yuv(f, None) for f in frames]
            t1, c1 = time.perf_counter(), _cpu()
            video.export_frames(iter(frames), Path(tmp) / "enc.mp4", "mp4", (w, h), fps, n_exp)
            out["encode"], out["encode_cpu"] = time.perf_counter() - t1, _cpu() - c1
            # the encoder's own share: the same frames already converted to yuv420p
            t1 = time.perf_counter()
            video.export_frames(iter(planes), Path(tmp) / "x264.mp4", "mp4", (w, h), fps, n_exp)
            out["x264"] = time.perf_counter() - t1

        for step in ((export, encode_only) if export_first else (encode_only, export)):
            step()
        r.release()
    return out


def _cpu() -> float:
    """CPU seconds used by this process so far (all threads) and by its children
    that have ended (the encoder's ffmpeg process)."""
    return sum(r.ru_utime + r.ru_stime for r in (resource.getrusage(resource.RUSAGE_SELF),
                                                 resource.getrusage(resource.RUSAGE_CHILDREN)))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--fps", type=int, default=30)
    ap.add_argument("--export-frames", type=int, default=150, help="frames in the export test")
    ap.add_argument("--export-repeat", type=int, default=5)
    ap.add_argument("--child-export", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--export-first", type=int, default=1, help=argparse.SUPPRESS)
    a = ap.parse_args()
    w, h = (int(v) for v in a.size.split("x"))
    if a.child_export:
        print(json.dumps(child_export((w, h), a.fps, a.export_frames, bool(a.export_first))))
        return 0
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

    # the export in fresh processes: llvmpipe reads its thread count once, at the
    # first GL context, and `eyeviewer export` sets it (export_pipeline.EXPORT_ENV)
    runs = {}
    configs = [("as `eyeviewer export` runs it " + " ".join(f"{k}={v}" for k, v in
                                                       export_pipeline.EXPORT_ENV.items()), True),
               ("with llvmpipe's thread pool (" + ", ".join(export_pipeline.EXPORT_ENV) + " unset)",
                False)]
    for k in range(a.export_repeat):          # interleaved: the machine's speed drifts
        for name, export_env in configs:
            env = {key: v for key, v in os.environ.items() if key not in export_pipeline.EXPORT_ENV}
            if export_env:
                export_pipeline.apply_export_env(env)
            # (the order within a process alternates: no bias from going first)
            cmd = [sys.executable, __file__, "--child-export", "--size", a.size,
                   "--fps", str(a.fps), "--export-frames", str(a.export_frames),
                   "--export-first", str(k % 2)]
            out = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True)
            runs.setdefault(name, []).append(json.loads(out.stdout.splitlines()[-1]))
    n_exp = a.export_frames
    print(f"export of {n_exp} frames {w}x{h} against encoding the same frames alone "
          f"(libx264 {video.H264_OPTIONS}), each pair in one fresh process; medians of "
          f"{a.export_repeat} runs:")
    for name, rs in runs.items():
        med = {key: statistics.median(r[key] for r in rs) for key in rs[0]}
        ratios = sorted(r["export"] / r["encode"] for r in rs)
        ratio = statistics.median(ratios)
        cold = statistics.median((r["setup"] + r["export"]) / r["encode"] for r in rs)
        print(f"  {name}:\n"
              f"    encode only (RGB frames) {med['encode']:5.2f} s; export (simulate + render "
              f"+ encode, overlapped) {med['export']:5.2f} s: export / encode-only = "
              f"{ratio:4.2f}x ({ratios[0]:4.2f}-{ratios[-1]:4.2f}); target <= 1.3x: "
              f"{'OK' if ratio <= 1.3 else 'MISSED'}\n"
              f"    with the export's one-time set-up ({med['setup']:4.2f} s: GL context, "
              f"textures, programs, first frame, import av): {cold:4.2f}x\n"
              f"    frames given as yuv420p (no colour conversion): encode only "
              f"{med['x264']:5.2f} s; export / that = "
              f"{statistics.median(r['export'] / r['x264'] for r in rs):4.2f}x\n"
              f"    CPU time: encode only {med['encode_cpu']:5.2f} s, export "
              f"{med['export_cpu']:5.2f} s ({med['export_cpu'] / med['export']:4.2f} of the "
              f"{os.cpu_count()} CPUs busy)")
    print(f"  (CPUs free now {parallel_capacity():.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
