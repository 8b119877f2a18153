"""The imgui panels: small functions of :class:`~eyeviewer.app.state.AppState`.

Each widget that edits the model calls an action of :mod:`eyeviewer.app.state`
as soon as its value changes (no apply button, no restart).  ``app.ui_rects``
records where each control was drawn (window pixels), so tests can click it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from imgui_bundle import imgui, implot

from ..sim.params import field_info
from . import state as st
from .state import AppState

#: (label, dotted parameter, printf format, logarithmic slider)
SLIDERS: tuple[tuple[str, str, str, bool], ...] = (
    ("alpha", "jitter.alpha", "%.2f", False),
    ("f0 (Hz)", "jitter.f0_hz", "%.3f", True),
    ("sigma (deg)", "jitter.sigma_deg", "%.3f", True),
    ("tracker sigma (deg)", "tracker.sigma_deg", "%.3f", True),
    ("sampling rate (Hz)", "sampling.rate_hz", "%.0f", True),
    ("main seq. d (ms/deg)", "saccade.d_ms_per_deg", "%.2f", False),
    ("main seq. D0 (ms)", "saccade.d0_ms", "%.1f", False),
    ("fixation mean (s)", "fixation.mean_s", "%.3f", True),
    ("fixation SD (s)", "fixation.sd_s", "%.3f", True),
    ("blink rate (1/min)", "blink.rate_per_min", "%.1f", False),
    ("pupil size (mm)", "pupil.d0_mm", "%.2f", False),
)

#: (label, dotted boolean parameter)
TOGGLES: tuple[tuple[str, str], ...] = (
    ("jitter", "jitter.enabled"),
    ("tracker noise", "tracker.enabled"),
    ("blinks", "blink.enabled"),
    ("pupil unrest", "pupil.unrest"),
    ("eyelid-gaze coupling", "lid.gaze_coupling"),
)

#: the human-like components (issue 10), one collapsed header each:
#: (header, toggles, choices (label, dotted), sliders as in SLIDERS)
HUMAN_GROUPS: tuple[tuple[str, tuple[tuple[str, str], ...], tuple[tuple[str, str], ...],
                          tuple[tuple[str, str, str, bool], ...]], ...] = (
    ("Saccade profile", (), (("profile", "saccade.profile"),
                             ("main sequence", "saccade.main_sequence")),
     (("peak time, large", "saccade.peak_time_large", "%.2f", False),
      ("skew scale (deg)", "saccade.skew_scale_deg", "%.1f", True),
      ("Vmax (deg/s)", "saccade.vmax_deg_s", "%.0f", False),
      ("c (deg)", "saccade.c_deg", "%.1f", True))),
    ("Post-saccadic oscillation", (("PSO", "pso.enabled"),), (),
     (("overshoot (deg)", "pso.overshoot_deg", "%.3f", True),
      ("frequency (Hz)", "pso.freq_hz", "%.1f", False),
      ("damping", "pso.damping", "%.2f", False),
      ("duration (ms)", "pso.duration_ms", "%.0f", False))),
    ("Drift, tremor, microsaccades", (("drift", "drift.enabled"), ("tremor", "tremor.enabled"),
                                      ("microsaccades", "microsaccade.enabled")), (),
     (("drift D (deg^2/s)", "drift.diffusion_deg2_s", "%.4f", True),
      ("drift speed (deg/s)", "drift.velocity_rms_deg_s", "%.2f", False),
      ("drift persistence (s)", "drift.velocity_tau_s", "%.2f", True),
      ("tremor RMS (deg)", "tremor.rms_deg", "%.4f", True),
      ("microsacc. rate (1/s)", "microsaccade.rate_hz", "%.2f", True),
      ("microsacc. median (deg)", "microsaccade.amplitude_median_deg", "%.2f", True))),
    ("Corrective saccades", (("undershoot + correction", "corrective.enabled"),), (),
     (("primary gain", "corrective.gain_mean", "%.2f", False),
      ("latency (ms)", "corrective.latency_mean_ms", "%.0f", True))),
    ("Fixations and free viewing", (("free viewing", "freeview.enabled"),),
     (("duration law", "fixation.family"),),
     (("free-view median (deg)", "freeview.amplitude_median_deg", "%.1f", True),)),
    ("Tracker", (), (("noise", "tracker.noise"), ("clock", "sampling.clock")),
     (("noise RMS-S2S (deg)", "tracker.rms_s2s_deg", "%.3f", True),
      ("noise STD (deg)", "tracker.std_deg", "%.3f", True),
      ("noise level spread", "tracker.level_sd", "%.2f", False),
      ("data loss (1/min)", "tracker.dropout_rate_per_min", "%.1f", False))),
)

CONTROLS_W = 360
PLOTS_H = 250
_COLORS = {
    "target": imgui.ImVec4(0.95, 0.35, 0.3, 1.0),       # the look point
    "clean eye": imgui.ImVec4(0.35, 0.75, 1.0, 1.0),
    "tracked": imgui.ImVec4(0.7, 0.7, 0.7, 0.6),
    "PSO": imgui.ImVec4(1.0, 0.75, 0.2, 1.0),
    "microsaccade": imgui.ImVec4(0.55, 1.0, 0.45, 1.0),
}
# (no background: the window is cleared to its colour; see window.BACKGROUND)
_FIXED = (imgui.WindowFlags_.no_background
          | imgui.WindowFlags_.no_move | imgui.WindowFlags_.no_resize
          | imgui.WindowFlags_.no_collapse)


@dataclass(frozen=True)
class Layout:
    """Where things go, in window pixels (origin top-left, y down)."""
    width: int
    height: int
    eyes: tuple[tuple[int, int, int, int], ...]   # (x, y, w, h) per side, left to right
    controls: tuple[int, int, int, int] | None
    plots: tuple[int, int, int, int] | None


def layout(width: int, height: int, show_panels: bool, n_sides: int) -> Layout:
    """Controls on the right, plots at the bottom, the eye pair(s) in the rest."""
    controls: tuple[int, int, int, int] | None
    plots: tuple[int, int, int, int] | None
    eyes: tuple[tuple[int, int, int, int], ...]
    if show_panels:
        cw = min(CONTROLS_W, width // 2)
        ph = min(PLOTS_H, height // 2)
        ex, ey, ew, eh = 0, 0, width - cw, height - ph
        controls = (width - cw, 0, cw, height)
        plots = (0, height - ph, width - cw, ph)
    else:
        ex, ey, ew, eh = 0, 0, width, height
        controls = plots = None
    ew, eh = max(ew, 1), max(eh, 1)
    if n_sides == 2:
        half = ew // 2
        eyes = ((ex, ey, half, eh), (ex + half, ey, ew - half, eh))
    else:
        eyes = ((ex, ey, ew, eh),)
    return Layout(width, height, eyes, controls, plots)


# ---------------------------------------------------------------- helpers
def _record(app: AppState, key: str, width: float | None = None) -> None:
    """Remember the last item's rectangle (its frame only if ``width`` is given)."""
    a, b = imgui.get_item_rect_min(), imgui.get_item_rect_max()
    app.ui_rects[key] = (a.x, a.y, b.x if width is None else a.x + width, b.y)


