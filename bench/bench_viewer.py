"""Benchmark of the interactive viewer: the real window under a real X server.

Run:  xvfb-run -a -s "-screen 0 1280x720x24" python bench/bench_viewer.py [--frames 600]
      [--compare] [--no-panels] [--vsync]

Opens the viewer at 1280x720 with the panels and live plots, a moving look
point (random source), draws warm-up frames and then ``--frames`` timed frames
with the wall clock, and prints the median / p95 frame time, the frame rate,
and the median time of each stage (sim tick, eye rendering, imgui build, imgui
draw, swap).  The target is >= 60 frames/s on Mesa llvmpipe with 2 cores.
Not a test: it prints, it does not assert.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=600)
    ap.add_argument("--warmup", type=int, default=60)
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--compare", action="store_true", help="two eye pairs side by side")
    ap.add_argument("--no-panels", action="store_true", help="F1: panels and plots hidden")
    ap.add_argument("--vsync", action="store_true", help="swap interval 1 (default 0: unthrottled)")
    ap.add_argument("--source", default="random")
    ap.add_argument("--scale", type=float, default=1.0,
                    help="eyes' internal resolution (default 1, as the viewer: straight "
                         "into the window; below 1: off-screen and scaled up)")
    args = ap.parse_args()

    from eyeviewer.app.viewer import display_problem
    why = display_problem()
    if why:
        print(f"bench_viewer: no display ({why}); run under xvfb-run -a", file=sys.stderr)
        return 2
    import glfw

    from eyeviewer.app import state as st
    from eyeviewer.app.window import STAGES, close_window, draw_frame, open_window
    from eyeviewer.sim import Params
    from eyeviewer.source_spec import make_source

    w, h = (int(v) for v in args.size.split("x"))
    app = st.make_app_state(Params(), make_source(args.source), seed=0,
                            compare=args.compare, clock=st.WallClock())
    app.show_panels = not args.no_panels
    gui = open_window(app, (w, h), vsync=args.vsync)
    app.render_scale = args.scale
    try:
        for _ in range(args.warmup):
            glfw.poll_events()
            draw_frame(gui, app)
        for d in gui.stage_ms.values():
            d.clear()
        app.frame_ms.clear()
        gui.work_ms.clear()
        t0 = time.perf_counter()
        for _ in range(args.frames):
            glfw.poll_events()
            draw_frame(gui, app)
        wall = time.perf_counter() - t0
        info = gui.ctx.info
        sim_s = app.t_ns / 1e9
        scale = app.render_scale
    finally:
        close_window(gui)
        glfw.terminate()
    fr = sorted(app.frame_ms)
    med = statistics.median(fr)
    p95 = fr[int(0.95 * (len(fr) - 1))]
    print(f"renderer: {info['GL_RENDERER']}  cores: {os.cpu_count()}  window: {w}x{h}  "
          f"panels: {not args.no_panels}  compare: {args.compare}  vsync: {args.vsync}")
    print(f"frames: {args.frames}  wall: {wall:.2f} s  mean fps: {args.frames / wall:.1f}")
    print(f"frame time median: {med:.2f} ms ({1000 / med:.1f} fps)  p95: {p95:.2f} ms")
    print("stage medians (ms): " + "  ".join(
        f"{k} {statistics.median(gui.stage_ms[k]):.2f}" for k in STAGES))
    print(f"simulated time at end: {sim_s:.3f} s  eye render scale: {scale:.2f}")
    try:
        print(f"load average (1 min) at end: {os.getloadavg()[0]:.2f}")
    except OSError:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
