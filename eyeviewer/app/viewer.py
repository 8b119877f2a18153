"""``eyeviewer view``: the interactive viewer (window, panels, live plots).

Without a display it exits with status 2 and one sentence naming the headless
commands, before any window is made.  ``--frames N`` draws N frames with a
fixed 1/60 s simulation step (so the picture is reproducible), and
``--screenshot FILE`` (``.png``, ``.jpg`` or ``.jpeg``) saves the whole window
(panels included) after the last frame; otherwise the simulation follows the wall
clock.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ..sim import LookPointSource, Params

HEADLESS = ("eyeviewer: error: the viewer needs a display ({why}); without one, use "
            "`eyeviewer export` to render video or PNG frames off-screen or "
            "`eyeviewer simulate` to write gaze data.")


def display_problem() -> str | None:
    """None when glfw is initialised on a display; else why not (short phrase)."""
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                 or os.environ.get("WAYLAND_DISPLAY")):
        return "neither DISPLAY nor WAYLAND_DISPLAY is set"
    try:
        import glfw
    except Exception as e:  # no libglfw: same advice
        return f"glfw cannot be loaded: {e}".split("\n")[0]
    glfw.ERROR_REPORTING = "ignore"
    if not glfw.init():
        return "glfw cannot connect to it"
    return None


def run_view(args: argparse.Namespace, params: Params, source: LookPointSource) -> int:
    """Run the viewer; the exit status (0, or 2 with one line on stderr)."""
    frames = getattr(args, "frames", None)
    shot = getattr(args, "screenshot", None)
    if shot:
        from ..io.atomic import OutputError, check_writable_dir
        from .png import ALLOWED, image_format
        if image_format(shot) is None:
            print(f"eyeviewer view: error: --screenshot {shot}: the file name must end in "
                  f"one of {ALLOWED} (the format follows the suffix)", file=sys.stderr)
            return 2
        try:
            check_writable_dir(Path(shot).absolute().parent)
        except OutputError as e:
            print(f"eyeviewer view: error: --screenshot {shot}: {e}", file=sys.stderr)
            return 2
    why = display_problem()
    if why is not None:
        print(HEADLESS.format(why=why), file=sys.stderr)
        return 2

    import glfw

    from . import state as st
    from .window import WindowError, close_window, draw_frame, open_window, run_loop

    clock = st.FixedClock() if frames else st.WallClock()
    app = st.make_app_state(params, source, seed=getattr(args, "seed", 0) or 0,
                            compare=bool(getattr(args, "compare", False)), clock=clock)
    try:
        gui = open_window(app, tuple(getattr(args, "size", None) or (1280, 720)))
    except WindowError as e:
        glfw.terminate()
        print(HEADLESS.format(why=str(e)), file=sys.stderr)
        return 2
    if frames:          # scripted runs take no pointer input (the X pointer may be anywhere)
        glfw.set_cursor_pos_callback(gui.window, lambda *_: None)
        glfw.set_mouse_button_callback(gui.window, lambda *_: None)
    try:
        run_loop(gui, app, frames - 1 if frames else None)
        if shot:
            st.request_screenshot(app, shot)
            app.message = ""
        if shot or frames:
            draw_frame(gui, app)     # the last frame (and the screenshot of it)
    finally:
        close_window(gui)
        glfw.terminate()
    if shot:
        if not Path(shot).is_file():
            print(f"eyeviewer view: error: --screenshot {shot}: {app.message or 'not written'}",
                  file=sys.stderr)
            return 2
        print(shot)
    return 0