def _place(rect: tuple[int, int, int, int]) -> None:
    imgui.set_next_window_pos(imgui.ImVec2(rect[0], rect[1]), imgui.Cond_.always)
    imgui.set_next_window_size(imgui.ImVec2(rect[2], rect[3]), imgui.Cond_.always)


def slider(app: AppState, label: str, dotted: str, fmt: str, log: bool) -> None:
    """One model slider: its limits come from the parameter's allowed range."""
    lo, hi = field_info(dotted)["range"]
    cur = float(getattr(getattr(app.edited[0].params, dotted.split(".")[0]), dotted.split(".")[1]))
    flags = imgui.SliderFlags_.logarithmic if log else 0
    width = imgui.calc_item_width()
    changed, v = imgui.slider_float(label, cur, float(lo), float(hi), fmt, flags)
    _record(app, dotted, width)
    if changed:
        st.apply_param(app, dotted, float(min(max(v, lo), hi)))


def toggle(app: AppState, label: str, dotted: str) -> None:
    group, name = dotted.split(".")
    cur = bool(getattr(getattr(app.edited[0].params, group), name))
    changed, v = imgui.checkbox(label, cur)
    _record(app, dotted)
    if changed:
        st.apply_param(app, dotted, bool(v))


def choice(app: AppState, label: str, dotted: str) -> None:
    """A combo box over a parameter's allowed values."""
    group, name = dotted.split(".")
    options = list(field_info(dotted)["choices"])
    cur = options.index(getattr(getattr(app.edited[0].params, group), name))
    changed, idx = imgui.combo(label, cur, options)
    _record(app, dotted)
    if changed:
        st.apply_param(app, dotted, options[idx])


