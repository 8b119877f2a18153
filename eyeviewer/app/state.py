"""The viewer's state and the actions that change it (no GL, no GUI imports).

The GUI is functions of this state (ARCHITECTURE.md, principle 3): panels read
:class:`AppState` and call the actions below; the actions change the model
through the :class:`~eyeviewer.sim.Simulator`'s public API only.  Everything
here runs without a display, so it is tested on its own as well.

Time: the simulation follows a :class:`Clock`.  :class:`WallClock` maps
``perf_counter_ns`` to simulated nanoseconds by integer addition only (no
accumulated float steps), so simulated and real time never drift apart;
:class:`FixedClock` advances a fixed step per frame (scripted runs, tests).
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from ..sim import EyeState, InteractiveSource, LookPointSource, Params, ParamError, Simulator
from ..sim.sources import SourceError
from ..source_spec import make_source

NS = 1_000_000_000

#: Sources the switcher offers; "script" needs a file path.
SOURCES = ("interactive", "calibration", "reading", "random", "freeview", "script")


# --------------------------------------------------------------------- clocks
class WallClock:
    """Simulated time = wall-clock time since start, minus the time spent paused.

    ``now_ns`` is injectable for tests.  Simulated ns are ``origin + (now - t0)``
    with integers only, so there is no drift however long the run.
    """

    def __init__(self, now_ns: Callable[[], int] = time.perf_counter_ns) -> None:
        self._now = now_ns
        self.restart(0)

    def restart(self, sim_ns: int) -> None:
        """Continue from simulated time ``sim_ns`` as of now."""
        self._origin = int(sim_ns)
        self._t0 = self._now()

    def sim_ns(self) -> int:
        return self._origin + (self._now() - self._t0)


class FixedClock:
    """A fixed step per frame (deterministic: scripted runs and tests)."""

    def __init__(self, step_ns: int = NS // 60) -> None:
        self.step_ns = int(step_ns)
        self._t = 0

    def restart(self, sim_ns: int) -> None:
        self._t = int(sim_ns)

    def sim_ns(self) -> int:
        self._t += self.step_ns
        return self._t


# -------------------------------------------------------------------- history
HISTORY_KEYS = ("t_ns", "x_target", "y_target", "x_clean", "y_clean", "x", "y", "event")
#: the history's ``event`` column: what each sample shows (the plots mark them)
EV_FIX, EV_SAC, EV_MICRO, EV_PSO, EV_BLINK = 0, 1, 2, 3, 4


def sample_events(sim: Simulator, block: object) -> NDArray[np.float64]:
    """Per sample of ``block``: fixation, saccade, microsaccade, PSO or blink (EV_*)."""
    t = block["t_ns"]  # type: ignore[index]
    lab = block["label"]  # type: ignore[index]
    seg = sim.timeline
    i = np.clip(np.searchsorted(seg["t0"], t, side="right") - 1, 0, max(seg.n - 1, 0))
    ev = np.where(lab == 3, EV_PSO,
                  np.where(lab == 2, EV_BLINK, np.where(lab == 1, EV_SAC, EV_FIX)))
    if seg.n:
        ev = np.where((lab == 1) & (seg["sub"][i] == 2), EV_MICRO, ev)
    return ev.astype(np.float64)


class History:
    """The last samples of one simulator, for the live plots (column arrays)."""

    def __init__(self, capacity: int = 1 << 16) -> None:
        self.capacity = capacity
        self.cols = {k: np.zeros(capacity, dtype=np.int64 if k == "t_ns" else np.float64)
                     for k in HISTORY_KEYS}
        self.n = 0

    def clear(self) -> None:
        self.n = 0

    def append(self, block: object) -> None:
        """Append a :class:`~eyeviewer.sim.SampleBlock` (or any mapping of columns)."""
        t = block["t_ns"]  # type: ignore[index]
        k = int(t.size)
        if k == 0:
            return
        if k >= self.capacity:
            for key in HISTORY_KEYS:
                self.cols[key][:] = block[key][-self.capacity:]  # type: ignore[index]
            self.n = self.capacity
            return
        if self.n + k > self.capacity:
            keep = min(self.n, self.capacity // 2)
            for col in self.cols.values():
                col[:keep] = col[self.n - keep:self.n]
            self.n = keep
        for key in HISTORY_KEYS:
            self.cols[key][self.n:self.n + k] = block[key]  # type: ignore[index]
        self.n += k

    def window(self, seconds: float, max_points: int = 800) -> dict[str, NDArray]:
        """The samples of the last ``seconds`` (t in s, relative to the newest),
        decimated to at most ``max_points`` per column."""
        t = self.cols["t_ns"][:self.n]
        if self.n == 0:
            return {k: np.zeros(0) for k in ("t_s", *HISTORY_KEYS[1:])}
        start = int(np.searchsorted(t, t[-1] - int(seconds * NS)))
        step = max(1, math.ceil((self.n - start) / max_points))
        sl = slice(start, self.n, step)
        out = {k: self.cols[k][sl] for k in HISTORY_KEYS[1:]}
        out["t_s"] = (t[sl] - t[-1]) / NS
        return out


# ------------------------------------------------------------------------ PSD
@dataclass(frozen=True)
class Psd:
    """Welch PSD of the clean jitter (x and y averaged) and its fitted slope."""
    f_hz: NDArray[np.float64]
    p: NDArray[np.float64]
    slope: float | None            # fitted log-log slope (compare with -alpha)
    fit_band_hz: tuple[float, float] | None
    intercept: float = 0.0         # log10 P at log10 f = 0 of the fitted line
    f_plot: NDArray[np.float64] | None = None   # log-binned for drawing (<= 120 points)
    p_plot: NDArray[np.float64] | None = None
    slope_se: float | None = None  # standard error of the slope (log-bin regression)


def log_bins(f: NDArray, p: NDArray, n: int = 120) -> tuple[NDArray, NDArray]:
    """Geometric-mean frequency and mean power in ``n`` log-spaced bins (empty bins dropped)."""
    edges = np.geomspace(f[0], f[-1] * 1.0001, n + 1)
    idx = np.clip(np.searchsorted(edges, f, side="right") - 1, 0, n - 1)
    cnt = np.bincount(idx, minlength=n)
    keep = cnt > 0
    lf = np.bincount(idx, weights=np.log(f), minlength=n)[keep] / cnt[keep]
    pm = np.bincount(idx, weights=p, minlength=n)[keep] / cnt[keep]
    return np.exp(lf), pm


def jitter_probe_params(p: Params) -> Params:
    """Parameters of the jitter probe: the same jitter, nothing else, sampled
    uniformly on the noise grid (no blinks, tracker noise, period jitter, nor any
    of the human-like fixational movements)."""
    return p.replace(**{"blink.enabled": False, "tracker.enabled": False,
                        "sampling.rate_hz": p.clock.noise_rate_hz,
                        "sampling.period_sd_ms": 0.0, "pupil.unrest": False,
                        "sampling.clock": "chapter", "drift.enabled": False,
                        "tremor.enabled": False, "microsaccade.enabled": False,
                        "pso.enabled": False, "corrective.enabled": False})


def fit_band_hz(p: Params, fs_hz: float, df_hz: float) -> tuple[float, float] | None:
    """The band over which the PSD slope is fitted: where the 4-pole tilt filter's
    slope is -alpha by design (a factor 3 inside its band edges: nearer, the
    shelves roll off), above the Welch resolution, below 0.4 fs; None if
    narrower than a factor 3."""
    from ..sim.params import jitter_band_hz
    j = p.jitter
    lo, hi = jitter_band_hz(j.f0_hz, p.clock.noise_rate_hz, j.f_lo_hz, j.f_hi_hz)
    lo = max(lo * 3.0, 3 * df_hz)
    hi = min(hi / 3.0, 0.4 * fs_hz)
    return (lo, hi) if hi > 3 * lo else None


def compute_psd(x: NDArray, y: NDArray, fs_hz: float, p: Params,
                nperseg: int = 1024) -> Psd | None:
    """PSD of the jitter signals ``x``, ``y`` (deg, uniform at ``fs_hz``)."""
    import scipy.signal as ss
    if x.size < nperseg or not np.any(x):
        return None
    f, px = ss.welch(x, fs=fs_hz, nperseg=nperseg)
    _, py = ss.welch(y, fs=fs_hz, nperseg=nperseg)
    pp = 0.5 * (px + py)
    f, pp = f[1:], pp[1:]
    band = fit_band_hz(p, fs_hz, fs_hz / nperseg)
    slope, icpt, se = None, 0.0, None
    if band is not None:
        m = (f >= band[0]) & (f <= band[1]) & (pp > 0)
        if m.sum() >= 4:
            # log-spaced weights: fit on log bins so high frequencies do not dominate
            lf, lp = np.log10(f[m]), np.log10(pp[m])
            edges = np.linspace(lf[0], lf[-1] + 1e-9, 13)
            idx = np.digitize(lf, edges)
            bx = np.array([lf[idx == i].mean() for i in np.unique(idx)])
            by = np.array([lp[idx == i].mean() for i in np.unique(idx)])
            if bx.size >= 4:
                coef, cov = np.polyfit(bx, by, 1, cov=True)
                slope, icpt = float(coef[0]), float(coef[1])
                se = float(np.sqrt(cov[0, 0]))
    fb, pb = log_bins(f, pp)
    return Psd(f, pp, slope, band, icpt, fb, pb, se)


def fixational_stats(sim: Simulator, window_s: float) -> tuple[float | None, float | None]:
    """Drift diffusion constant (deg^2/s, per axis) and microsaccade rate (1/s) of
    the last ``window_s`` of the planned timeline: the statistics that describe
    the drift-and-microsaccade model (its spectrum is not a single power law).

    D is from the mean squared displacement over 50 ms within fixations,
    ``<dx^2> = 2 D t``; the rate counts microsaccades per second of fixation.
    """
    seg = sim.timeline
    t_end = int(round(sim.time_s * NS))
    t_start = t_end - int(window_s * NS)
    sel = (seg["t1"] > t_start) & (seg["t0"] < t_end)
    fix = sel & (seg["kind"] == 0)
    fix_s = float(np.sum(np.minimum(seg["t1"][fix], t_end)
                         - np.maximum(seg["t0"][fix], t_start))) / NS
    micro = int(np.sum(sel & (seg["kind"] == 1) & (seg["sub"] == 2)))
    rate = micro / fix_s if fix_s > 0 and sim.params.microsaccade.enabled else None
    d = None
    if sim.params.drift.enabled:
        lag = int(0.05 * NS)
        ts = np.arange(t_start, t_end - lag, lag, dtype=np.int64)
        ts = ts[ts >= 0]
        if ts.size > 4:
            gi = ts // int(NS / sim._dx.fs_hz)
            gl = (ts + lag) // int(NS / sim._dx.fs_hz)
            try:
                dx = sim._dx.at_index(gl) - sim._dx.at_index(gi)
                dy = sim._dy.at_index(gl) - sim._dy.at_index(gi)
                d = float(np.mean(np.r_[dx, dy] ** 2) / (2 * 0.05))
            except RuntimeError:      # outside the retained window
                d = None
    return d, rate


# ----------------------------------------------------------------------- sides
@dataclass
class Side:
    """One eye pair: its simulator, a jitter probe, and the recent samples.

    The probe is a second :class:`Simulator` with the same seed and the same
    jitter parameters but a fixed look point and nothing else; every random
    stream is its own generator spawned from the seed, so the probe's clean x/y
    equal the jitter component of the main simulator (read through the public
    API only).
    """
    name: str
    sim: Simulator
    probe: Simulator
    history: History = field(default_factory=History)
    jitter: deque = field(default_factory=deque)    # blocks of (x, y) probe samples
    jitter_keep_s: float = 16.0
    _jitter_n: int = 0
    state: EyeState | None = None
    psd: Psd | None = None

    @classmethod
    def create(cls, name: str, params: Params, seed: int, source: LookPointSource) -> "Side":
        sim = Simulator(params, seed=seed, source=source)
        probe = Simulator(jitter_probe_params(params), seed=seed, source=InteractiveSource())
        side = cls(name, sim, probe)
        side.state = sim.state()
        return side

    @property
    def params(self) -> Params:
        return self.sim.params

    def set_params(self, params: Params) -> None:
        self.sync_probe()               # the probe changes at the same instant
        self.sim.set_params(params)
        self.probe.set_params(jitter_probe_params(params))

    def reset(self, seed: int) -> None:
        self.sim.reset(seed)
        self.probe.reset(seed)
        self.history.clear()
        self.jitter.clear()
        self._jitter_n = 0
        self.psd = None
        self.state = self.sim.state()

    def advance_to_ns(self, t_ns: int) -> None:
        self.state = self.sim.advance_to_ns(t_ns)
        block = self.sim.pop_samples()
        cols = dict(block.cols)
        cols["event"] = sample_events(self.sim, block)
        self.history.append(cols)

    def sync_probe(self) -> None:
        """Bring the jitter probe to the simulator's time.  It is advanced lazily
        (when the PSD is computed, or before a parameter change), in one call
        instead of one per frame; its samples are the same either way."""
        t_ns = int(round(self.sim.time_s * NS))
        if t_ns > int(round(self.probe.time_s * NS)):
            self.probe.advance_to_ns(t_ns)
        s = self.probe.pop_samples()
        if len(s):
            self.jitter.append((s["x_clean"].copy(), s["y_clean"].copy()))
            self._jitter_n += len(s)
            keep = int(self.jitter_keep_s * self.probe.params.sampling.rate_hz)
            while self._jitter_n - self.jitter[0][0].size >= keep:
                self._jitter_n -= self.jitter.popleft()[0].size

    def jitter_window(self, seconds: float) -> tuple[NDArray, NDArray]:
        self.sync_probe()
        fs = self.probe.params.sampling.rate_hz
        n = int(seconds * fs)
        if not self.jitter:
            return np.zeros(0), np.zeros(0)
        x = np.concatenate([b[0] for b in self.jitter])[-n:]
        y = np.concatenate([b[1] for b in self.jitter])[-n:]
        return x, y


def source_from_spec(spec: str, script_path: str = "",
                     params: Params | None = None) -> LookPointSource:
    """A fresh source for the switcher's choice (SourceError if it cannot be built)."""
    if spec == "script":
        if not script_path.strip():
            raise SourceError("choose a script file (CSV x_deg,y_deg[,duration_s]) first")
        return make_source("script:" + script_path.strip())
    return make_source(spec, params)


