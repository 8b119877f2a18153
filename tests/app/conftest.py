"""Fixtures of the viewer tests: a viewer window on the X display of ``display``
(tests/conftest.py)."""

from __future__ import annotations

import pytest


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