def human_panel(app: AppState) -> None:
    """The human-like components, each group under its own (collapsed) header."""
    for header, toggles, choices, sliders in HUMAN_GROUPS:
        opened = imgui.collapsing_header(header)
        _record(app, "header:" + header)
        if not opened:
            continue
        for label, dotted in toggles:
            toggle(app, label, dotted)
        imgui.push_item_width(-150)
        for label, dotted in choices:
            choice(app, label, dotted)
        for spec in sliders:
            slider(app, *spec)
        imgui.pop_item_width()


# ----------------------------------------------------------------- panels
def model_panel(app: AppState) -> None:
    if imgui.collapsing_header("Model", imgui.TreeNodeFlags_.default_open):
        imgui.push_item_width(-150)
        for spec in SLIDERS:
            slider(app, *spec)
        imgui.pop_item_width()
    if imgui.collapsing_header("Components", imgui.TreeNodeFlags_.default_open):
        for i, (label, dotted) in enumerate(TOGGLES):
            if i % 2:
                imgui.same_line(170)
            toggle(app, label, dotted)
    human_panel(app)


def source_panel(app: AppState) -> None:
    if not imgui.collapsing_header("Look points", imgui.TreeNodeFlags_.default_open):
        return
    idx = st.SOURCES.index(app.source) if app.source in st.SOURCES else 0
    changed, idx = imgui.combo("source", idx, list(st.SOURCES))
    _record(app, "source")
    if changed and st.SOURCES[idx] != "script":
        st.set_source(app, st.SOURCES[idx])
    elif changed:
        app.source = "script"   # wait for a path
    if app.source == "script" or st.SOURCES[idx] == "script":
        _, app.script_path = imgui.input_text("script CSV", app.script_path)
        if imgui.button("use script"):
            st.set_source(app, "script")
    imgui.text_disabled("drag or click in the eye view: new look point")


def run_panel(app: AppState) -> None:
    if not imgui.collapsing_header("Run", imgui.TreeNodeFlags_.default_open):
        return
    imgui.push_item_width(120)
    changed, seed = imgui.input_int("seed", app.seed)
    imgui.pop_item_width()
    if changed and seed >= 0:
        st.reset(app, seed)          # a new seed must start over
    imgui.same_line()
    if imgui.button("reset (R)"):
        st.reset(app)
    imgui.same_line()
    if imgui.button("resume" if app.paused else "pause"):
        st.set_paused(app, not app.paused)
    _, app.preset_path = imgui.input_text("preset", app.preset_path)
    if imgui.button("save preset"):
        st.save_preset(app, app.preset_path)
    imgui.same_line()
    if imgui.button("load preset"):
        st.load_preset(app, app.preset_path)


def compare_panel(app: AppState) -> None:
    if not imgui.collapsing_header("Compare", imgui.TreeNodeFlags_.default_open):
        return
    changed, on = imgui.checkbox("compare two eye pairs", app.compare)
    _record(app, "compare")
    if changed:
        st.set_compare(app, on)
    if not app.compare:
        return
    imgui.text("controls edit:")
    for i, name in enumerate(("A", "B", "both")):
        imgui.same_line()
        if imgui.radio_button(name, app.edit == i):
            app.edit = i
    changed, on = imgui.checkbox("blind", app.blind)
    if changed:
        st.set_blind(app, on)
    if app.blind:
        imgui.same_line()
        if imgui.button("hide" if app.revealed else "reveal"):
            app.revealed = not app.revealed
        if app.revealed:
            left = app.placement()[0].name
            imgui.text(f"left is {left}, right is {'B' if left == 'A' else 'A'}")


