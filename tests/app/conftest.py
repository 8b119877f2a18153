"""Fixtures of the viewer tests: a real X display (Xvfb) and a viewer window.

The GUI tests (marked ``gui``) need an X server.  With ``DISPLAY`` set they use
it; otherwise they start ``Xvfb`` themselves.  Where no display can be had they
are skipped, except when ``CI=true``: there they fail (the CI installs Xvfb).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _start_xvfb() -> tuple[subprocess.Popen | None, str | None, str]:
    exe = shutil.which("Xvfb")
    if exe is None:
        return None, None, "Xvfb is not installed (apt-get install -y xvfb)"
    r, w = os.pipe()
    # -terminate: the server exits when its last client (this test process) goes,
    # even if the process dies without running the fixture's teardown
    proc = subprocess.Popen([exe, "-displayfd", str(w), "-screen", "0", "1280x720x24",
                             "-nolisten", "tcp", "-terminate"], pass_fds=(w,),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(w)
    deadline = time.monotonic() + 20
    buf = b""
    os.set_blocking(r, False)
    while time.monotonic() < deadline and b"\n" not in buf:
        try:
            chunk = os.read(r, 64)
            if not chunk and proc.poll() is not None:
                break
            buf += chunk
        except BlockingIOError:
            time.sleep(0.05)
    os.close(r)
    if b"\n" not in buf:
        proc.kill()
        return None, None, "Xvfb did not start"
    return proc, ":" + buf.decode().strip(), ""


@pytest.fixture(scope="session")
def display():
    """The X display the GUI tests run on (its name, e.g. ':99')."""
    ci = os.environ.get("CI", "").lower() == "true"
    proc = None
    name = os.environ.get("DISPLAY")
    if not name:
        proc, name, why = _start_xvfb()
        if name is None:
            if ci:
                pytest.fail(f"CI=true but no X display for the GUI tests: {why}")
            pytest.skip(f"no X display for the GUI tests: {why}")
        os.environ["DISPLAY"] = name
    from eyeviewer.app.viewer import display_problem
    why = display_problem()
    if why is not None:
        if proc is not None:
            proc.terminate()
            proc.wait(10)
            os.environ.pop("DISPLAY", None)
        if ci:
            pytest.fail(f"CI=true but the viewer cannot use display {name}: {why}")
        pytest.skip(f"the viewer cannot use display {name}: {why}")
    yield name
    import glfw
    glfw.terminate()
    if proc is not None:
        proc.terminate()
        proc.wait(10)
        os.environ.pop("DISPLAY", None)


class _EglParked:
    """Unbind a current EGL context (the render tests' session context) while
    glfw windows exist, and bind it again after: with Mesa, creating a GLX
    window context while an EGL context is current fails with an X BadAccess
    error that ends the process."""

    def __init__(self) -> None:
        self.saved = None
        try:
            import ctypes
            egl = ctypes.CDLL("libEGL.so.1")
        except OSError:
            return
        for name in ("eglGetCurrentContext", "eglGetCurrentDisplay", "eglGetCurrentSurface"):
            getattr(egl, name).restype = ctypes.c_void_p
        egl.eglGetCurrentSurface.argtypes = [ctypes.c_int]
        egl.eglMakeCurrent.argtypes = [ctypes.c_void_p] * 4
        self.egl = egl
        ctx = egl.eglGetCurrentContext()
        if ctx:
            dpy = egl.eglGetCurrentDisplay()
            self.saved = (dpy, egl.eglGetCurrentSurface(0x3059),   # EGL_DRAW
                          egl.eglGetCurrentSurface(0x305A), ctx)   # EGL_READ
            egl.eglMakeCurrent(dpy, None, None, None)

    def restore(self) -> None:
        if self.saved is not None:
            self.egl.eglMakeCurrent(*self.saved)
            self.saved = None


@pytest.fixture
def viewer(display):
    """A factory: ``viewer(params=None, source=None, compare=False, size=(960, 600))``
    gives ``(gui, app)`` with a real window and a fixed 1/60 s clock; closed after."""
    from eyeviewer.app import state as st
    from eyeviewer.app.window import close_window, open_window
    from eyeviewer.sim import InteractiveSource, Params
    made = []
    parked = _EglParked()

    def make(params=None, source=None, compare=False, size=(960, 600)):
        app = st.make_app_state(params or Params(), source or InteractiveSource(), seed=1,
                                compare=compare, clock=st.FixedClock())
        gui = open_window(app, size, vsync=False)
        made.append(gui)
        return gui, app

    try:
        yield make
    finally:
        import glfw
        for gui in made:
            close_window(gui)
        glfw.make_context_current(None)
        parked.restore()


@pytest.fixture
def cli_env():
    """``cli_env(**extra)``: the environment for running ``eyeviewer`` from this checkout."""
    def make(**extra: str) -> dict[str, str]:
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")]).rstrip(
            os.pathsep)
        env.update(extra)
        return env
    return make
