"""The Simulator: one model, a streaming API for the render loop and a batch API.

How the model is computed (MODEL.md section 4 allows any implementation that is
equivalent in distribution; the statistics of section 8 are the contract):

* Time is int64 nanoseconds throughout (exact for runs of days).
* The *event timeline* (fixations and saccades) and the *blink schedule* are
  generated forward in time from their own random streams; every event boundary
  lies on the grid of the simulation step ``h``.  A saccade lasting ``dt`` (main
  sequence) occupies ``ceil(dt / h)`` steps, exactly as the chapter's loop
  ``while t < dt: ...; t += h`` does; its position is the closed form
  ``C_{i-1} + H((t - t0) / dt) (C_i - C_{i-1})``, evaluated at any instant.
* The jitter and pupil-unrest noises are filtered-noise processes on their own
  clock (``clock.noise_rate_hz``, default 1 kHz, always above twice the band's
  upper edge), started in their stationary state and held between grid points.
* The tracker's sampling clock draws periods N(1000/F, sd) ms, clipped below at
  1 ns so that time strictly increases (Params refuses an sd for which more than
  5 % of periods would be clipped); tracker noise is drawn per sample.

Each random stream (timeline, source, blinks, jitter x, jitter y, pupil,
sampling periods, tracker noise) is its own ``numpy.random.Generator``, spawned
from the seed, consumed in time order.  So the samples are the same whether the
run is one batch call or many small ``advance`` steps, and switching one
component off (jitter, say) leaves every other stream exactly as it was.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from scipy.signal import sosfilt

from .noise import (NoiseProcess, band_sos, coloured_filter, ou_sos, persistent_sos,
                    steady_state_zi, tilt_filter_sos)
from .params import Params, jitter_band_hz
from .recording import LABELS, Recording, SampleBlock, build_events
from .saccade import beta_profile, pso_response, quintic
from .schedule import BlinkSchedule, LossSchedule, covered
from .sources import FreeViewSource, InteractiveSource, LookPointSource, RandomSource
from .timeline import BLINK, FIX, OPEN, PSO, SAC, Segments, Timeline

NS = 1_000_000_000
__all__ = ["EyeState", "Simulator", "simulate", "OPEN", "FIX", "SAC", "BLINK", "PSO"]
#: every random stream, by name; new ones go at the end (a stream is the seed's
#: child at its index, so the earlier ones stay what they were)
STREAMS = ("timeline", "source", "blink", "jitter_x", "jitter_y", "pupil", "period", "tracker",
           "micro", "pso", "corrective", "drift_x", "drift_y", "tremor_x", "tremor_y",
           "dropout", "tracker_colour", "profile", "tracker_level", "drift_vx", "drift_vy",
           "session")


@dataclass(frozen=True)
class EyeState:
    """The eye at one instant (clean signal: what renderers and animation use).

    Attributes
    ----------
    t_s : simulation time (s).
    x_deg, y_deg : gaze (deg), look point + saccade + jitter, no tracker noise.
    target_x_deg, target_y_deg : the current look point C_i (deg).
    pupil_mm : pupil diameter (mm).
    lid_openness : 1 open, 0 shut (blinks).
    lid_follow_deg : upper-lid rotation from eyelid-gaze coupling (deg, + up).
    label : "fixation", "saccade" or "blink".
    """
    t_s: float
    x_deg: float
    y_deg: float
    target_x_deg: float
    target_y_deg: float
    pupil_mm: float
    lid_openness: float
    lid_follow_deg: float
    label: str


def _noise_filter(alpha: float, f0_hz: float, fs_hz: float, f_lo_hz: float | None,
                  f_hi_hz: float | None) -> tuple[NDArray[np.float64] | None, int]:
    """The 1/f^alpha filter (None: white, alpha = 0) and its settling length.

    The settling length is the number of grid values for the filter to reach its
    stationary state: five time constants of its slowest pole, ``5 / (2 pi f_lo)``
    (state left: e^-5 = 0.7 %).
    """
    lo, hi = jitter_band_hz(f0_hz, fs_hz, f_lo_hz, f_hi_hz)
    settle = int(math.ceil(5.0 / (2.0 * math.pi * lo) * fs_hz))
    sos = None if alpha == 0.0 else tilt_filter_sos(alpha, f0_hz, fs_hz, lo, hi)
    return sos, settle


def _jitter_filter(p: Params) -> tuple[NDArray[np.float64] | None, int]:
    j = p.jitter
    return _noise_filter(j.alpha, j.f0_hz, p.clock.noise_rate_hz, j.f_lo_hz, j.f_hi_hz)


def _pupil_filter(p: Params) -> tuple[NDArray[np.float64] | None, int]:
    q = p.pupil
    return _noise_filter(q.alpha, q.f0_hz, p.clock.noise_rate_hz, None, None)


def _drift_filter(p: Params) -> tuple[NDArray[np.float64], int]:
    d = p.drift
    fs = p.clock.noise_rate_hz
    sos = ou_sos(d.diffusion_deg2_s, d.tau_s, fs)
    if d.corner_hz is not None:
        from scipy.signal import butter
        sos = np.vstack([sos, butter(1, min(d.corner_hz, 0.45 * fs), fs=fs, output="sos")])
    return sos, int(math.ceil(5.0 * d.tau_s * fs))


def _persistent_filter(p: Params) -> tuple[NDArray[np.float64], int]:
    d = p.drift
    fs = p.clock.noise_rate_hz
    return (persistent_sos(d.velocity_rms_deg_s, d.velocity_tau_s, d.tau_s, fs),
            int(math.ceil(5.0 * max(d.tau_s, d.velocity_tau_s) * fs)))


def _tremor_filter(p: Params) -> tuple[NDArray[np.float64], int]:
    r = p.tremor
    fs = p.clock.noise_rate_hz
    hi = min(r.f_hi_hz, 0.49 * fs)
    lo = min(r.f_lo_hz, 0.5 * hi)
    return band_sos(r.rms_deg, lo, hi, fs), int(math.ceil(5.0 / (2.0 * math.pi * lo) * fs))


class _Buffered:
    """Standard normals from one generator, drawn in chunks, consumed in order."""

    def __init__(self, rng: np.random.Generator, chunk: int = 1 << 16) -> None:
        self._rng = rng
        self._chunk = chunk
        self._buf = np.zeros(0)
        self._pos = 0

    def peek(self, k: int) -> NDArray[np.float64]:
        have = self._buf.size - self._pos
        if have < k:
            more = self._rng.standard_normal(max(k - have, self._chunk))
            self._buf = np.concatenate([self._buf[self._pos:], more]) if have else more
            self._pos = 0
        return self._buf[self._pos:self._pos + k]

    def take(self, k: int) -> NDArray[np.float64]:
        """The next ``k`` draws (a view: the buffer is replaced, never overwritten)."""
        out = self.peek(k)
        self._pos += k
        return out


class Simulator:
    """The eye-movement model with its own clocks.

    Parameters
    ----------
    params : model parameters (defaults: MODEL.md).
    seed : seed of every random stream.
    source : look point source (default: :class:`RandomSource`).

    Streaming: call :meth:`advance` once per rendered frame; it returns the
    :class:`EyeState` at the new time, and the tracker samples that fell in the
    step are collected for :meth:`pop_samples`.  :meth:`set_target` sets the next
    look point (interactive source), :meth:`set_params` changes the model live.
    """

    _CHUNK = 1 << 15

    def __init__(self, params: Params | None = None, seed: int = 0,
                 source: LookPointSource | None = None) -> None:
        self._params = params or Params()
        self.seed = int(seed)
        if source is None:
            fv = self._params.freeview
            source = FreeViewSource(fv) if fv.enabled else RandomSource()
        self.source = source
        self.reset()

    # ------------------------------------------------------------------ setup
    def reset(self, seed: int | None = None) -> None:
        """Start over at t = 0 with the same (or a new) seed and the same source."""
        if seed is not None:
            self.seed = int(seed)
        p = self._params
        ss = np.random.SeedSequence(self.seed).spawn(len(STREAMS))
        self._rng = {name: np.random.Generator(np.random.PCG64(s)) for name, s in zip(STREAMS, ss)}
        fs = p.clock.noise_rate_hz
        jsos, jsettle = _jitter_filter(p)
        psos, psettle = _pupil_filter(p)
        self._jx = NoiseProcess(jsos, fs, self._rng["jitter_x"], jsettle)
        self._jy = NoiseProcess(jsos, fs, self._rng["jitter_y"], jsettle)
        self._pupil = NoiseProcess(psos, fs, self._rng["pupil"], psettle)
        dsos, dsettle = _drift_filter(p)
        self._dx = NoiseProcess(dsos, fs, self._rng["drift_x"], dsettle)
        self._dy = NoiseProcess(dsos, fs, self._rng["drift_y"], dsettle)
        vsos, vsettle = _persistent_filter(p)
        self._vx = NoiseProcess(vsos, fs, self._rng["drift_vx"], vsettle)
        self._vy = NoiseProcess(vsos, fs, self._rng["drift_vy"], vsettle)
        tsos, tsettle = _tremor_filter(p)
        self._tx = NoiseProcess(tsos, fs, self._rng["tremor_x"], tsettle)
        self._ty = NoiseProcess(tsos, fs, self._rng["tremor_y"], tsettle)
        tr = p.tracker
        # the level changes slowly: its own grid, 50 points per relaxation time (held between)
        lfs = min(fs, 50.0 / tr.level_tau_s)
        self._level = NoiseProcess(ou_sos(1.0 / tr.level_tau_s, tr.level_tau_s, lfs), lfs,
                                   self._rng["tracker_level"], int(5 * tr.level_tau_s * lfs))
        self._procs = (self._jx, self._jy, self._pupil, self._dx, self._dy, self._tx, self._ty,
                       self._level, self._vx, self._vy)
        self._session_z = float(self._rng["session"].standard_normal())
        self._periods = _Buffered(self._rng["period"])
        self._tracker = _Buffered(self._rng["tracker"])
        self._colour_zi: NDArray[np.float64] | None = None
        self._colour_sos: NDArray[np.float64] | None = None
        self._t_ns = 0
        self._next_sample_ns = 0
        self._next_k = 0                   # index of the next sample on the grid clock
        self._pending: list[SampleBlock] = []
        self._blinks = BlinkSchedule(p, self._rng["blink"], self._grid)
        self._losses = LossSchedule(p, self._rng["dropout"], self._grid)
        self._tl = Timeline(p, self._rng, self.source, self._grid, self._drift_at)
        self._tl.start()

    def _drift_at(self, t_ns: int) -> tuple[float, float]:
        """The drift process at ``t_ns`` (0 when drift is off)."""
        d = self._params.drift
        if not d.enabled:
            return 0.0, 0.0
        if d.velocity_rms_deg_s > 0:
            return (self._dx.at_one(t_ns) + self._vx.at_one(t_ns),
                    self._dy.at_one(t_ns) + self._vy.at_one(t_ns))
        return self._dx.at_one(t_ns), self._dy.at_one(t_ns)

    @property
    def timeline(self) -> Segments:
        """The planned segments (read only): columns ``t0, t1`` (ns), ``kind``
        (0 fixation, 1 saccade, 3 PSO), ``sub`` (saccades: 0 primary, 1 corrective,
        2 micro), ``x0, y0, x1, y1, tx, ty`` (deg), ``dur`` (ns)."""
        return self._tl.seg

    @property
    def blinks(self) -> Segments:
        """The blink schedule (read only): columns ``t0, tc, t1`` (ns)."""
        return self._blinks.rows

    @property
    def params(self) -> Params:
        return self._params

    @property
    def time_s(self) -> float:
        return self._t_ns / NS

    def set_params(self, params: Params) -> None:
        """Change the model while running; takes effect from the current instant.

        Jitter and pupil filters are swapped with their state warmed up on the
        recent white noise (no restart transient); sigma, gains, toggles and
        tracker noise apply at once, the sampling rate from the next sample
        period on; saccade, fixation and blink parameters from the next event on.
        ``clock.noise_rate_hz`` cannot change while running (it defines the noise
        grid): reset instead.
        """
        old = self._params
        if params.clock.noise_rate_hz != old.clock.noise_rate_hz:
            raise ValueError("clock.noise_rate_hz cannot change while running; "
                             "create a new Simulator")
        self._params = params
        for part in (self._tl, self._blinks, self._losses):
            part.params = params
        jkeys = ("alpha", "f0_hz", "f_lo_hz", "f_hi_hz")
        if any(getattr(params.jitter, k) != getattr(old.jitter, k) for k in jkeys):
            sos = _jitter_filter(params)[0]
            self._jx.set_filter(sos, self._t_ns)
            self._jy.set_filter(sos, self._t_ns)
        if (params.pupil.alpha, params.pupil.f0_hz) != (old.pupil.alpha, old.pupil.f0_hz):
            self._pupil.set_filter(_pupil_filter(params)[0], self._t_ns)
        if params.drift != old.drift:
            sos = _drift_filter(params)[0]
            self._dx.set_filter(sos, self._t_ns)
            self._dy.set_filter(sos, self._t_ns)
            sos = _persistent_filter(params)[0]
            self._vx.set_filter(sos, self._t_ns)
            self._vy.set_filter(sos, self._t_ns)
        if params.tremor != old.tremor:
            sos = _tremor_filter(params)[0]
            self._tx.set_filter(sos, self._t_ns)
            self._ty.set_filter(sos, self._t_ns)
        if params.sampling.clock == "grid" and (params.sampling.rate_hz, params.sampling.clock) != (
                old.sampling.rate_hz, old.sampling.clock):
            # the grid is k / F from t = 0: continue at the first grid point not yet passed
            self._next_k = int(math.ceil(self._next_sample_ns * params.sampling.rate_hz / NS))
        if (params.tracker.noise, params.tracker.rms_s2s_deg, params.tracker.std_deg) != (
                old.tracker.noise, old.tracker.rms_s2s_deg, old.tracker.std_deg):
            self._colour_sos = None     # re-made (and its state kept) at the next sample

    @property
    def noise(self) -> dict[str, NoiseProcess]:
        """The noise processes by stream name, to read (advancing is the simulator's job)."""
        return {"jitter_x": self._jx, "jitter_y": self._jy, "pupil": self._pupil,
                "drift_x": self._dx, "drift_y": self._dy, "tremor_x": self._tx,
                "tremor_y": self._ty, "tracker_level": self._level,
                "drift_vx": self._vx, "drift_vy": self._vy}

    def set_source(self, source: LookPointSource) -> None:
        """Switch the look point source; the next look point comes from it."""
        self.source = source
        self.source.reset()
        self._tl.source = source
        self._tl.restart_source(self._t_ns)

    # --------------------------------------------------------------- timeline
    def _grid(self, seconds: float, at_least_one: bool = True) -> int:
        """Round a duration up to the h grid (ns)."""
        h = int(round(self._params.clock.h_s * NS))
        k = math.ceil(seconds * NS / h - 1e-9)
        return max(k, 1 if at_least_one else 0) * h

    def set_target(self, x_deg: float, y_deg: float) -> None:
        """Set the next look point (interactive source; others switch to it).

        The saccade starts after ``fixation.latency_s``; a target set during a
        saccade is taken up when that saccade has landed.
        """
        if not (math.isfinite(x_deg) and math.isfinite(y_deg)):
            raise ValueError(f"target ({x_deg!r}, {y_deg!r}) must be finite degrees")
        src = self.source
        switched = not isinstance(src, InteractiveSource)
        if not isinstance(src, InteractiveSource):
            cur = self.state()
            src = InteractiveSource(cur.target_x_deg, cur.target_y_deg)
            self.source = src
            self._tl.source = src
        src.set_target(x_deg, y_deg)
        self._tl.replan(self._t_ns, switched)

    def _extend(self, t_ns: int) -> None:
        self._tl.extend(t_ns)
        self._blinks.extend(t_ns)
        self._losses.extend(t_ns)

    # -------------------------------------------------------------- evaluation
    def _evaluate(self, t: NDArray[np.int64], tracked: bool) -> dict[str, NDArray[Any]]:
        """All signals at times ``t`` (int64 ns, non-decreasing)."""
        p = self._params
        seg = self._tl.seg
        # t is sorted: find the segments spanned, then expand (cheaper than a
        # binary search per sample).
        st0 = seg["t0"]
        lo = int(np.searchsorted(st0, t[0], side="right")) - 1
        hi = int(np.searchsorted(st0, t[-1], side="right")) - 1
        if lo == hi:
            def col(name: str) -> NDArray[Any]:
                return np.full(t.shape, seg[name][lo])
        else:
            cuts = np.searchsorted(t, st0[lo + 1:hi + 1], side="left")
            counts = np.diff(cuts, prepend=0, append=t.size)

            def col(name: str) -> NDArray[Any]:
                return np.repeat(seg[name][lo:hi + 1], counts)
        kinds = seg["kind"][lo:hi + 1]
        label = col("kind")
        x0, y0 = col("x0"), col("y0")
        if not (kinds > SAC).any() and not (seg["pa"][lo:hi + 1] > 0).any():
            # the chapter's segments only: one quintic over all samples
            hq = quintic((t - col("t0")) / col("dur"))
            x = x0 + hq * (col("x1") - x0)
            y = y0 + hq * (col("y1") - y0)
        else:
            x, y = x0.copy(), y0.copy()
            t0, dur = col("t0"), col("dur")
            dx1, dy1 = col("x1") - x0, col("y1") - y0
            pa, pb = col("pa"), col("pb")
            sac = label == SAC
            u = (t[sac] - t0[sac]) / dur[sac]
            skew = pa[sac] > 0
            h = quintic(u)
            if skew.any():
                h[skew] = beta_profile(u[skew], pa[sac][skew], pb[sac][skew])
            x[sac] += h * dx1[sac]
            y[sac] += h * dy1[sac]
            pso = label == PSO
            if pso.any():
                tau = (t[pso] - t0[pso]) / NS
                tail = col("tail")
                r = 1.0 - pso_response(tau, pa[pso], pb[pso], dur[pso] / NS, tail[pso] / NS)
                x[pso] += r * dx1[pso]
                y[pso] += r * dy1[pso]
            ft = (label == FIX) & (pa > 0)
            if ft.any():     # a fixation carrying the rest of its PSO
                tail = col("tail")
                tau = (t[ft] - t0[ft] + dur[ft]) / NS
                r = pso_response(tau, pa[ft], pb[ft], dur[ft] / NS, tail[ft] / NS)
                x[ft] += r * dx1[ft]
                y[ft] += r * dy1[ft]
        gi = NoiseProcess.grid_index(t, self._jx.fs_hz)
        if p.drift.enabled:
            fix = label == FIX
            if fix.any():
                x[fix] += self._dx.at_index(gi)[fix] - col("dx")[fix]
                y[fix] += self._dy.at_index(gi)[fix] - col("dy")[fix]
                if p.drift.velocity_rms_deg_s > 0:
                    x[fix] += self._vx.at_index(gi)[fix]
                    y[fix] += self._vy.at_index(gi)[fix]
        if p.jitter.enabled and p.jitter.sigma_deg > 0:
            x += p.jitter.sigma_deg * self._jx.at_index(gi)
            y += p.jitter.sigma_deg * self._jy.at_index(gi)
        if p.tremor.enabled and p.tremor.rms_deg > 0:
            x += self._tx.at_index(gi)
            y += self._ty.at_index(gi)
        label = label.copy()
        lid = np.ones(t.shape)
        blk = self._blinks.rows
        if p.blink.enabled and blk.n:
            b0, bc, b1 = blk["t0"], blk["tc"], blk["t1"]
            first = int(np.searchsorted(b1, t[0], side="right"))   # first blink ending after t[0]
            last = int(np.searchsorted(b0, t[-1], side="right"))   # blinks starting <= t[-1]
            for j in range(first, last):
                ka, kb = np.searchsorted(t, [b0[j], b1[j]], side="left")
                if ka == kb:
                    continue
                tb = t[ka:kb]
                kc = int(np.searchsorted(tb, bc[j], side="left"))
                lid[ka:ka + kc] = 1.0 - quintic((tb[:kc] - b0[j]) / (bc[j] - b0[j]))
                lid[ka + kc:kb] = quintic((tb[kc:] - bc[j]) / (b1[j] - bc[j]))
                label[ka:kb] = BLINK
        q = p.pupil
        if q.unrest and q.amplitude > 0:
            pupil = np.clip(q.d0_mm * (1.0 + q.amplitude * self._pupil.at_index(gi)),
                            q.min_mm, q.max_mm)
        else:
            pupil = np.full(t.shape, q.d0_mm)
        out = {"t_ns": t, "x_clean": x, "y_clean": y, "x_target": col("tx"),
               "y_target": col("ty"), "pupil_mm": pupil, "lid": lid, "label": label}
        if tracked:
            out.update(self._track(t, x, y, pupil, lid, label))
        return out

    def _track(self, t: NDArray[np.int64], x: NDArray[np.float64], y: NDArray[np.float64],
               pupil: NDArray[np.float64], lid: NDArray[np.float64],
               label: NDArray[np.int8]) -> dict[str, NDArray[Any]]:
        """What the tracker reports: noise, blink artefacts and data loss."""
        p = self._params
        n = t.size
        z = self._tracker.take(2 * n).reshape(n, 2)
        tr = p.tracker
        if tr.enabled and tr.noise == "coloured" and tr.std_deg > 0:
            if self._colour_sos is None or self._colour_zi is None:
                sos, settle = coloured_filter(tr.rms_s2s_deg, tr.std_deg)
                # started (or changed): warmed up to its stationary state on the
                # warm-up stream, so a new level or colour applies without a transient
                warm = self._rng["tracker_colour"].standard_normal((settle, 2))
                zi = np.stack([steady_state_zi(sos, warm[:, k]) for k in range(2)], axis=-1)
                self._colour_sos, self._colour_zi = sos, zi
            zt = np.ascontiguousarray(z.T)          # filtering along the last axis is faster
            e, zi = sosfilt(self._colour_sos, zt, axis=-1,
                            zi=np.ascontiguousarray(np.moveaxis(self._colour_zi, -1, 1)))
            self._colour_zi = np.moveaxis(zi, 1, -1)
            if tr.level_sd > 0:
                e *= self._noise_level(t)
            if tr.session_level_sd > 0:
                e *= math.exp(tr.session_level_sd * self._session_z)
            xt, yt = x + e[0], y + e[1]
        elif tr.enabled and tr.sigma_deg > 0:
            sd = tr.sigma_deg * self._noise_level(t) if tr.level_sd > 0 else tr.sigma_deg
            if tr.session_level_sd > 0:
                sd = sd * math.exp(tr.session_level_sd * self._session_z)
            xt = x + sd * z[:, 0]
            yt = y + sd * z[:, 1]
        else:
            xt, yt = x.copy(), y.copy()
        if tr.resolution_deg > 0:
            q = tr.resolution_deg
            xt = np.round(xt / q) * q
            yt = np.round(yt / q) * q
        pt = pupil.copy()
        b = p.blink
        if b.artefact_down_deg > 0 or b.artefact_nasal_deg > 0:
            shut = 1.0 - lid
            yt -= b.artefact_down_deg * shut
            xt -= b.artefact_nasal_deg * shut
        lost = np.zeros(n, dtype=bool)
        if tr.loss_in_blinks:
            lost |= (label == BLINK) & (lid < tr.loss_openness) if tr.loss_openness < 1.0 \
                else label == BLINK
        if tr.dropout_rate_per_min > 0 and self._losses.rows.n:
            rows = self._losses.rows
            lost |= covered(t, rows["t0"], rows["t1"])
        xt[lost] = np.nan
        yt[lost] = np.nan
        pt[lost] = np.nan
        return {"x": xt, "y": yt, "pupil_tracked": pt}

    def _noise_level(self, t: NDArray[np.int64]) -> NDArray[np.float64]:
        """Slow multiplicative noise level, median 1 (tracker.level_sd)."""
        gi = NoiseProcess.grid_index(t, self._level.fs_hz)
        return np.exp(self._params.tracker.level_sd * self._level.at_index(gi))

    def _sample_chunk(self, t_end: int, max_k: int) -> NDArray[np.int64]:
        """Up to ``max_k`` sample times in [next sample, t_end], consuming their draws.

        Chapter clock: sample j's successor comes ``max(rint(1e9/F + sd z_j), 1)`` ns
        later, z_j being the j-th draw of the period stream.  Grid clock: sample k
        is at ``rint(k 1e9/F + clip(sd z_k, +-1e9/(4F)))``.  Either way, whatever
        the chunking.
        """
        nxt = self._next_sample_ns
        if nxt > t_end:
            return np.zeros(0, dtype=np.int64)
        p = self._params
        nominal = NS / p.sampling.rate_hz
        if p.sampling.clock == "grid":
            k = min(int((t_end - nxt) / nominal * 1.02) + 16, max_k)
            idx = self._next_k + np.arange(k + 1, dtype=np.float64)
            if p.sampling.jitter_ms > 0:
                jit = np.clip(self._periods.peek(k + 1) * (p.sampling.jitter_ms * 1e6),
                              -0.25 * nominal, 0.25 * nominal)
                times = np.maximum(np.rint(idx * nominal + jit).astype(np.int64), 0)
            else:      # no jitter: no draws (the period stream serves only this)
                times = np.rint(idx * nominal).astype(np.int64)
            times[0] = nxt
            m = min(int(np.searchsorted(times, t_end, side="right")), k)
            if p.sampling.jitter_ms > 0:
                self._periods.take(m)
            self._next_k += m
            self._next_sample_ns = int(times[m])
            return times[:m]
        sd = p.sampling.period_sd_ms * 1e6
        k = min(int((t_end - nxt) / nominal * 1.02) + 16, max_k)
        per = np.rint(self._periods.peek(k) * sd + nominal).astype(np.int64)
        np.maximum(per, 1, out=per)       # strictly increasing (see Params' check)
        times = np.empty(k + 1, dtype=np.int64)
        times[0] = nxt
        np.cumsum(per, out=times[1:])
        times[1:] += nxt
        m = min(int(np.searchsorted(times, t_end, side="right")), k)  # times[:m] <= t_end
        self._periods.take(m)
        self._next_sample_ns = int(times[m])
        return times[:m]

    def _make_state(self, ev: dict[str, NDArray[Any]], k: int = -1) -> EyeState:
        p = self._params
        y = float(ev["y_clean"][k])
        return EyeState(
            t_s=int(ev["t_ns"][k]) / NS, x_deg=float(ev["x_clean"][k]), y_deg=y,
            target_x_deg=float(ev["x_target"][k]), target_y_deg=float(ev["y_target"][k]),
            pupil_mm=float(ev["pupil_mm"][k]), lid_openness=float(ev["lid"][k]),
            lid_follow_deg=p.lid.follow_gain * y if p.lid.gaze_coupling else 0.0,
            label=LABELS[int(ev["label"][k])])

    # ------------------------------------------------------------------- API
    def state(self) -> EyeState:
        """The eye state at the current time (no time passes)."""
        t = np.array([self._t_ns], dtype=np.int64)
        self._extend(self._t_ns)
        return self._make_state(self._evaluate(t, tracked=False))

    def advance(self, dt_s: float) -> EyeState:
        """Advance the clock by ``dt_s`` seconds; return the state at the new time.

        Tracker samples whose times fall in the step are kept for :meth:`pop_samples`.
        """
        if not (dt_s >= 0 and math.isfinite(dt_s)):
            raise ValueError(f"dt_s = {dt_s!r} must be a finite number >= 0")
        return self.advance_to_ns(self._t_ns + int(round(dt_s * NS)))

    def advance_to_ns(self, t_ns: int) -> EyeState:
        """Advance the clock to ``t_ns`` (int ns, not before the current time)."""
        if t_ns < self._t_ns:
            raise ValueError("time cannot go backwards")
        self._t_ns = int(t_ns)
        self._extend(self._t_ns)
        # Evaluate in cache-sized chunks, each written straight into the output
        # columns: the same values as one big call (every sample is a pure function
        # of its time and the streams), without gigabytes of temporaries.
        nominal = NS / self._params.sampling.rate_hz
        cap = max(int((self._t_ns - self._next_sample_ns) / nominal * 1.02) + 64, 0)
        out: dict[str, NDArray[Any]] | None = None
        pos = 0
        while True:
            ts = self._sample_chunk(self._t_ns, self._CHUNK)
            m = ts.size
            if not m:
                break
            ev = self._evaluate(ts, tracked=True)
            if out is None:
                out = {k: np.empty(max(cap, m), dtype=ev[k].dtype) for k in SampleBlock.KEYS}
            elif pos + m > out["t_ns"].size:
                out = {k: np.concatenate([v[:pos], np.empty(max(pos + m, 2 * pos), v.dtype)])
                       for k, v in out.items()}
            for k in SampleBlock.KEYS:
                out[k][pos:pos + m] = ev[k]
            pos += m
            for proc in self._procs:
                proc.trim(int(ts[-1]))
        if out is not None:
            self._pending.append(SampleBlock({k: v[:pos] for k, v in out.items()}))
        for proc in self._procs:
            proc.trim(self._t_ns)
        return self.state()

    def pop_samples(self) -> SampleBlock:
        """Tracker samples produced since the last call (all columns, in time order)."""
        blocks, self._pending = self._pending, []
        return SampleBlock.concat(blocks)

    def recording(self, samples: SampleBlock, duration_s: float | None = None) -> Recording:
        """Wrap samples popped from this simulator (with its events) as a Recording."""
        dur = self.time_s if duration_s is None else duration_s
        return Recording(samples=samples, events=self.events(dur), params=self._params,
                         seed=self.seed, source=self.source.name, duration_s=dur)

    def events(self, until_s: float | None = None) -> list[tuple[float, float, str]]:
        """Ground-truth events ``(onset_s, duration_s, trial_type)`` up to ``until_s``."""
        end = self._t_ns if until_s is None else int(round(until_s * NS))
        blinks = self._blinks.rows if self._params.blink.enabled else None
        seg = self._tl.seg
        return build_events(seg["t0"], seg["t1"], seg["kind"],
                            None if blinks is None else blinks["t0"],
                            None if blinks is None else blinks["t1"], end)


def simulate(duration_s: float, *, rate_hz: float | None = None, seed: int = 0,
             params: Params | None = None, source: LookPointSource | None = None) -> Recording:
    """Simulate ``duration_s`` seconds of tracked gaze (batch API).

    Parameters
    ----------
    duration_s : length of the run (s); samples cover [0, duration_s].
    rate_hz : sampling rate F (Hz); ``None`` takes ``params.sampling.rate_hz``
        (default 1000).
    seed : seed of every random stream.
    params : model parameters (default :class:`Params()`).
    source : look point source (default :class:`RandomSource`).

    Returns
    -------
    Recording : the samples (see :meth:`Recording.to_columns`) and events.
    """
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise ValueError(f"duration_s = {duration_s!r} must be a positive number of seconds")
    params = params or Params()
    if rate_hz is not None:
        params = params.replace(**{"sampling.rate_hz": rate_hz})
    sim = Simulator(params, seed=seed, source=source)
    sim.advance_to_ns(int(round(duration_s * NS)))
    return sim.recording(sim.pop_samples(), duration_s)
