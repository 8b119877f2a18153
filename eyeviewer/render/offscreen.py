"""Context factory, readback helper and the headless :class:`OffscreenRenderer`."""

from __future__ import annotations

import ctypes
import functools
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from .renderer import EyeRenderer, Viewport, release_framebuffer


def _egl_function(name: bytes, *argtypes: Any) -> Callable[..., None] | None:
    """The GL function ``name`` (returning void) through ``eglGetProcAddress``, or
    None where libEGL cannot be loaded or does not know it."""
    try:
        egl = ctypes.CDLL("libEGL.so.1")
        egl.eglGetProcAddress.restype = ctypes.c_void_p
        egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
        addr = egl.eglGetProcAddress(name)
    except (OSError, AttributeError):
        return None
    return ctypes.CFUNCTYPE(None, *argtypes)(addr) if addr else None


@functools.lru_cache(maxsize=1)
def _egl_gl_finish() -> Callable[[], None] | None:
    """``glFinish`` called through ctypes, which releases the GIL while it waits.

    moderngl keeps the GIL during its calls, so a readback that waits for the
    software rasterizer would stall a writer thread (the video encoder) for the
    whole frame; waiting here first lets rendering and encoding overlap.
    None where libEGL cannot be loaded (then moderngl simply waits itself).
    """
    return _egl_function(b"glFinish")


@functools.lru_cache(maxsize=1)
def egl_copy_image() -> Callable[..., None] | None:
    """``glCopyImageSubData`` (GL 4.3) through EGL, or None.

    moderngl copies only whole framebuffers; this copies a rectangle of texels
    between two images of the same format (on llvmpipe: a memcpy per row).
    """
    u, i = ctypes.c_uint, ctypes.c_int
    return _egl_function(b"glCopyImageSubData", u, u, i, i, i, i, u, u, i, i, i, i, i, i, i)


def create_context(standalone: bool = True) -> Any:
    """The one GL context factory.

    ``standalone=True``: a headless moderngl context through EGL (GL 3.3+;
    Mesa llvmpipe on machines without a GPU).  ``standalone=False``: wrap the
    GL context current in this thread (the viewer's window).
    """
    import moderngl
    if standalone:
        # moderngl's stubs type each **settings value as a dict; backend is a str
        return moderngl.create_context(standalone=True, backend="egl",  # type: ignore[arg-type]
                                       require=330)
    return moderngl.create_context(require=330)


def read_rgb(fbo: Any, viewport: Viewport | None = None) -> NDArray[np.uint8]:
    """Read colour attachment 0 as ``(H, W, 3) uint8``, top row first (C-contiguous).

    ``viewport`` ``(x, y, w, h)`` in GL pixels selects a region (default the
    whole framebuffer).  This is the only place where rows are flipped.
    """
    if viewport is None:
        w, h = fbo.size
        viewport = (0, 0, w, h)
    x, y, w, h = (int(v) for v in viewport)
    buf = bytearray(w * h * 3)
    fbo.read_into(buf, viewport=(x, y, w, h), components=3, alignment=1)
    return np.frombuffer(buf, np.uint8).reshape(h, w, 3)[::-1].copy()


class OffscreenRenderer:
    """A headless EGL context, a framebuffer and an :class:`EyeRenderer`.

    Parameters
    ----------
    size : (width, height) in pixels.
    eyes : 2 or 1.
    plane_distance_m : look-plane distance (m), for vergence.
    samples : MSAA samples (0: none; the shaders anti-alias their own edges).
    """

    def __init__(self, size: tuple[int, int] = (1280, 720), *, eyes: int = 2,
                 plane_distance_m: float = 0.6, samples: int = 0) -> None:
        self.size = (int(size[0]), int(size[1]))
        #: wait for the rasterizer with the GIL released (see :func:`_egl_gl_finish`)
        self.gil_free_wait = True
        self.ctx = create_context()
        self._objs: list[Any] = []
        self.fbo = self._msaa = None
        self._host: NDArray[np.uint8] | None = None   # the last image read back
        #: ``(x, y, w, h)`` in image pixels (top row first): where the image that
        #: :meth:`render` last returned can differ from the one before it
        self.last_changed: tuple[int, int, int, int] = (0, 0, *self.size)
        try:
            ctx = self.ctx
            w, h = self.size
            color = ctx.renderbuffer((w, h), 4)
            depth = ctx.depth_renderbuffer((w, h))
            self.fbo = ctx.framebuffer([color], depth)
            self._objs += [self.fbo, color, depth]
            self._msaa = None
            if samples:
                mc = ctx.renderbuffer((w, h), 4, samples=samples)
                md = ctx.depth_renderbuffer((w, h), samples=samples)
                self._msaa = ctx.framebuffer([mc], md)
                self._objs += [self._msaa, mc, md]
            self.renderer = EyeRenderer(ctx, eyes=eyes, plane_distance_m=plane_distance_m)
            if ctx.version_code >= 430 and (copy := egl_copy_image()) is not None:
                # our EGL context: the renderer may restore only the region it redraws
                self.renderer.copy_image = copy
        except BaseException:
            self.release()
            raise

    def render(self, state: Any, *, show_look_point: bool = True,
               ids: bool = False, copy: bool = True) -> NDArray[np.uint8]:
        """Render ``state``; return ``(H, W, 3) uint8``, top row first.

        ``copy=False`` returns the renderer's own image, read-only and valid
        until the next call (no 2.7 MB copy a frame at 1280x720).
        """
        target = self._msaa or self.fbo
        # this framebuffer is ours alone: the renderer may redraw only what changed
        self.renderer.render(state, target, show_look_point=show_look_point, ids=ids,
                             reuse=True)
        if self._msaa is not None:
            self.ctx.copy_framebuffer(self.fbo, self._msaa)
        if self.gil_free_wait and (finish := _egl_gl_finish()) is not None:
            finish()                      # our EGL context is current in this thread
        w, h = self.size
        x, y, dw, dh = self.renderer.last_dirty
        if self._host is None or self._msaa is not None or (dw, dh) == (w, h):
            self._host = read_rgb(self.fbo)
            self.last_changed = (0, 0, w, h)
        else:
            # only the redrawn rectangle is read; the rest of the last image stands
            self._host.flags.writeable = True
            if dw and dh:
                self._host[h - (y + dh):h - y, x:x + dw] = read_rgb(self.fbo, (x, y, dw, dh))
            self.last_changed = (x, h - (y + dh), dw, dh)
        if copy:
            return self._host.copy()
        self._host.flags.writeable = False
        return self._host

    def release(self) -> None:
        """Release the renderer, the framebuffers and the context (idempotent)."""
        r = getattr(self, "renderer", None)
        if r is not None:
            r.release()
            self.renderer = None  # type: ignore[assignment]
        while self._objs:
            obj = self._objs.pop()
            release_framebuffer(obj) if obj in (self.fbo, self._msaa) else obj.release()
        if self.ctx is not None:
            self.ctx.release()
            self.ctx = None

    def __enter__(self) -> "OffscreenRenderer":
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()
