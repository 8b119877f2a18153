"""The event timeline: fixations, saccades and PSOs, planned forward in time.

Segments are rows of a growing table (:class:`Segments`), each a closed-form
movement between grid-aligned times ``t0 < t1`` (int64 ns):

* ``FIX`` holds ``(x0, y0)`` plus drift, the drift measured from its value at
  ``t0`` (``dx, dy``), so that a fixation starts exactly where the eye landed;
* ``SAC`` goes from ``(x0, y0)`` to ``(x1, y1)`` along the quintic (``pa = 0``)
  or the skewed beta profile ``I_u(pa, pb)``; with a PSO to follow, ``(x1, y1)``
  is the overshoot point;
* ``PSO`` swings from the overshoot ``(x0, y0)`` back to the landing point
  ``(x1, y1)`` (``pa`` its frequency, ``pb`` its damping ratio, ``tail`` how long
  the oscillation goes on into the fixation after it).  Such a fixation carries
  the rest: its ``pa, pb, dur, tail`` are the PSO's and ``(x1, y1) - (x0, y0)``
  its overshoot.

A *fixation episode* is the time spent on one look point: it ends at
``episode_end`` (drawn from the fixation model), and microsaccades cut it into
several ``FIX`` segments.  A primary saccade that undershoots may be followed by
a short latency fixation and a corrective saccade before the episode starts.
Each component draws from its own stream, so with every new component off the
timeline is the chapter's, draw for draw.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from .distributions import duration_draw, lognormal_mean_sd, lognormal_median
from .geometry import amplitude_deg_scalar as amplitude_deg
from .params import Params
from .saccade import (PEAK_VELOCITY_FACTOR, beta_peak_factor, pso_response,
                      saturating_duration_s, skew_shape)
from .sources import LookPoint, LookPointSource

NS = 1_000_000_000
OPEN = np.iinfo(np.int64).max // 4   # end time of an open-ended fixation
FIX, SAC, BLINK, PSO = 0, 1, 2, 3
#: saccade subtypes (column ``sub``)
PRIMARY, CORRECTIVE, MICRO = 0, 1, 2
SUBTYPES = ("primary", "corrective", "micro")
_MICRO_GUARD_NS = 60_000_000    # no microsaccade this close to the end of an episode


class Segments:
    """Column store with capacity doubling (the timeline grows forward).

    Rows live in one structured array (one assignment per row); the last row is
    also kept as a dict, since planning reads it at every event.
    """

    DTYPES: dict[str, type] = {
        "t0": np.int64, "t1": np.int64, "kind": np.int8, "sub": np.int8,
        "x0": float, "y0": float, "x1": float, "y1": float, "tx": float, "ty": float,
        "dur": float, "pa": float, "pb": float, "dx": float, "dy": float, "tail": float}

    def __init__(self, dtypes: dict[str, type] | None = None) -> None:
        self._dtype = np.dtype(list((dtypes or self.DTYPES).items()))
        self._names = self._dtype.names or ()
        self._arr = np.zeros(64, dtype=self._dtype)
        self._last: dict[str, float] = {}
        self.n = 0

    def append(self, **row: float) -> None:
        if self.n == self._arr.size:
            self._arr = np.concatenate([self._arr, np.zeros_like(self._arr)])
        vals = tuple(row.get(k, 0) for k in self._names)
        self._arr[self.n] = vals
        self._last = dict(zip(self._names, vals))
        self.n += 1

    def __getitem__(self, key: str) -> NDArray[Any]:
        return self._arr[key][:self.n]

    def last(self, key: str) -> float:
        return self._last[key]

    def set_last(self, key: str, value: float) -> None:
        self._arr[key][self.n - 1] = value
        self._last[key] = value


@dataclass
class _Next:
    """What follows the movement in progress."""
    what: str                       # "episode", "latency", "continue"
    lp: LookPoint
    corrective_to: tuple[float, float] | None = None


class Timeline:
    """Plans segments forward; ``extend(t)`` makes them cover time ``t``.

    Parameters
    ----------
    params : the model's parameters (read again at every event: live changes apply).
    rngs : the streams by name (``timeline``, ``source``, ``micro``, ``pso``, ``corrective``).
    source : the look point source.
    grid : rounds a duration (s) up to the simulation step (ns).
    drift : the drift process's value (deg, x and y) at a time (ns).
    """

    def __init__(self, params: Params, rngs: dict[str, np.random.Generator],
                 source: LookPointSource, grid: Callable[[float], int],
                 drift: Callable[[int], tuple[float, float]]) -> None:
        self.params = params
        self._rng = rngs
        self.source = source
        self._grid = grid
        self._drift = drift
        self.seg = Segments()
        self._episode_end = OPEN
        self._micro_at = OPEN
        self._next_lp: LookPoint | None = None
        self._after: _Next | None = None
        self._latency = False           # the last FIX is a corrective's latency
        self._pso: tuple[float, float] | None = None   # landing point after an overshoot

    # ------------------------------------------------------------------ start
    def start(self) -> None:
        first = self.source.first(self._rng["source"])
        self._start_fixation(0, first.x_deg, first.y_deg, first)

    # ------------------------------------------------------------- fixations
    def _start_fixation(self, t0: int, x: float, y: float, lp: LookPoint,
                        episode_end: int | None = None, latency: bool = False) -> None:
        dx, dy = self._drift(t0)
        self.seg.append(t0=t0, t1=OPEN, kind=FIX, x0=x, y0=y, x1=x, y1=y,
                        tx=lp.x_deg, ty=lp.y_deg, dur=1.0, dx=dx, dy=dy)
        self._latency = latency
        if episode_end is None or (episode_end == OPEN and not latency):
            self._plan_after_fixation(t0, own_duration=lp.duration_s)
        else:
            # a microsaccade (with its PSO) may run past the episode's planned end:
            # the episode then ends one step after it has landed
            self._episode_end = max(episode_end, t0 + self._grid(0.0))
        self._micro_at = OPEN
        m = self.params.microsaccade
        if m.enabled and not latency:
            rng = self._rng["micro"]
            mean = 1.0 / m.rate_hz - m.min_interval_s
            at = t0 + self._grid(m.min_interval_s + rng.exponential(mean))
            if at + _MICRO_GUARD_NS < self._episode_end:
                self._micro_at = at
        self._set_fix_end()

    def _set_fix_end(self) -> None:
        self.seg.set_last("t1", min(self._micro_at, self._episode_end))

    def _plan_after_fixation(self, start_ns: int, own_duration: float | None = None) -> None:
        """Choose the next look point and when the current fixation episode ends."""
        nxt = self.source.next(self._rng["source"])
        if nxt is None:
            self._episode_end = OPEN
            return
        self._next_lp = nxt
        if self.source.interactive:
            self._episode_end = start_ns + self._grid(self.params.fixation.latency_s)
        else:
            f = self.params.fixation
            dur = own_duration if own_duration is not None else duration_draw(
                self._rng["timeline"], f.family, f.mean_s, f.sd_s, f.min_s, f.max_s,
                f.exgauss_tau_s)
            self._episode_end = start_ns + self._grid(dur)

    def _fix_end_position(self) -> tuple[float, float]:
        """Where the eye is at the end of the last (FIX) segment, drift and PSO tail included."""
        x, y = self.seg.last("x0"), self.seg.last("y0")
        if self.seg.last("pa") > 0:
            tau = (self.seg.last("t1") - self.seg.last("t0") + self.seg.last("dur")) / NS
            r = float(pso_response(np.array(tau), self.seg.last("pa"), self.seg.last("pb"),
                                   self.seg.last("dur") / NS, self.seg.last("tail") / NS))
            x += r * (self.seg.last("x1") - x)
            y += r * (self.seg.last("y1") - y)
        if self.params.drift.enabled:
            ex, ey = self._drift(int(self.seg.last("t1")))
            x += ex - self.seg.last("dx")
            y += ey - self.seg.last("dy")
        return x, y

    # ------------------------------------------------------------- interactive
    def replan(self, now_ns: int, switched: bool) -> None:
        """A new target arrived (interactive source): take it up from ``now_ns``."""
        if self.seg.last("kind") != FIX or self._latency:
            return      # taken up when the movement in progress has landed
        t0 = int(self.seg.last("t0"))
        if self._episode_end == OPEN or switched:
            self._plan_after_fixation(max(t0, now_ns))
            if self._micro_at + _MICRO_GUARD_NS >= self._episode_end:
                self._micro_at = OPEN
            self._set_fix_end()
        else:
            self._next_lp = self.source.next(self._rng["source"])

    def restart_source(self, now_ns: int) -> None:
        """The source changed: the next look point comes from it."""
        if self.seg.last("kind") == FIX and not self._latency:
            self._next_lp = None
            self.replan(now_ns, switched=True)

    # ---------------------------------------------------------------- extend
    def extend(self, t_ns: int) -> None:
        """Generate events until the timeline covers ``t_ns``."""
        seg = self.seg
        while True:
            t1 = int(seg.last("t1"))
            if t1 > t_ns or t1 == OPEN:
                return
            kind = int(seg.last("kind"))
            if kind == FIX:
                x, y = self._fix_end_position()
                lp = LookPoint(seg.last("tx"), seg.last("ty"))
                if self._micro_at == t1 and t1 < self._episode_end:
                    self._microsaccade(t1, x, y, lp)
                elif self._latency and self._after is not None:
                    self._corrective(t1, x, y)
                else:
                    nxt = self._next_lp
                    self._next_lp = None
                    assert nxt is not None
                    self._primary(t1, x, y, nxt)
            elif kind == SAC and self._pso is not None:
                lx, ly = self._pso
                self._pso = None
                p = self.params.pso
                seg.append(t0=t1, t1=t1 + self._grid(p.duration_ms * 1e-3), kind=PSO,
                           sub=seg.last("sub"), x0=seg.last("x1"), y0=seg.last("y1"), x1=lx,
                           y1=ly, tx=seg.last("tx"), ty=seg.last("ty"),
                           dur=p.duration_ms * 1e6, pa=p.freq_hz, pb=p.damping,
                           tail=p.tail_ms * 1e6)
            else:
                prev = dict(seg._last) if kind == PSO and seg.last("tail") > 0 else None
                self._land(t1, seg.last("x1"), seg.last("y1"))
                if prev is not None and seg.last("kind") == FIX and seg.last("t0") == t1:
                    # the fixation carries the rest of the oscillation (see module doc)
                    for k in ("pa", "pb", "dur", "tail"):
                        seg.set_last(k, prev[k])
                    seg.set_last("x1", seg.last("x0") + prev["x0"] - prev["x1"])
                    seg.set_last("y1", seg.last("y0") + prev["y0"] - prev["y1"])

    def _land(self, t: int, x: float, y: float) -> None:
        """The movement in progress is over: start what follows it."""
        nxt = self._after
        assert nxt is not None
        if nxt.what == "continue":
            self._after = None
            self._start_fixation(t, x, y, nxt.lp, episode_end=self._episode_end)
        elif nxt.what == "latency":
            c = self.params.corrective
            rng = self._rng["corrective"]
            lat = lognormal_mean_sd(rng, c.latency_mean_ms, c.latency_sd_ms) * 1e-3
            # keep `after` (it holds the corrective's target) for the latency's end
            self._start_fixation(t, x, y, nxt.lp, episode_end=t + self._grid(lat), latency=True)
        else:
            self._after = None
            self._start_fixation(t, x, y, nxt.lp)

    # -------------------------------------------------------------- saccades
    def _primary(self, t0: int, x0: float, y0: float, lp: LookPoint) -> None:
        s = self.params.saccade
        tx, ty = lp.x_deg, lp.y_deg
        theta = amplitude_deg(x0, y0, tx, ty)
        x1, y1 = tx, ty
        noise_ms = 0.0
        if s.stochastic:
            rng = self._rng["timeline"]
            if theta > 0 and not self.source.exact:
                landed = max(0.0, theta + s.targeting_error * theta * rng.standard_normal())
                x1 = x0 + (tx - x0) * landed / theta
                y1 = y0 + (ty - y0) * landed / theta
            noise_ms = s.duration_noise_ms * rng.standard_normal()
        after = _Next("episode", lp)
        c = self.params.corrective
        if c.enabled:
            rng = self._rng["corrective"]
            gain = min(max(c.gain_mean + c.gain_sd * rng.standard_normal(), 0.5), 1.0)
            err = (1.0 - gain) * amplitude_deg(x0, y0, x1, y1)
            if rng.random() < c.probability and err >= c.min_error_deg:
                after = _Next("latency", lp, (x1, y1))
            x1, y1 = x0 + gain * (x1 - x0), y0 + gain * (y1 - y0)
        if not self._saccade(t0, x0, y0, x1, y1, tx, ty, PRIMARY, noise_ms, after):
            self._after = None
            self._start_fixation(t0, x0, y0, lp)

    def _corrective(self, t0: int, x0: float, y0: float) -> None:
        nxt = self._after
        assert nxt is not None and nxt.corrective_to is not None
        x1, y1 = nxt.corrective_to
        self._latency = False
        after = _Next("episode", nxt.lp)
        if not self._saccade(t0, x0, y0, x1, y1, nxt.lp.x_deg, nxt.lp.y_deg, CORRECTIVE, 0.0,
                             after):
            self._after = None
            self._start_fixation(t0, x0, y0, nxt.lp)

    def _microsaccade(self, t0: int, x0: float, y0: float, lp: LookPoint) -> None:
        m = self.params.microsaccade
        rng = self._rng["micro"]
        back = math.atan2(lp.y_deg - y0, lp.x_deg - x0)
        ang = back + (rng.vonmises(0.0, m.aim) if m.aim > 0 else rng.uniform(-math.pi, math.pi))
        amp = lognormal_median(rng, m.amplitude_median_deg, m.amplitude_sd)
        x1, y1 = x0 + amp * math.cos(ang), y0 + amp * math.sin(ang)
        if not self._saccade(t0, x0, y0, x1, y1, lp.x_deg, lp.y_deg, MICRO, 0.0,
                             _Next("continue", lp)):
            self._start_fixation(t0, x0, y0, lp, episode_end=self._episode_end)

    def _saccade(self, t0: int, x0: float, y0: float, x1: float, y1: float, tx: float,
                 ty: float, sub: int, noise_ms: float, after: _Next) -> bool:
        """Append a saccade (and plan its PSO); False if there is nothing to move."""
        s = self.params.saccade
        amp = amplitude_deg(x0, y0, x1, y1)
        if amp < 1e-9:
            return False
        pa = pb = 0.0
        factor = PEAK_VELOCITY_FACTOR
        if s.profile == "skewed":
            pa, pb = skew_shape(amp, s.peak_time_large, s.skew_scale_deg, s.profile_shape,
                                s.peak_time_sd * self._rng["profile"].standard_normal()
                                if s.peak_time_sd > 0 else 0.0)
            factor = beta_peak_factor(pa, pb)
        if s.main_sequence == "saturating":
            dt_s = saturating_duration_s(amp, s.vmax_deg_s, s.c_deg, factor) + noise_ms * 1e-3
        else:
            dt_s = (s.d_ms_per_deg * amp + s.d0_ms + noise_ms) * 1e-3
        if s.duration_sd > 0:
            dt_s *= math.exp(s.duration_sd * self._rng["profile"].standard_normal())
        dt_s = max(dt_s, 1e-6)
        ex, ey = x1, y1
        p = self.params.pso
        if p.enabled and self._rng["pso"].random() < p.probability:
            ov = lognormal_median(self._rng["pso"], p.overshoot_deg * amp ** p.overshoot_exponent,
                                  p.overshoot_sd)
            ex = x1 + ov * (x1 - x0) / amp
            ey = y1 + ov * (y1 - y0) / amp
            self._pso = (x1, y1)
        self.seg.append(t0=t0, t1=t0 + self._grid(dt_s), kind=SAC, sub=sub, x0=x0, y0=y0,
                        x1=ex, y1=ey, tx=tx, ty=ty, dur=dt_s * NS, pa=pa, pb=pb)
        self._after = after
        return True

