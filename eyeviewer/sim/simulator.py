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

import numpy as np
from numpy.typing import NDArray

from .distributions import truncated_normal, truncated_normal_mean
from .geometry import amplitude_deg_scalar as amplitude_deg
from .noise import NoiseProcess, tilt_filter_sos
from .params import Params, jitter_band_hz
from .recording import LABELS, Recording, SampleBlock, build_events
from .saccade import quintic
from .sources import InteractiveSource, LookPoint, LookPointSource, RandomSource

NS = 1_000_000_000
OPEN = np.iinfo(np.int64).max // 4   # end time of an open-ended fixation
FIX, SAC, BLINK = 0, 1, 2
STREAMS = ("timeline", "source", "blink", "jitter_x", "jitter_y", "pupil", "period", "tracker")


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


class _Grow:
    """Column store with capacity doubling (event tables that grow forward)."""

    def __init__(self, dtypes: dict[str, type]) -> None:
        self._cols = {k: np.zeros(64, dtype=t) for k, t in dtypes.items()}
        self.n = 0

    def append(self, **row: float) -> None:
        if self.n == next(iter(self._cols.values())).size:
            for k, v in self._cols.items():
                self._cols[k] = np.concatenate([v, np.zeros_like(v)])
        for k, v in row.items():
            self._cols[k][self.n] = v
        self.n += 1

    def __getitem__(self, key: str) -> NDArray:
        return self._cols[key][:self.n]

    def set_last(self, key: str, value: float) -> None:
        self._cols[key][self.n - 1] = value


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
        self.source = source if source is not None else RandomSource()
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
        self._periods = _Buffered(self._rng["period"])
        self._tracker = _Buffered(self._rng["tracker"])
        self._t_ns = 0
        self._next_sample_ns = 0
        self._pending: list[SampleBlock] = []
        self._seg = _Grow({"t0": np.int64, "t1": np.int64, "kind": np.int8, "x0": float,
                           "y0": float, "x1": float, "y1": float, "tx": float, "ty": float,
                           "dur": float})
        self._blk = _Grow({"t0": np.int64, "tc": np.int64, "t1": np.int64})
        self._blink_cursor_ns = 0
        self._next_lp: LookPoint | None = None
        self._sac_lp_duration: float | None = None
        first = self.source.first(self._rng["source"])
        self._start_fixation(0, first.x_deg, first.y_deg, first)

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
        jkeys = ("alpha", "f0_hz", "f_lo_hz", "f_hi_hz")
        if any(getattr(params.jitter, k) != getattr(old.jitter, k) for k in jkeys):
            sos = _jitter_filter(params)[0]
            self._jx.set_filter(sos)
            self._jy.set_filter(sos)
        if (params.pupil.alpha, params.pupil.f0_hz) != (old.pupil.alpha, old.pupil.f0_hz):
            self._pupil.set_filter(_pupil_filter(params)[0])

    def set_source(self, source: LookPointSource) -> None:
        """Switch the look point source; the next look point comes from it."""
        self.source = source
        self.source.reset()
        i = self._seg.n - 1
        if self._seg["kind"][i] == FIX:
            self._next_lp = None
            self._plan_after_fixation(max(int(self._seg["t0"][i]), self._t_ns))

    # --------------------------------------------------------------- timeline
    def _grid(self, seconds: float, at_least_one: bool = True) -> int:
        """Round a duration up to the h grid (ns)."""
        h = int(round(self._params.clock.h_s * NS))
        k = math.ceil(seconds * NS / h - 1e-9)
        return max(k, 1 if at_least_one else 0) * h

    def _start_fixation(self, t0: int, x: float, y: float, lp: LookPoint) -> None:
        self._seg.append(t0=t0, t1=OPEN, kind=FIX, x0=x, y0=y, x1=x, y1=y,
                         tx=lp.x_deg, ty=lp.y_deg, dur=1.0)
        self._plan_after_fixation(t0, own_duration=lp.duration_s)

    def _plan_after_fixation(self, start_ns: int, own_duration: float | None = None) -> None:
        """Choose the next look point and when the current (last) fixation ends.

        The fixation ends ``start_ns`` + its duration (from the look point, the
        fixation model, or the interactive latency); with no next look point it
        stays open until :meth:`set_target` gives one.
        """
        nxt = self.source.next(self._rng["source"])
        if nxt is None:
            self._seg.set_last("t1", OPEN)
            return
        self._next_lp = nxt
        if self.source.interactive:
            end = start_ns + self._grid(self._params.fixation.latency_s)
        else:
            f = self._params.fixation
            dur = own_duration if own_duration is not None else truncated_normal(
                self._rng["timeline"], f.mean_s, f.sd_s, f.min_s, f.max_s)
            end = start_ns + self._grid(dur)
        self._seg.set_last("t1", end)

    def set_target(self, x_deg: float, y_deg: float) -> None:
        """Set the next look point (interactive source; others switch to it).

        The saccade starts after ``fixation.latency_s``; a target set during a
        saccade is taken up when that saccade has landed.
        """
        if not (math.isfinite(x_deg) and math.isfinite(y_deg)):
            raise ValueError(f"target ({x_deg!r}, {y_deg!r}) must be finite degrees")
        switched = not isinstance(self.source, InteractiveSource)
        if switched:
            cur = self.state()
            self.source = InteractiveSource(cur.target_x_deg, cur.target_y_deg)
        self.source.set_target(x_deg, y_deg)
        i = self._seg.n - 1
        if self._seg["kind"][i] != FIX:
            return  # taken up by the fixation that follows the saccade
        t0, t1 = int(self._seg["t0"][i]), int(self._seg["t1"][i])
        if t1 == OPEN or switched:
            # (re)plan: the saccade follows after the latency, not after the end
            # that the previous, non-interactive source had drawn
            self._plan_after_fixation(max(t0, self._t_ns))
        else:
            self._next_lp = self.source.next(self._rng["source"])

    def _extend(self, t_ns: int) -> None:
        """Generate events until the timeline covers ``t_ns``."""
        while True:
            i = self._seg.n - 1
            t1 = int(self._seg["t1"][i])
            if t1 > t_ns or t1 == OPEN:
                return
            kind = self._seg["kind"][i]
            if kind == FIX:
                lp = self._next_lp
                self._next_lp = None
                assert lp is not None
                self._start_saccade(t1, float(self._seg["x1"][i]), float(self._seg["y1"][i]), lp)
            else:
                lp = LookPoint(float(self._seg["tx"][i]), float(self._seg["ty"][i]),
                               self._sac_lp_duration)
                self._start_fixation(t1, float(self._seg["x1"][i]), float(self._seg["y1"][i]), lp)

    def _start_saccade(self, t0: int, x0: float, y0: float, lp: LookPoint) -> None:
        s = self._params.saccade
        tx, ty = lp.x_deg, lp.y_deg
        theta = amplitude_deg(x0, y0, tx, ty)
        x1, y1 = tx, ty
        noise_ms = 0.0
        if s.stochastic:
            rng = self._rng["timeline"]
            if theta > 0:
                landed = max(0.0, theta + s.targeting_error * theta * rng.standard_normal())
                x1 = x0 + (tx - x0) * landed / theta
                y1 = y0 + (ty - y0) * landed / theta
            noise_ms = s.duration_noise_ms * rng.standard_normal()
        self._sac_lp_duration = lp.duration_s
        amp = amplitude_deg(x0, y0, x1, y1)
        if amp < 1e-9:   # nothing to move: the next fixation starts at once
            self._start_fixation(t0, x0, y0, lp)
            return
        dt_s = max((s.d_ms_per_deg * amp + s.d0_ms + noise_ms) * 1e-3, 1e-6)
        self._seg.append(t0=t0, t1=t0 + self._grid(dt_s), kind=SAC, x0=x0, y0=y0, x1=x1, y1=y1,
                         tx=tx, ty=ty, dur=dt_s * NS)

    def _extend_blinks(self, t_ns: int) -> None:
        b = self._params.blink
        while self._blink_cursor_ns <= t_ns:
            if b.rate_per_min <= 0:
                self._blink_cursor_ns = t_ns + 1
                return
            rng = self._rng["blink"]
            lo, hi = b.duration_min_ms, b.duration_max_ms
            mean_dur_s = truncated_normal_mean(b.duration_mean_ms, b.duration_sd_ms, lo, hi) * 1e-3
            gap_mean = max(60.0 / b.rate_per_min - mean_dur_s, 0.05)
            # intervals are capped at 1e7 s (116 days) to stay far inside int64 ns
            onset = self._blink_cursor_ns + self._grid(min(rng.exponential(gap_mean), 1e7), False)
            dur = truncated_normal(rng, b.duration_mean_ms, b.duration_sd_ms, lo, hi) * 1e-3
            total = self._grid(dur)
            close = min(self._grid(b.closing_fraction * dur), total - 1)
            self._blk.append(t0=onset, tc=onset + max(close, 1), t1=onset + total)
            self._blink_cursor_ns = onset + total

    # -------------------------------------------------------------- evaluation
    def _evaluate(self, t: NDArray[np.int64], tracked: bool) -> dict[str, NDArray]:
        """All signals at times ``t`` (int64 ns, non-decreasing)."""
        p = self._params
        seg = self._seg
        # t is sorted: find the segments spanned, then expand (cheaper than a
        # binary search per sample).
        st0 = seg["t0"]
        lo = int(np.searchsorted(st0, t[0], side="right")) - 1
        hi = int(np.searchsorted(st0, t[-1], side="right")) - 1
        if lo == hi:
            def col(name: str) -> NDArray:
                return np.full(t.shape, seg[name][lo])
        else:
            cuts = np.searchsorted(t, st0[lo + 1:hi + 1], side="left")
            counts = np.diff(cuts, prepend=0, append=t.size)

            def col(name: str) -> NDArray:
                return np.repeat(seg[name][lo:hi + 1], counts)
        u = (t - col("t0")) / col("dur")
        hq = quintic(u)
        x0, y0 = col("x0"), col("y0")
        x = x0 + hq * (col("x1") - x0)
        y = y0 + hq * (col("y1") - y0)
        gi = NoiseProcess.grid_index(t, self._jx.fs_hz)
        if p.jitter.enabled and p.jitter.sigma_deg > 0:
            x += p.jitter.sigma_deg * self._jx.at_index(gi)
            y += p.jitter.sigma_deg * self._jy.at_index(gi)
        label = col("kind")
        lid = np.ones(t.shape)
        if p.blink.enabled and self._blk.n:
            b0, bc, b1 = self._blk["t0"], self._blk["tc"], self._blk["t1"]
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
            pupil = np.clip(q.d0_mm * (1.0 + q.amplitude * self._pupil.at_index(gi)), q.min_mm, q.max_mm)
        else:
            pupil = np.full(t.shape, q.d0_mm)
        out = {"t_ns": t, "x_clean": x, "y_clean": y, "x_target": col("tx"),
               "y_target": col("ty"), "pupil_mm": pupil, "lid": lid, "label": label}
        if tracked:
            n = t.size
            z = self._tracker.take(2 * n).reshape(n, 2)
            tr = p.tracker
            if tr.enabled and tr.sigma_deg > 0:
                xt = x + tr.sigma_deg * z[:, 0]
                yt = y + tr.sigma_deg * z[:, 1]
            else:
                xt, yt = x.copy(), y.copy()
            pt = pupil.copy()
            if tr.loss_in_blinks:
                lost = label == BLINK
                xt[lost] = np.nan
                yt[lost] = np.nan
                pt[lost] = np.nan
            out.update(x=xt, y=yt, pupil_tracked=pt)
        return out

    def _sample_chunk(self, t_end: int, max_k: int) -> NDArray[np.int64]:
        """Up to ``max_k`` sample times in [next sample, t_end], consuming their periods.

        Sample j's successor comes ``max(rint(1e9/F + sd z_j), 1)`` ns later, z_j
        being the j-th draw of the period stream, whatever the chunking.
        """
        nxt = self._next_sample_ns
        if nxt > t_end:
            return np.zeros(0, dtype=np.int64)
        p = self._params
        nominal = NS / p.sampling.rate_hz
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

    def _make_state(self, ev: dict[str, NDArray], k: int = -1) -> EyeState:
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
        self._extend_blinks(self._t_ns)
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
        self._extend_blinks(self._t_ns)
        # Evaluate in cache-sized chunks, each written straight into the output
        # columns: the same values as one big call (every sample is a pure function
        # of its time and the streams), without gigabytes of temporaries.
        nominal = NS / self._params.sampling.rate_hz
        cap = max(int((self._t_ns - self._next_sample_ns) / nominal * 1.02) + 64, 0)
        out: dict[str, NDArray] | None = None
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
            for proc in (self._jx, self._jy, self._pupil):
                proc.trim(int(ts[-1]))
        if out is not None:
            self._pending.append(SampleBlock({k: v[:pos] for k, v in out.items()}))
        for proc in (self._jx, self._jy, self._pupil):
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
        blinks = self._blk if self._params.blink.enabled else None
        return build_events(self._seg["t0"], self._seg["t1"], self._seg["kind"],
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