def display_panel(app: AppState) -> None:
    if not imgui.collapsing_header("Display"):
        return
    _, app.render_scale = imgui.slider_float("eye resolution", app.render_scale,
                                             app.min_render_scale, 1.0, "%.2f")
    imgui.text_disabled("F1 panels, space pause, R reset, S screenshot")


def controls_window(app: AppState, rect: tuple[int, int, int, int]) -> None:
    _place(rect)
    imgui.begin("Controls", None, _FIXED)
    model_panel(app)
    source_panel(app)
    run_panel(app)
    compare_panel(app)
    display_panel(app)
    if app.message:
        imgui.separator()
        imgui.text_wrapped(app.message)
    imgui.end()


def _time_plot(title: str, w: dict, key: str, window_s: float, height: float,
               legend: bool) -> None:
    # (no frame: it would only repeat the panel's colour, at a cost per pixel)
    flags = (implot.Flags_.no_menus | implot.Flags_.no_frame
             | (0 if legend else implot.Flags_.no_legend))
    if implot.begin_plot(f"##{title}", imgui.ImVec2(-1, height), flags):
        implot.setup_axes("t (s)", f"{title} (deg)", 0, implot.AxisFlags_.auto_fit)
        if legend:
            implot.setup_legend(implot.Location_.north_west, implot.LegendFlags_.horizontal)
        implot.setup_axis_limits(implot.ImAxis_.x1, -window_s, 0.0, implot.Cond_.always)
        t = w["t_s"]
        for label, col in (("tracked", f"{key}"), ("clean eye", f"{key}_clean"),
                           ("target", f"{key}_target")):
            implot.plot_line(label, t, np.ascontiguousarray(w[col]),
                             implot.Spec(line_color=_COLORS[label], line_weight=1.5))
        # PSOs and microsaccades marked on the clean trace (drawn only when present)
        for label, code in (("PSO", st.EV_PSO), ("microsaccade", st.EV_MICRO)):
            m = w["event"] == code
            if m.any():
                implot.plot_scatter(label, np.ascontiguousarray(t[m]),
                                    np.ascontiguousarray(w[f"{key}_clean"][m]),
                                    implot.Spec(marker_fill_color=_COLORS[label],
                                                marker_line_color=_COLORS[label],
                                                marker_size=2.0))
        implot.end_plot()


def _psd_plot(app: AppState, height: float) -> None:
    side = app.plotted
    psd = side.psd
    alpha = side.params.jitter.alpha
    if implot.begin_plot("##psd", imgui.ImVec2(-1, height),
                         implot.Flags_.no_menus | implot.Flags_.no_frame):
        fit = implot.AxisFlags_.auto_fit if psd is not None else 0
        implot.setup_axes("f (Hz)", "jitter PSD (deg^2/Hz)", fit, fit)
        implot.setup_axis_scale(implot.ImAxis_.x1, implot.Scale_.log10)
        implot.setup_axis_scale(implot.ImAxis_.y1, implot.Scale_.log10)
        if psd is None:     # no data yet (or jitter off): sensible empty axes
            implot.setup_axis_limits(implot.ImAxis_.x1, 0.5, 500.0, implot.Cond_.always)
            implot.setup_axis_limits(implot.ImAxis_.y1, 1e-8, 1e-3, implot.Cond_.always)
        implot.setup_legend(implot.Location_.north_east)
        if psd is not None:
            if psd.f_plot is not None and psd.p_plot is not None:
                implot.plot_line("PSD", psd.f_plot, psd.p_plot,
                                 implot.Spec(line_color=_COLORS["clean eye"]))
            if psd.slope is not None and psd.fit_band_hz is not None:
                f = np.array(psd.fit_band_hz)
                lf = np.log10(f)
                mid = lf.mean()
                y_mid = psd.intercept + psd.slope * mid
                implot.plot_line(f"fit {psd.slope:+.2f}", f, 10 ** (y_mid + psd.slope * (lf - mid)),
                                 implot.Spec(line_color=_COLORS["target"], line_weight=2))
                implot.plot_line(f"target {-alpha:+.2f}", f, 10 ** (y_mid - alpha * (lf - mid)),
                                 implot.Spec(line_color=_COLORS["tracked"], line_weight=2))
        implot.end_plot()