def source_spec(source: LookPointSource) -> str:
    name = getattr(source, "name", "random")
    return name if name in SOURCES else "random"


# ------------------------------------------------------------------ app state
@dataclass
class AppState:
    """Everything the viewer shows and edits.  Built by :func:`make_app_state`."""
    sides: list[Side]
    seed: int
    clock: WallClock | FixedClock
    source: str = "interactive"
    script_path: str = ""
    preset_path: str = "preset.toml"
    paused: bool = False
    show_panels: bool = True
    compare: bool = False
    blind: bool = False
    revealed: bool = False
    swapped: bool = False             # blind: side B is drawn on the left
    edit: int = 0                     # compare: which side the controls edit (2: both)
    plot_window_s: float = 5.0
    psd_window_s: float = 16.0
    psd_every_s: float = 0.5
    pointer_target: tuple[float, float] | None = None   # last target set by the mouse
    dragging: bool = False
    frame_ms: deque = field(default_factory=lambda: deque(maxlen=120))
    message: str = ""
    screenshot_requests: list[str] = field(default_factory=list)
    quit: bool = False
    render_scale: float = 1.0         # eyes' internal resolution / window resolution
    min_render_scale: float = 0.25
    ui_rects: dict[str, tuple[float, float, float, float]] = field(default_factory=dict)
    blind_rng: np.random.Generator = field(default_factory=np.random.default_rng)
    t_ns: int = 0                     # simulated time of the last tick (int ns)
    _last_psd_ns: int = -NS * 3600

    # ---- queries ------------------------------------------------------------
    @property
    def edited(self) -> list[Side]:
        """The sides the control panel edits."""
        if not self.compare or len(self.sides) == 1:
            return self.sides[:1]
        return list(self.sides) if self.edit == 2 else [self.sides[self.edit]]

    @property
    def plotted(self) -> Side:
        return self.edited[0]

    def placement(self) -> list[Side]:
        """Sides in screen order, left to right."""
        if len(self.sides) == 2 and self.swapped:
            return [self.sides[1], self.sides[0]]
        return list(self.sides)

    def label(self, side: Side) -> str:
        if self.blind and not self.revealed:
            return ("left", "right")[self.placement().index(side)]
        j = "jitter on" if side.params.jitter.enabled else "jitter off"
        return f"{side.name} ({j})"

    def display_state(self, side: Side) -> EyeState:
        """The state to draw: the look point is drawn where the user put it."""
        st = side.state if side.state is not None else side.sim.state()
        if self.pointer_target is not None and isinstance(side.sim.source, InteractiveSource):
            return replace(st, target_x_deg=self.pointer_target[0],
                           target_y_deg=self.pointer_target[1])
        return st

    def frame_time_ms(self) -> float:
        return float(np.median(self.frame_ms)) if self.frame_ms else 0.0


