"""The viewer in a real window (Xvfb): dragging, sliders, toggles, keys, screenshots.

Input is posted through the window's own input functions (the ones its glfw
callbacks call), then frames are drawn with a fixed 1/60 s clock.
"""

from __future__ import annotations

import glfw
import numpy as np
import pytest

from eyeviewer.app import state as st
from eyeviewer.app import window as win

pytestmark = pytest.mark.gui


def frames(gui, app, n=1):
    for _ in range(n):
        glfw.poll_events()
        win.draw_frame(gui, app)


def click(gui, app, x, y, drag_to=None, steps=5):
    """Press at (x, y), optionally drag to ``drag_to`` in ``steps``, release."""
    win.on_cursor_pos(gui, app, x, y)
    frames(gui, app)
    win.on_mouse_button(gui, app, glfw.MOUSE_BUTTON_LEFT, glfw.PRESS)
    frames(gui, app)
    if drag_to is not None:
        for k in range(1, steps + 1):
            f = k / steps
            win.on_cursor_pos(gui, app, x + f * (drag_to[0] - x), y + f * (drag_to[1] - y))
            frames(gui, app)
    win.on_mouse_button(gui, app, glfw.MOUSE_BUTTON_LEFT, glfw.RELEASE)
    frames(gui, app)


def centre(rect):
    x0, y0, x1, y1 = rect
    return (x0 + x1) / 2, (y0 + y1) / 2


def test_drag_moves_the_target_and_the_eyes_saccade_to_it(viewer):
    gui, app = viewer()
    frames(gui, app, 3)
    side = app.sides[0]
    x0 = side.state.x_deg
    px, py = win.look_point_pixel(gui, app)
    # the look point starts at the centre of the eye view
    r = gui.layout.eyes[0]
    assert abs(px - (r[0] + r[2] / 2)) < 2 and abs(py - (r[1] + r[3] / 2)) < 2
    click(gui, app, px, py, drag_to=(px + 160, py - 90))
    tx, ty = app.pointer_target
    assert tx > 5 and ty > 2                         # right and up, in degrees
    ex, ey = win.look_point_at(gui, app, px + 160, py - 90)
    assert (tx, ty) == pytest.approx((ex, ey))
    qx, qy = win.look_point_pixel(gui, app)          # the dot is drawn where it was dropped
    assert (qx, qy) == pytest.approx((px + 160, py - 90), abs=1.0)
    xs, labels = [], []
    for _ in range(60):
        frames(gui, app)
        xs.append(side.state.x_deg)
        labels.append(side.state.label)
    assert side.state.target_x_deg == pytest.approx(tx)
    assert "saccade" in labels                       # it moved by a saccade ...
    between = [x for x, lab in zip(xs, labels) if lab == "saccade" and x0 + 0.5 < x < tx - 0.5]
    assert between, "the eyes snapped to the target instead of moving there"
    assert abs(xs[-1] - tx) < 0.3 * abs(tx) + 0.5    # ... and landed near the target


def test_click_without_drag_sets_a_new_target(viewer):
    gui, app = viewer()
    frames(gui, app, 2)
    r = gui.layout.eyes[0]
    x, y = r[0] + r[2] * 0.25, r[1] + r[3] * 0.7
    click(gui, app, x, y)
    tx, ty = app.pointer_target
    assert tx < -3 and ty < -1
    assert not app.dragging
    frames(gui, app, 40)
    assert app.sides[0].state.target_x_deg == pytest.approx(tx)


def test_a_press_on_a_panel_does_not_move_the_target(viewer):
    gui, app = viewer()
    frames(gui, app, 3)
    cx, cy, cw, ch = gui.layout.controls
    click(gui, app, cx + cw - 10, cy + ch - 10)      # the controls window's background
    px, py, pw, ph = gui.layout.plots
    click(gui, app, px + pw / 2, py + 5)              # the plots window
    assert app.pointer_target is None
    assert app.sides[0].state.target_x_deg == 0.0


def test_slider_drag_changes_the_simulators_parameter(viewer):
    gui, app = viewer()
    frames(gui, app, 3)
    assert app.sides[0].sim.params.jitter.alpha == pytest.approx(0.6)
    x0, y0, x1, y1 = app.ui_rects["jitter.alpha"]
    # click at 80 % of the slider (range 0-2): the value jumps under the pointer
    click(gui, app, x0 + 0.8 * (x1 - x0), (y0 + y1) / 2)
    alpha = app.sides[0].sim.params.jitter.alpha
    assert 1.4 < alpha < 1.8
    assert app.sides[0].probe.params.jitter.alpha == alpha   # the PSD follows too
    # the running scene was not reset
    assert app.t_ns > 0 and app.sides[0].sim.time_s > 0


def test_slider_callback_applies_at_once(viewer):
    """The function each slider calls on a change (here: the sampling rate)."""
    gui, app = viewer()
    frames(gui, app, 2)
    t_before = app.t_ns
    assert st.apply_param(app, "sampling.rate_hz", 250.0)
    assert app.sides[0].sim.params.sampling.rate_hz == 250.0
    app.sides[0].history.clear()
    frames(gui, app, 30)                              # 0.5 s at 250 Hz
    n = app.sides[0].history.n
    assert 110 <= n <= 140
    assert app.t_ns > t_before
    assert not st.apply_param(app, "jitter.alpha", 7.0)     # out of range: refused
    assert "jitter.alpha" in app.message
    assert app.sides[0].sim.params.jitter.alpha == 0.6