def plots_window(app: AppState, rect: tuple[int, int, int, int]) -> None:
    _place(rect)
    imgui.begin("Plots", None, _FIXED | imgui.WindowFlags_.no_title_bar
                | imgui.WindowFlags_.no_scrollbar)
    side = app.plotted
    psd = side.psd
    slope = "-" if psd is None or psd.slope is None else f"{psd.slope:+.2f}"
    if psd is not None and psd.slope_se is not None:
        slope += f" +- {1.96 * psd.slope_se:.2f}"
    title = f"side {side.name}: " if app.compare and not (app.blind and not app.revealed) else ""
    text = f"{title}last {app.plot_window_s:g} s;  "
    if side.params.jitter.enabled:
        text += f"jitter PSD slope {slope} (target {-side.params.jitter.alpha:+.2f})"
    p = side.params
    if p.drift.enabled or p.microsaccade.enabled:
        d, rate = st.fixational_stats(side.sim, app.psd_window_s)
        if d is not None:
            text += f"  drift D {d:.3f} deg^2/s (set {p.drift.diffusion_deg2_s:.3f})"
        if rate is not None:
            text += f"  microsaccades {rate:.2f}/s"
    imgui.text(text)
    avail = imgui.get_content_region_avail()
    h = avail.y
    # about one point per pixel column: more only costs (software) rasterisation
    w = side.history.window(app.plot_window_s, max_points=max(100, int(avail.x / 3)))
    if imgui.begin_table("plots", 3, imgui.TableFlags_.sizing_stretch_same):
        imgui.table_next_column()
        _time_plot("x", w, "x", app.plot_window_s, h - 4, True)
        imgui.table_next_column()
        _time_plot("y", w, "y", app.plot_window_s, h - 4, False)
        imgui.table_next_column()
        _psd_plot(app, h - 4)
        imgui.end_table()
    imgui.end()


def status_overlay(app: AppState) -> None:
    """Frame time, simulated time and pause state, top-left, always shown."""
    imgui.set_next_window_pos(imgui.ImVec2(8, 8), imgui.Cond_.always)
    imgui.set_next_window_bg_alpha(0.45)
    flags = (imgui.WindowFlags_.no_decoration | imgui.WindowFlags_.always_auto_resize
             | imgui.WindowFlags_.no_inputs | imgui.WindowFlags_.no_focus_on_appearing
             | imgui.WindowFlags_.no_nav | imgui.WindowFlags_.no_saved_settings)
    imgui.begin("##status", None, flags)
    ms = app.frame_time_ms()
    fps = 1000.0 / ms if ms > 0 else 0.0
    s = app.sides[0].state
    label = s.label if s is not None else ""
    res = "" if app.render_scale >= 0.999 else f"   eyes at {app.render_scale:.2f}x"
    imgui.text(f"{ms:5.1f} ms/frame ({fps:4.0f} fps)   t = {app.t_ns / 1e9:7.2f} s"
               f"{'   PAUSED' if app.paused else ''}   {label}{res}")
    imgui.end()


def side_labels(app: AppState, lay: Layout) -> None:
    """Compare mode: a label above each eye pair (hidden while blind)."""
    if len(app.sides) < 2:
        return
    dl = imgui.get_foreground_draw_list()
    col = imgui.get_color_u32(imgui.ImVec4(1, 1, 1, 0.9))
    for side, (x, y, w, _h) in zip(app.placement(), lay.eyes):
        text = app.label(side)
        tw = imgui.calc_text_size(text).x
        dl.add_text(imgui.ImVec2(x + (w - tw) / 2, y + 40), col, text)


def gui(app: AppState, lay: Layout) -> None:
    """The whole interface for one frame."""
    status_overlay(app)
    side_labels(app, lay)
    if lay.controls is not None:
        controls_window(app, lay.controls)
    if lay.plots is not None:
        plots_window(app, lay.plots)