def make_app_state(params: Params, source: LookPointSource, seed: int = 0,
                   compare: bool = False, clock: WallClock | FixedClock | None = None
                   ) -> AppState:
    """The initial state: one side, or two in compare mode (jitter on vs off)."""
    spec = source_spec(source)
    app = AppState(sides=[Side.create("A", params, seed, source)], seed=int(seed),
                   clock=clock or WallClock(), source=spec,
                   script_path=str(getattr(source, "path", "")))
    if compare:
        set_compare(app, True)
    app.clock.restart(0)
    app.message = ""
    return app


# -------------------------------------------------------------------- actions
def tick(app: AppState) -> None:
    """Advance every side to the clock's time (unless paused); refresh the PSD."""
    if app.paused:
        return
    t = app.clock.sim_ns()
    if t <= app.t_ns:
        return
    app.t_ns = t
    for s in app.sides:
        s.advance_to_ns(t)
    if t - app._last_psd_ns >= int(app.psd_every_s * NS):
        app._last_psd_ns = t
        update_psd(app)


def update_psd(app: AppState) -> None:
    for s in app.sides:
        s.jitter_keep_s = app.psd_window_s
        x, y = s.jitter_window(app.psd_window_s)
        s.psd = compute_psd(x, y, s.probe.params.sampling.rate_hz, s.params)


