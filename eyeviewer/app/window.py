"""The glfw window, its input handling and the frame loop.

Input goes through the ``on_*`` functions below (glfw calls them through the
callbacks :func:`open_window` installs; tests call them directly to post
events): each one feeds imgui first and, when imgui does not want the event
(the pointer is not over a panel, no text field is active), acts on the
application state: a press in an eye view sets the look point and starts a
drag, dragging moves it, and the keys space / R / S / F1 pause, reset,
screenshot and hide the panels.

Coordinates: glfw and imgui use window pixels (origin top-left, y down); the
renderer draws into framebuffer pixels (moderngl viewports, origin bottom-left).
:func:`gl_viewport` converts one into the other.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import glfw
import moderngl
import numpy as np
from imgui_bundle import imgui, implot

from ..errors import Unavailable
from . import panels, state as st
from .imgui_gl import ImguiRenderer, uniform
from .png import write_image
from .state import AppState

#: the framebuffer's clear colour, the colour the dark style's panel background
#: gives when blended: the fixed panels draw no background of their own, since
#: software GL pays for every blended pixel (README, Benchmarks)
BACKGROUND = (0.061, 0.061, 0.062)
STAGES = ("sim", "eyes", "ui", "ui_draw", "swap")


class WindowError(Unavailable, RuntimeError):
    """The window or its OpenGL context cannot be created."""


_BLIT_VS = """
#version 330
in vec2 in_pos;
out vec2 v_uv;
uniform vec4 u_uv;           // (u0, v0, u1, v1) of the region to show
void main() {
    vec2 t = in_pos * 0.5 + 0.5;
    v_uv = mix(u_uv.xy, u_uv.zw, t);
    gl_Position = vec4(in_pos, 0.0, 1.0);
}
"""
_BLIT_FS = """
#version 330
uniform sampler2D u_tex;
in vec2 v_uv;
out vec4 f_color;
void main() { f_color = vec4(texture(u_tex, v_uv).rgb, 1.0); }
"""


class EyeTarget:
    """An off-screen framebuffer for the eye views, shown by drawing one quad
    over the eye area.

    ``exact=False``: the views at ``scale`` x their window size, linearly
    filtered up; used only when the user lowers the eyes' resolution (Display
    panel), for a GL whose fragment cost dominates.  ``exact=True``: exactly one
    view's size, shown texel for texel: the renderer then owns the buffer and
    redraws only what a frame changes (``EyeRenderer.render(reuse=True)``),
    which on Mesa llvmpipe is cheaper than drawing the eyes into the window
    (bench/bench_viewer.py).  GL objects are made once per size and released in
    :meth:`release`.
    """

    def __init__(self, ctx: moderngl.Context, exact: bool = False) -> None:
        self.ctx = ctx
        self.exact = exact
        self.prog = ctx.program(vertex_shader=_BLIT_VS, fragment_shader=_BLIT_FS)
        uniform(self.prog, "u_tex").value = 0
        quad = np.array([-1, -1, 1, -1, -1, 1, 1, 1], dtype="f4")
        self.vbo = ctx.buffer(quad.tobytes())
        self.vao = ctx.vertex_array(self.prog, [(self.vbo, "2f", "in_pos")])
        self.size = (0, 0)
        self.fbo: moderngl.Framebuffer | None = None
        self._tex: moderngl.Texture | None = None
        self._depth: moderngl.Renderbuffer | None = None

    def ensure(self, w: int, h: int) -> moderngl.Framebuffer:
        """A framebuffer of exactly ``w`` x ``h`` (exact), else of at least that
        (grown in steps of 64 px)."""
        if self.exact:
            need = (max(1, w), max(1, h))
            stale = need != self.size
        else:
            need = (max(64, -(-w // 64) * 64), max(64, -(-h // 64) * 64))
            stale = need[0] > self.size[0] or need[1] > self.size[1]
        if self.fbo is None or stale:
            self._free()
            # exact: RGBA as the renderer's cache, so that its copy is a plain one
            self._tex = self.ctx.texture(need, 4 if self.exact else 3)
            filt = moderngl.NEAREST if self.exact else moderngl.LINEAR
            self._tex.filter = (filt, filt)
            self._tex.repeat_x = self._tex.repeat_y = False
            self._depth = self.ctx.depth_renderbuffer(need)
            self.fbo = self.ctx.framebuffer([self._tex], self._depth)
            self.size = need
        return self.fbo

    def show(self, src: tuple[int, int, int, int], dst: tuple[int, int, int, int]) -> None:
        """Draw the region ``src`` of the buffer into viewport ``dst`` of the window."""
        assert self._tex is not None
        x, y, w, h = src
        W, H = self.size
        uniform(self.prog, "u_uv").value = (x / W, y / H, (x + w) / W, (y + h) / H)
        self.ctx.viewport = dst
        self.ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND)
        self._tex.use(0)
        self.vao.render(moderngl.TRIANGLE_STRIP)

    def _free(self) -> None:
        for obj in (self.fbo, self._tex, self._depth):
            if obj is not None:
                obj.release()
        self.fbo = self._tex = self._depth = None

    def release(self) -> None:
        self._free()
        for obj in (self.vao, self.vbo, self.prog):
            obj.release()


@dataclass
class Gui:
    """The GL side of the viewer: window, context, renderers (created once)."""
    window: Any
    ctx: moderngl.Context
    eyes: Any                       # eyeviewer.render.EyeRenderer
    imgui_renderer: ImguiRenderer
    imgui_ctx: Any
    implot_ctx: Any
    last_frame_ns: int = 0
    work_ms: deque = field(default_factory=lambda: deque(maxlen=600))
    #: per-stage times of recent frames (ms): sim, eyes, ui, ui_draw, swap
    stage_ms: dict = field(default_factory=lambda: {k: deque(maxlen=600) for k in STAGES})
    cursor: tuple[float, float] = (0.0, 0.0)
    layout: panels.Layout | None = None
    target: EyeTarget | None = None
    views: list = field(default_factory=list)   # exact-size buffers, one per eye view


# ------------------------------------------------------------------- keys
def _key_map() -> dict[int, Any]:
    K = imgui.Key
    m = {glfw.KEY_TAB: K.tab, glfw.KEY_BACKSPACE: K.backspace, glfw.KEY_ENTER: K.enter,
         glfw.KEY_ESCAPE: K.escape, glfw.KEY_DELETE: K.delete, glfw.KEY_SPACE: K.space,
         glfw.KEY_LEFT: K.left_arrow, glfw.KEY_RIGHT: K.right_arrow, glfw.KEY_UP: K.up_arrow,
         glfw.KEY_DOWN: K.down_arrow, glfw.KEY_HOME: K.home, glfw.KEY_END: K.end,
         glfw.KEY_PAGE_UP: K.page_up, glfw.KEY_PAGE_DOWN: K.page_down,
         glfw.KEY_KP_ENTER: K.keypad_enter, glfw.KEY_F1: K.f1,
         glfw.KEY_MINUS: K.minus, glfw.KEY_PERIOD: K.period,
         glfw.KEY_LEFT_CONTROL: K.left_ctrl, glfw.KEY_RIGHT_CONTROL: K.right_ctrl,
         glfw.KEY_LEFT_SHIFT: K.left_shift, glfw.KEY_RIGHT_SHIFT: K.right_shift,
         glfw.KEY_LEFT_ALT: K.left_alt, glfw.KEY_RIGHT_ALT: K.right_alt}
    for i in range(26):
        m[glfw.KEY_A + i] = getattr(K, chr(ord("a") + i))
    for i in range(10):
        m[glfw.KEY_0 + i] = getattr(K, f"_{i}")
    return m


_KEYS: dict[int, Any] = {}
_MODS = ((glfw.MOD_CONTROL, "mod_ctrl"), (glfw.MOD_SHIFT, "mod_shift"),
         (glfw.MOD_ALT, "mod_alt"), (glfw.MOD_SUPER, "mod_super"))


# ---------------------------------------------------------------- geometry
def fb_scale(gui: Gui) -> tuple[float, float]:
    ww, wh = glfw.get_window_size(gui.window)
    fw, fh = glfw.get_framebuffer_size(gui.window)
    return (fw / ww if ww else 1.0, fh / wh if wh else 1.0)


def gl_viewport(rect: tuple[int, int, int, int], fb_h: int,
                scale: tuple[float, float] = (1.0, 1.0)) -> tuple[int, int, int, int]:
    """A window rectangle (top-left origin) as a GL viewport (bottom-left origin)."""
    x, y, w, h = rect
    sx, sy = scale
    return (int(x * sx), int(fb_h - (y + h) * sy), int(w * sx), int(h * sy))


def eye_viewports(gui: Gui, app: AppState) -> list[tuple[Any, tuple[int, int, int, int]]]:
    """(side, GL viewport) for each eye pair on screen, left to right."""
    lay = gui.layout or _layout(gui, app)
    _, fh = glfw.get_framebuffer_size(gui.window)
    sc = fb_scale(gui)
    return [(side, gl_viewport(r, fh, sc)) for side, r in zip(app.placement(), lay.eyes)]


def _fb_height(gui: Gui) -> int:
    return int(glfw.get_framebuffer_size(gui.window)[1])


def _layout(gui: Gui, app: AppState) -> panels.Layout:
    ww, wh = glfw.get_window_size(gui.window)
    return panels.layout(ww, wh, app.show_panels, len(app.sides))


def look_point_at(gui: Gui, app: AppState, x: float, y: float) -> tuple[float, float] | None:
    """The look point (deg) under window pixel (x, y), or None outside the eye views."""
    lay = gui.layout or _layout(gui, app)
    sx, sy = fb_scale(gui)
    for (_side, vp), r in zip(eye_viewports(gui, app), lay.eyes):
        if r[0] <= x < r[0] + r[2] and r[1] <= y < r[1] + r[3]:
            lx, ly = gui.eyes.pixel_to_look_point(x * sx, y * sy, vp,
                                                  target_height=_fb_height(gui))
            return float(lx), float(ly)
    return None


def look_point_pixel(gui: Gui, app: AppState, side_index: int = 0) -> tuple[float, float]:
    """Window pixel of the look point drawn for a side (for tests and hit testing)."""
    side, vp = eye_viewports(gui, app)[side_index]
    s = app.display_state(side)
    px, py = gui.eyes.look_point_to_pixel(s.target_x_deg, s.target_y_deg, vp,
                                          target_height=_fb_height(gui))
    sx, sy = fb_scale(gui)
    return px / sx, py / sy


# ------------------------------------------------------------------- input
def on_cursor_pos(gui: Gui, app: AppState, x: float, y: float) -> None:
    gui.cursor = (x, y)
    imgui.get_io().add_mouse_pos_event(float(x), float(y))
    if app.dragging:
        lp = look_point_at(gui, app, x, y)
        if lp is not None:
            st.set_target(app, *lp)


def on_mouse_button(gui: Gui, app: AppState, button: int, action: int, mods: int = 0) -> None:
    io = imgui.get_io()
    io.add_mouse_button_event(button, action == glfw.PRESS)
    if button != glfw.MOUSE_BUTTON_LEFT:
        return
    if action == glfw.RELEASE:
        app.dragging = False
        return
    if io.want_capture_mouse:
        return
    lp = look_point_at(gui, app, *gui.cursor)
    if lp is not None:          # a click sets the target; holding the button drags it
        st.set_target(app, *lp)
        app.dragging = True


def on_scroll(gui: Gui, app: AppState, dx: float, dy: float) -> None:
    imgui.get_io().add_mouse_wheel_event(float(dx), float(dy))


def on_char(gui: Gui, app: AppState, codepoint: int) -> None:
    if 0 < codepoint < 0x10000:
        imgui.get_io().add_input_character(codepoint)


def on_key(gui: Gui, app: AppState, key: int, action: int, mods: int = 0) -> None:
    io = imgui.get_io()
    for bit, name in _MODS:
        io.add_key_event(getattr(imgui.Key, name), bool(mods & bit))
    if key in _KEYS:
        io.add_key_event(_KEYS[key], action != glfw.RELEASE)
    if action != glfw.PRESS or io.want_text_input:
        return
    if key == glfw.KEY_SPACE:
        st.set_paused(app, not app.paused)
    elif key == glfw.KEY_R:
        st.reset(app)
    elif key == glfw.KEY_S:
        path = st.request_screenshot(app)
        app.message = f"screenshot {path}"
    elif key == glfw.KEY_F1:
        app.show_panels = not app.show_panels


def _install_callbacks(gui: Gui, app: AppState) -> None:
    w = gui.window
    glfw.set_cursor_pos_callback(w, lambda _w, x, y: on_cursor_pos(gui, app, x, y))
    glfw.set_mouse_button_callback(w, lambda _w, b, a, m: on_mouse_button(gui, app, b, a, m))
    glfw.set_scroll_callback(w, lambda _w, dx, dy: on_scroll(gui, app, dx, dy))
    glfw.set_char_callback(w, lambda _w, c: on_char(gui, app, c))
    glfw.set_key_callback(w, lambda _w, k, _s, a, m: on_key(gui, app, k, a, m))


# ------------------------------------------------------------ open / close
def open_window(app: AppState, size: tuple[int, int] = (1280, 720), title: str = "eyeviewer",
                vsync: bool = True) -> Gui:
    """Create the window, its GL context, the eye and imgui renderers.

    ``glfw.init()`` must have succeeded (see :func:`eyeviewer.app.viewer.display_problem`).
    """
    from ..render import EyeRenderer, create_context
    glfw.window_hint(glfw.CONTEXT_VERSION_MAJOR, 3)
    glfw.window_hint(glfw.CONTEXT_VERSION_MINOR, 3)
    glfw.window_hint(glfw.OPENGL_PROFILE, glfw.OPENGL_CORE_PROFILE)
    glfw.window_hint(glfw.OPENGL_FORWARD_COMPAT, True)
    glfw.window_hint(glfw.RESIZABLE, True)
    glfw.window_hint(glfw.DEPTH_BITS, 24)
    window = glfw.create_window(int(size[0]), int(size[1]), title, None, None)
    if not window:
        raise WindowError("cannot create an OpenGL 3.3 window")
    glfw.make_context_current(window)
    glfw.swap_interval(1 if vsync else 0)
    ctx = create_context(standalone=False)
    imgui_ctx = imgui.create_context()
    implot_ctx = implot.create_context()
    io = imgui.get_io()
    io.set_ini_filename("")          # no imgui.ini beside the user's files
    io.backend_flags |= imgui.BackendFlags_.has_mouse_cursors
    imgui.style_colors_dark()
    if not _KEYS:
        _KEYS.update(_key_map())
    eyes = EyeRenderer(ctx, eyes=2, plane_distance_m=app.sides[0].params.geometry.plane_distance_m)
    gui = Gui(window, ctx, eyes, ImguiRenderer(ctx), imgui_ctx, implot_ctx, target=EyeTarget(ctx),
              views=[EyeTarget(ctx, exact=True) for _ in range(2)])
    _install_callbacks(gui, app)
    return gui


def close_window(gui: Gui) -> None:
    """Release every GL object, then the imgui contexts and the window."""
    gui.imgui_renderer.release()
    for t in (gui.target, *gui.views):
        if t is not None:
            t.release()
    release = getattr(gui.eyes, "release", None)
    if release is not None:
        release()
    implot.destroy_context(gui.implot_ctx)
    imgui.destroy_context(gui.imgui_ctx)
    gui.ctx.release()
    glfw.destroy_window(gui.window)


# ------------------------------------------------------------------- frame
def draw_eyes(gui: Gui, app: AppState, lay: panels.Layout, fb_h: int) -> None:
    """The eye pair(s).  At render scale 1: each pair through its own exact-size
    buffer (the static skin copied in, the lids and eyes redrawn), shown in the
    window; else into the off-screen target at ``app.render_scale`` and scaled up."""
    sc = fb_scale(gui)
    views = [(side, gl_viewport(r, fb_h, sc)) for side, r in zip(app.placement(), lay.eyes)]
    k = app.render_scale
    if k >= 0.999 or gui.target is None:
        for (side, vp), view in zip(views, gui.views):    # (one or two pairs)
            fbo = view.ensure(vp[2], vp[3])
            gui.eyes.render(app.display_state(side), fbo, show_look_point=True, reuse=True)
        gui.ctx.screen.use()
        for (side, vp), view in zip(views, gui.views):
            view.show((0, 0, vp[2], vp[3]), vp)
        return
    x0 = min(vp[0] for _, vp in views)
    y0 = min(vp[1] for _, vp in views)
    x1 = max(vp[0] + vp[2] for _, vp in views)
    y1 = max(vp[1] + vp[3] for _, vp in views)
    small = [(side, (int((vp[0] - x0) * k), int((vp[1] - y0) * k),
                     max(1, int(vp[2] * k)), max(1, int(vp[3] * k)))) for side, vp in views]
    w = max(s[0] + s[2] for _, s in small)
    h = max(s[1] + s[3] for _, s in small)
    fbo = gui.target.ensure(w, h)
    for side, vp in small:
        gui.eyes.render(app.display_state(side), fbo, viewport=vp, show_look_point=True,
                        clear=True)
    gui.ctx.screen.use()
    gui.target.show((0, 0, w, h), (x0, y0, x1 - x0, y1 - y0))


def draw_frame(gui: Gui, app: AppState) -> None:
    """One frame: advance the model, draw the eyes, the panels, save screenshots."""
    now = time.perf_counter_ns()
    if gui.last_frame_ns:
        app.frame_ms.append((now - gui.last_frame_ns) / 1e6)
    dt = (now - gui.last_frame_ns) / 1e9 if gui.last_frame_ns else 1 / 60
    gui.last_frame_ns = now
    marks = [now]
    st.tick(app)
    marks.append(time.perf_counter_ns())

    ww, wh = glfw.get_window_size(gui.window)
    fw, fh = glfw.get_framebuffer_size(gui.window)
    lay = panels.layout(max(ww, 1), max(wh, 1), app.show_panels, len(app.sides))
    gui.layout = lay
    ctx = gui.ctx
    ctx.screen.use()
    ctx.viewport = (0, 0, fw, fh)
    ctx.screen.clear(*BACKGROUND, 1.0, depth=1.0)
    if fw > 0 and fh > 0:
        draw_eyes(gui, app, lay, fh)
        ctx.screen.use()
    marks.append(time.perf_counter_ns())

    io = imgui.get_io()
    io.display_size = imgui.ImVec2(max(ww, 1), max(wh, 1))
    io.display_framebuffer_scale = imgui.ImVec2(*fb_scale(gui))
    io.delta_time = max(dt, 1e-4)
    imgui.new_frame()
    panels.gui(app, lay)
    imgui.render()
    marks.append(time.perf_counter_ns())
    gui.imgui_renderer.render(imgui.get_draw_data())
    marks.append(time.perf_counter_ns())

    if app.screenshot_requests and fw > 0 and fh > 0:
        from ..render import read_rgb
        rgb = read_rgb(ctx.screen, viewport=(0, 0, fw, fh))
        for path in app.screenshot_requests:
            try:
                write_image(path, rgb)
            except (OSError, ValueError) as e:
                app.message = f"cannot write {path}: {e}"
        app.screenshot_requests.clear()
    gui.work_ms.append((time.perf_counter_ns() - now) / 1e6)
    glfw.swap_buffers(gui.window)
    marks.append(time.perf_counter_ns())
    for k, a, b in zip(STAGES, marks, marks[1:]):
        gui.stage_ms[k].append((b - a) / 1e6)


def run_loop(gui: Gui, app: AppState, frames: int | None = None) -> int:
    """Poll events and draw until the window closes (or ``frames`` were drawn)."""
    n = 0
    while not glfw.window_should_close(gui.window) and not app.quit:
        glfw.poll_events()
        draw_frame(gui, app)
        n += 1
        if frames is not None and n >= frames:
            break
    return n