def test_toggles_switch_jitter_and_tracker_noise(viewer):
    gui, app = viewer()
    frames(gui, app, 5)
    side = app.sides[0]
    w = side.history.window(1.0, max_points=10**6)
    assert np.nanstd(w["x"] - w["x_clean"]) > 0.01       # tracker noise on
    assert np.std(w["x_clean"]) > 0.005                  # jitter on
    for dotted in ("jitter.enabled", "tracker.enabled"):
        click(gui, app, *centre(app.ui_rects[dotted]))
    assert side.sim.params.jitter.enabled is False
    assert side.sim.params.tracker.enabled is False
    side.history.clear()
    frames(gui, app, 20)
    w = side.history.window(1.0, max_points=10**6)
    ok = np.isfinite(w["x"])
    assert ok.sum() > 100
    assert np.all(w["x"][ok] == w["x_clean"][ok])         # no tracker noise
    assert np.ptp(w["x_clean"]) == 0.0                    # no jitter: the eye is still
    click(gui, app, *centre(app.ui_rects["jitter.enabled"]))
    assert side.sim.params.jitter.enabled is True


def test_keys_pause_reset_hide_panels_and_screenshot(viewer, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    gui, app = viewer()
    frames(gui, app, 10)
    win.on_key(gui, app, glfw.KEY_SPACE, glfw.PRESS)
    t = app.t_ns
    frames(gui, app, 5)
    assert app.paused and app.t_ns == t
    win.on_key(gui, app, glfw.KEY_SPACE, glfw.PRESS)
    frames(gui, app, 5)
    assert not app.paused and app.t_ns > t
    first = app.sides[0].sim.state()
    win.on_key(gui, app, glfw.KEY_R, glfw.PRESS)
    assert app.t_ns == 0 and app.sides[0].sim.time_s == 0
    win.on_key(gui, app, glfw.KEY_F1, glfw.PRESS)
    frames(gui, app)
    assert gui.layout.controls is None and gui.layout.plots is None
    assert gui.layout.eyes[0][2:] == tuple(glfw.get_window_size(gui.window))
    win.on_key(gui, app, glfw.KEY_S, glfw.PRESS)
    frames(gui, app)
    shots = list(tmp_path.glob("eyeviewer-*.png"))
    assert len(shots) == 1 and shots[0].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert first.t_s > 0


def test_compare_mode_blind_switch(viewer):
    gui, app = viewer(compare=True)
    frames(gui, app, 3)
    a, b = app.sides
    assert a.params.jitter.enabled and not b.params.jitter.enabled
    assert len(gui.layout.eyes) == 2
    r = gui.layout.eyes[1]
    click(gui, app, r[0] + r[2] * 0.7, r[1] + r[3] * 0.4)
    frames(gui, app, 40)
    assert a.state.target_x_deg == b.state.target_x_deg > 0     # the same look points
    assert a.sim.time_s == b.sim.time_s
    assert b.state.x_deg != a.state.x_deg                        # jitter only on A
    assert app.label(a).startswith("A") and app.label(b).startswith("B")
    seen = set()
    for _ in range(40):
        st.set_blind(app, True)
        seen.add(app.swapped)
        assert {app.label(a), app.label(b)} == {"left", "right"}
    assert seen == {False, True}                                 # randomised
    app.revealed = True
    assert app.label(a).startswith("A")
    frames(gui, app, 2)


def test_imgui_textures_are_created_through_the_texture_api(viewer):
    from imgui_bundle import imgui
    gui, app = viewer()
    frames(gui, app, 2)
    texs = list(imgui.get_platform_io().textures)
    assert texs and all(t.status == imgui.ImTextureStatus.ok for t in texs)
    assert {int(t.tex_id) for t in texs} <= gui.imgui_renderer.texture_ids


def test_eyes_at_reduced_resolution_still_map_the_look_point(viewer):
    gui, app = viewer()
    app.render_scale = 0.5
    frames(gui, app, 3)
    assert gui.target is not None and gui.target.fbo is not None
    r = gui.layout.eyes[0]
    click(gui, app, r[0] + r[2] * 0.75, r[1] + r[3] * 0.5)
    assert app.pointer_target[0] > 3
    assert win.look_point_pixel(gui, app)[0] == pytest.approx(r[0] + r[2] * 0.75, abs=1.0)


def test_human_components_are_grouped_collapsed_and_switch_live(viewer):
    """The PSO header is collapsed at first (its toggle is not drawn); opened, its
    toggle switches PSOs on in the running simulator, and a combo sets the profile."""
    gui, app = viewer()
    frames(gui, app, 3)
    assert "pso.enabled" not in app.ui_rects
    click(gui, app, *centre(app.ui_rects["header:Post-saccadic oscillation"]))
    frames(gui, app, 2)
    click(gui, app, *centre(app.ui_rects["pso.enabled"]))
    assert app.sides[0].sim.params.pso.enabled is True
    st.apply_param(app, "saccade.profile", "skewed")
    frames(gui, app, 2)
    assert app.sides[0].sim.params.saccade.profile == "skewed"