def set_paused(app: AppState, paused: bool) -> None:
    if paused == app.paused:
        return
    app.paused = paused
    if not paused:
        app.clock.restart(app.t_ns)


def reset(app: AppState, seed: int | None = None) -> None:
    """Start over at t = 0 (same seed unless given); the sources start over too."""
    if seed is not None:
        app.seed = int(seed)
    for s in app.sides:
        s.reset(app.seed)
    app.pointer_target = None
    app._last_psd_ns = -NS * 3600
    app.t_ns = 0
    app.clock.restart(0)
    app.message = f"reset (seed {app.seed})"


def set_target(app: AppState, x_deg: float, y_deg: float) -> None:
    """A new look point for every side (the same look points in compare mode)."""
    if not (math.isfinite(x_deg) and math.isfinite(y_deg)):
        return
    x_deg = float(np.clip(x_deg, -60.0, 60.0))
    y_deg = float(np.clip(y_deg, -45.0, 45.0))
    for s in app.sides:
        s.sim.set_target(x_deg, y_deg)
    app.pointer_target = (x_deg, y_deg)
    app.source = "interactive"


def apply_param(app: AppState, dotted: str, value: object) -> bool:
    """Set one parameter on the edited side(s) at once; False (with a message)
    if the value is not allowed."""
    try:
        new = [s.params.replace(**{dotted: value}) for s in app.edited]
    except ParamError as e:
        app.message = str(e)
        return False
    for s, p in zip(app.edited, new):
        s.set_params(p)
    app._last_psd_ns = -NS * 3600 if dotted.startswith("jitter.") else app._last_psd_ns
    return True


def set_params(app: AppState, params: Params, sides: list[Side] | None = None) -> None:
    """Whole parameter sets (a loaded preset) for the edited side(s)."""
    sides = app.edited if sides is None else sides
    need_reset = any(params.clock != s.params.clock for s in sides)
    for s in sides:
        if need_reset:
            s.sim = Simulator(params, seed=app.seed, source=s.sim.source)
            s.probe = Simulator(jitter_probe_params(params), seed=app.seed,
                                source=InteractiveSource())
        else:
            s.set_params(params)
    if need_reset:   # the clocks changed: everything starts over together
        reset(app)


def set_source(app: AppState, spec: str, script_path: str | None = None) -> bool:
    """Switch the look point source of every side; False (with a message) on error."""
    if script_path is not None:
        app.script_path = script_path
    try:
        sources = [source_from_spec(spec, app.script_path, s.params) for s in app.sides]
    except SourceError as e:
        app.message = str(e)
        return False
    for s, src in zip(app.sides, sources):
        s.sim.set_source(src)
    app.source = spec
    app.pointer_target = None
    app.message = f"source: {spec}"
    return True


def set_compare(app: AppState, on: bool) -> None:
    """Compare mode: side B gets A's parameters with jitter off; both restart
    together so that they share the seed, the clock and the look points."""
    if on == app.compare and len(app.sides) == (2 if on else 1):
        return
    app.compare = on
    a = app.sides[0]
    if on:
        pa = a.params.replace(**{"jitter.enabled": True})
        a.set_params(pa)
        src = (source_from_spec(app.source, app.script_path, pa) if app.source != "interactive"
               else InteractiveSource())
        app.sides = [a, Side.create("B", pa.replace(**{"jitter.enabled": False}), app.seed, src)]
    else:
        app.sides = [a]
        app.blind = app.revealed = app.swapped = False
        app.edit = 0
    reset(app)


def set_blind(app: AppState, on: bool) -> None:
    """Blind: randomise which side is drawn where and hide the labels."""
    app.blind = on
    app.revealed = False
    if on:
        app.swapped = bool(app.blind_rng.integers(2))


def request_screenshot(app: AppState, path: str | Path | None = None) -> str:
    if path is None:
        path = time.strftime("eyeviewer-%Y%m%d-%H%M%S.png")
    app.screenshot_requests.append(str(path))
    return str(path)


def save_preset(app: AppState, path: str) -> None:
    try:
        from ..io.presets import save_preset as _save
        _save(app.edited[0].params, path)
        app.message = f"saved {path}"
    except Exception as e:  # shown in the status line, not raised
        app.message = f"cannot save {path}: {e}"


def load_preset(app: AppState, path: str) -> None:
    try:
        from ..io.presets import load_preset as _load
        params = _load(path)
    except Exception as e:
        app.message = f"cannot load {path}: {e}"
        return
    set_params(app, params)
    app.message = f"loaded {path}"
