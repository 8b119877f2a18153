"""Summary statistics of a labelled gaze recording, the same for real and synthetic data.

A recording here is a :class:`Labelled`: sample times (s), gaze (deg, NaN where
lost) and one integer label per sample (:data:`FIX`, :data:`SAC`, :data:`PSO`,
:data:`BLINK`, :data:`OTHER`).  Events are runs of equal labels; the first and
last run of a recording are dropped (they are cut by its ends).  Velocities are
Savitzky-Golay derivatives (window 9 samples at 1 kHz, order 2), as usual for
EyeLink data.
"""

from __future__ import annotations

from dataclasses import dataclass

import math

import numpy as np
from numpy.typing import NDArray

from ..sim.recording import LABELS
from ..sim.timeline import BLINK, FIX, PSO, SAC

OTHER = -1
#: eyeviewer's label names to the codes above (the simulator's own label codes)
CODES = {"fixation": FIX, "saccade": SAC, "blink": BLINK, "pso": PSO}


@dataclass
class Labelled:
    """Samples of one recording: times (s), gaze (deg, +y up), integer labels."""
    t: NDArray[np.float64]
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    label: NDArray[np.int8]

    @property
    def rate_hz(self) -> float:
        return float(1.0 / np.median(np.diff(self.t)))

    @classmethod
    def from_recording(cls, rec: object) -> "Labelled":
        """From an eyeviewer :class:`~eyeviewer.sim.Recording` (tracked gaze, true labels)."""
        smp = rec.samples  # type: ignore[attr-defined]
        lut = np.array([CODES.get(name, OTHER) for name in LABELS], dtype=np.int8)
        return cls(smp["t_ns"] / 1e9, np.asarray(smp["x"], float), np.asarray(smp["y"], float),
                   lut[smp["label"]])


def runs(label: NDArray[np.int8]) -> list[tuple[int, int, int]]:
    """``(start, stop, label)`` of each run of equal labels, first and last dropped."""
    if label.size == 0:
        return []
    cut = np.flatnonzero(np.diff(label)) + 1
    st = np.r_[0, cut]
    en = np.r_[cut, label.size]
    return [(int(a), int(b), int(label[a])) for a, b in zip(st, en)][1:-1]


def velocity(rec: Labelled, window: int = 9) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Savitzky-Golay velocity (deg/s) of x and y; NaN near lost samples."""
    from scipy.signal import savgol_filter
    dt = 1.0 / rec.rate_hz
    out = []
    for s in (rec.x, rec.y):
        filled = np.where(np.isfinite(s), s, 0.0)
        v = savgol_filter(filled, window, 2, deriv=1, delta=dt)
        bad = np.convolve(~np.isfinite(s), np.ones(window), "same") > 0
        v[bad] = np.nan
        out.append(v)
    return out[0], out[1]


@dataclass
class Saccade:
    start: int
    stop: int
    amplitude: float
    duration_s: float
    peak_velocity: float
    peak_time_frac: float
    pso_after: int          # samples of a PSO run directly after (0: none)


def saccades(rec: Labelled, speed: NDArray[np.float64] | None = None) -> list[Saccade]:
    """Every complete saccade run (valid samples throughout) with its main-sequence figures."""
    if speed is None:
        vx, vy = velocity(rec)
        speed = np.hypot(vx, vy)
    rr = runs(rec.label)
    out = []
    for i, (a, b, k) in enumerate(rr):
        if k != SAC or b - a < 2:
            continue
        xs, ys, sp = rec.x[a:b], rec.y[a:b], speed[a:b]
        if not (np.isfinite(xs).all() and np.isfinite(sp).all()):
            continue
        amp = float(np.hypot(xs[-1] - xs[0], ys[-1] - ys[0]))
        j = int(np.argmax(sp))
        nxt = rr[i + 1] if i + 1 < len(rr) else None
        pso = nxt[1] - nxt[0] if nxt is not None and nxt[2] == PSO and nxt[0] == b else 0
        out.append(Saccade(a, b, amp, (b - a) / rec.rate_hz, float(sp[j]),
                           j / max(b - a - 1, 1), pso))
    return out


def _slope(f: NDArray[np.float64], p: NDArray[np.float64], lo: float, hi: float) -> float:
    m = (f >= lo) & (f <= hi) & (p > 0)
    return float(np.polyfit(np.log10(f[m]), np.log10(p[m]), 1)[0])


def fixation_psd(recs: list[Labelled], nperseg: int = 500
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Mean Welch PSD (deg^2/Hz) of x and y over fixation stretches of ``nperseg`` samples."""
    from scipy.signal import welch
    acc = None
    n = 0
    for rec in recs:
        for a, b, k in runs(rec.label):
            if k != FIX:
                continue
            for s in range(a, b - nperseg + 1, nperseg):
                seg = slice(s, s + nperseg)
                if not np.isfinite(rec.x[seg]).all():
                    continue
                for sig in (rec.x[seg], rec.y[seg]):
                    f, p = welch(sig, fs=rec.rate_hz, nperseg=nperseg, detrend="linear")
                    acc = p if acc is None else acc + p
                    n += 1
    if acc is None:
        return np.zeros(0), np.zeros(0)
    return f, acc / n


#: the saccade features (:func:`saccade_features`; the C2ST's saccade items too)
SAC_FEATURES = ("amplitude", "duration", "peak_velocity", "peak_time", "velocity_skew",
                "after_path", "after_net", "after_peak_speed", "after_back")
#: the post-saccadic signal a saccade's features look at, s
AFTER_S = 0.04


def saccade_features(rec: Labelled, speed: NDArray[np.float64] | None = None
                     ) -> NDArray[np.float64]:
    """One row of :data:`SAC_FEATURES` per complete saccade (with 40 ms after it);
    ``speed``: the recording's :func:`velocity` speed, if
    already computed."""
    fs = rec.rate_hz
    m = int(round(AFTER_S * fs))
    if speed is None:
        vx, vy = velocity(rec)
        speed = np.hypot(vx, vy)
    rows = []
    for a, b, k in runs(rec.label):
        if k != SAC or b - a < 3 or b + m > rec.t.size:
            continue
        xs, ys, sp = rec.x[a:b + m], rec.y[a:b + m], speed[a:b + m]
        if not (np.isfinite(xs).all() and np.isfinite(sp).all()):
            continue
        n = b - a
        dx, dy = xs[n - 1] - xs[0], ys[n - 1] - ys[0]
        amp = np.hypot(dx, dy)
        v = sp[:n]
        j = int(np.argmax(v))
        tt = np.arange(n) / max(n - 1, 1)
        w = v / v.sum()
        mu = (w * tt).sum()
        sd = np.sqrt((w * (tt - mu) ** 2).sum())
        skew = (w * (tt - mu) ** 3).sum() / max(sd ** 3, 1e-12)
        ax, ay = xs[n - 1:], ys[n - 1:]
        ux, uy = (dx / amp, dy / amp) if amp > 0 else (1.0, 0.0)
        along = (ax - ax[0]) * ux + (ay - ay[0]) * uy
        rows.append([amp, n / fs, v[j], j / max(n - 1, 1), skew,
                     np.hypot(np.diff(ax), np.diff(ay)).sum(),
                     np.hypot(ax[-1] - ax[0], ay[-1] - ay[0]), sp[n:].max(), -along.min()])
    return np.array(rows, dtype=np.float64).reshape(-1, len(SAC_FEATURES))


#: columns of :func:`window_rows`
WINDOW_COLUMNS = ("vx", "vy", "resid_pow_5_20", "pow_20_100", "pow_floor", "prev",
                  "pow_upper")


def window_rows(recs: list[Labelled], window_s: float = 0.2) -> NDArray[np.float64]:
    """Fixational motion in non-overlapping windows of fixations (the C2ST's), split
    into a straight line (drift that keeps its direction) and what is left about it.

    One row per window, :data:`WINDOW_COLUMNS`: the line's velocity (deg/s, x and y),
    log10 of the mean Hann periodogram (x plus y) of the detrended window over
    5-20 Hz and of the window over 20-100 Hz and over 0.3-0.45 of the rate (tracker
    noise alone), the row of the window before it in the same fixation (-1: none),
    and the periodogram over 0.15-0.3 of the rate (with ``pow_floor``: the noise's colour).
    """
    rows: list[list[float]] = []
    for rec in recs:
        fs = rec.rate_hz
        n = int(round(window_s * fs))
        t = (np.arange(n) - (n - 1) / 2) / fs
        win = np.hanning(n)
        f = np.fft.rfftfreq(n, 1.0 / fs)
        b_lo, b_mid = (f >= 5) & (f < 20), (f >= 20) & (f < 100)
        b_hi = (f >= 0.3 * fs) & (f < 0.45 * fs)
        b_up = (f >= 0.15 * fs) & (f < 0.3 * fs)
        for a, b, k in runs(rec.label):
            if k != FIX:
                continue
            prev = -1
            for s0 in range(a, b - n + 1, n):
                xs, ys = rec.x[s0:s0 + n], rec.y[s0:s0 + n]
                if not (np.isfinite(xs).all() and np.isfinite(ys).all()):
                    prev = -1
                    continue
                vel = []
                pr = np.zeros(n // 2 + 1)
                pw = np.zeros(n // 2 + 1)
                for w in (xs, ys):
                    c = np.polyfit(t, w, 1)
                    vel.append(c[0])
                    pr = pr + np.abs(np.fft.rfft((w - np.polyval(c, t)) * win)) ** 2
                    pw = pw + np.abs(np.fft.rfft((w - w.mean()) * win)) ** 2
                rows.append([*vel, np.log10(pr[b_lo].mean()), np.log10(pw[b_mid].mean()),
                             np.log10(pw[b_hi].mean()) if b_hi.any() else np.nan, prev,
                             np.log10(pw[b_up].mean()) if b_up.any() else np.nan])
                prev = len(rows) - 1
    return np.array(rows, dtype=np.float64).reshape(-1, len(WINDOW_COLUMNS))


def velocity_pairs(rows: NDArray[np.float64]) -> NDArray[np.float64]:
    """(velocity in a window, in the next window of the same fixation), per axis: one
    row per pair and axis, from :func:`window_rows`."""
    prev = rows[:, 5].astype(int)
    has = prev >= 0
    return np.vstack([np.c_[rows[prev[has], 0], rows[has, 0]],
                      np.c_[rows[prev[has], 1], rows[has, 1]]])


def rank_correlation(pairs: NDArray[np.float64]) -> float:
    """Spearman's correlation of the two columns of ``pairs``."""
    ranks = np.argsort(np.argsort(pairs, axis=0), axis=0)
    return float(np.corrcoef(ranks.T)[0, 1])


def window_stats(rows: NDArray[np.float64]) -> dict[str, float]:
    """Summary of :func:`window_rows`: ``trend_speed`` (median speed of the lines),
    ``trend_lag1`` (rank correlation, per axis, of the line's velocity between
    consecutive windows), and the medians of ``resid_pow_5_20``, ``pow_20_100`` and
    ``pow_floor``.  Medians and ranks, because a few windows hold unlabelled small
    saccades."""
    nan = float("nan")
    if not rows.size:
        return {"trend_speed": nan, "trend_lag1": nan, "resid_pow_5_20": nan,
                "pow_20_100": nan, "pow_floor": nan}
    pairs = velocity_pairs(rows)
    lag1 = rank_correlation(pairs) if len(pairs) >= 10 else nan
    hi = rows[:, 4]
    return {"trend_speed": float(np.median(np.hypot(rows[:, 0], rows[:, 1]))),
            "trend_lag1": lag1, "resid_pow_5_20": float(np.median(rows[:, 2])),
            "pow_20_100": float(np.median(rows[:, 3])),
            "pow_floor": float(np.nanmedian(hi)) if np.isfinite(hi).any() else nan}


def after_swing(recs: list[Labelled], after_s: float = 0.04) -> dict[str, float]:
    """The post-saccadic swing of saccades over 2 deg, along the saccade: ``after_min_ms``
    (median time from the saccade's end to the lowest point in the ``after_s`` after it)
    and ``after_rebound_ratio`` (median rise after that point / median fall to it: an
    oscillation's decay per half cycle)."""
    tmin, fall, rise = [], [], []
    for rec in recs:
        m = int(round(after_s * rec.rate_hz))
        for a, b, k in runs(rec.label):
            if k != SAC or b + m > rec.t.size:
                continue
            dx, dy = rec.x[b - 1] - rec.x[a], rec.y[b - 1] - rec.y[a]
            amp = math.hypot(dx, dy)
            seg_x, seg_y = rec.x[b - 1:b + m], rec.y[b - 1:b + m]
            if amp < 2 or not (np.isfinite(seg_x).all() and np.isfinite(seg_y).all()):
                continue
            along = ((seg_x - seg_x[0]) * dx + (seg_y - seg_y[0]) * dy) / amp
            j = int(np.argmin(along))
            tmin.append(j / rec.rate_hz * 1e3)
            fall.append(-along[j])
            rise.append(along[j:].max() - along[j])
    nan = float("nan")
    if len(tmin) < 5 or np.median(fall) <= 0:
        return {"after_min_ms": nan, "after_rebound_ratio": nan}
    return {"after_min_ms": float(np.median(tmin)),
            "after_rebound_ratio": float(np.median(rise) / np.median(fall))}


def summary(recs: list[Labelled]) -> dict[str, float]:
    """The statistics of lookAtPoint_EL's README table, over a set of recordings.

    Keys: ``fix_dur_median_ms``, ``fix_dur_q25_ms``, ``fix_dur_q75_ms``,
    ``sac_amp_median_deg``, ``sac_under_1deg``, ``sac_dur_median_ms``,
    ``pso_per_saccade``, ``pso_dur_median_ms``, ``pso_sample_share``,
    ``peak_time_frac`` (saccades over 3 deg), ``ms_gain``, ``ms_exponent``
    (Vpeak = gain A^exponent over saccades 0.5-20 deg), ``rms_s2s_deg``,
    ``std_deg`` (central 100 ms of fixations), ``disp_200ms_deg``,
    ``psd_slope_2_20``, ``psd_slope_20_100``, ``blink_per_min``,
    ``blink_dur_median_ms`` (runs labelled blink), ``min_interval_ms``,
    ``small_sac_per_min`` and ``large_sac_per_min`` (below and above 1.5 deg),
    ``small_sac_amp_median``, ``large_sac_amp_median``; ``after_peak_speed`` and
    ``after_back_deg``: medians over saccades over 2 deg of the peak speed and of the
    largest swing back in the 40 ms after them (:mod:`eyeviewer.analysis.c2st`);
    ``peak_factor``: median of peak velocity x duration / amplitude over 3 deg;
    and those of :func:`window_stats`.
    ``rms_s2s_deg`` is the median over fixations of each one's RMS; ``std_deg``
    and ``disp_200ms_deg`` are medians over fixations and windows.
    """
    fd, sacs, psos, s2s, std, disp, bl = [], [], [], [], [], [], []
    speeds: list[NDArray[np.float64]] = []
    n_pso = n_total = 0
    dur_s = 0.0
    min_dt = np.inf
    for rec in recs:
        fs = rec.rate_hz
        dur_s += float(rec.t[-1] - rec.t[0])
        min_dt = min(min_dt, float(np.min(np.diff(rec.t))))
        n_total += rec.t.size
        n_pso += int(np.sum(rec.label == PSO))
        vx, vy = velocity(rec)
        speed = np.hypot(vx, vy)
        speeds.append(speed)
        sacs += saccades(rec, speed)
        for a, b, k in runs(rec.label):
            if k == FIX:
                fd.append((b - a) / fs * 1e3)
                xs, ys = rec.x[a:b], rec.y[a:b]
                d = np.hypot(np.diff(xs), np.diff(ys))
                d = d[np.isfinite(d)]
                if d.size:
                    s2s.append(float(np.sqrt(np.mean(d ** 2))))
                n100 = int(round(0.1 * fs))
                if b - a >= n100:
                    c0 = (a + b - n100) // 2
                    cx, cy = rec.x[c0:c0 + n100], rec.y[c0:c0 + n100]
                    if np.isfinite(cx).all():
                        std.append(float(np.sqrt(np.var(cx) + np.var(cy))))
                n200 = int(round(0.2 * fs))
                for s in range(a, b - n200, n200):
                    dd = np.hypot(rec.x[s + n200] - rec.x[s], rec.y[s + n200] - rec.y[s])
                    if np.isfinite(dd):
                        disp.append(float(dd))
            elif k == PSO:
                psos.append((b - a) / fs * 1e3)
            elif k == BLINK:
                bl.append((b - a) / fs * 1e3)
    amps = np.array([s.amplitude for s in sacs])
    big = [s.peak_time_frac for s in sacs if s.amplitude > 3]
    ms = [(s.amplitude, s.peak_velocity) for s in sacs if 0.5 <= s.amplitude <= 20]
    gain = expo = float("nan")
    if len(ms) >= 3:
        a_, v_ = np.log(np.array(ms)).T
        expo, lg = np.polyfit(a_, v_, 1)
        gain = float(np.exp(lg))
    f, p = fixation_psd(recs)
    sf = np.vstack([saccade_features(r, sp) for r, sp in zip(recs, speeds)])
    sf = sf[sf[:, 0] > 2.0]
    after_speed = float(np.median(sf[:, SAC_FEATURES.index("after_peak_speed")])) if sf.size \
        else float("nan")
    after_back = float(np.median(sf[:, SAC_FEATURES.index("after_back")])) if sf.size \
        else float("nan")
    swing = after_swing(recs)
    return {
        "fix_dur_median_ms": float(np.median(fd)) if fd else float("nan"),
        "fix_dur_q25_ms": float(np.percentile(fd, 25)) if fd else float("nan"),
        "fix_dur_q75_ms": float(np.percentile(fd, 75)) if fd else float("nan"),
        "sac_amp_median_deg": float(np.median(amps)) if amps.size else float("nan"),
        "sac_under_1deg": float(np.mean(amps < 1)) if amps.size else float("nan"),
        "sac_dur_median_ms": float(np.median([s.duration_s for s in sacs]) * 1e3) if sacs
        else float("nan"),
        "pso_per_saccade": float(np.mean([s.pso_after > 0 for s in sacs])) if sacs
        else float("nan"),
        "pso_dur_median_ms": float(np.median(psos)) if psos else float("nan"),
        "pso_sample_share": n_pso / max(n_total, 1),
        "peak_time_frac": float(np.median(big)) if big else float("nan"),
        "ms_gain": gain, "ms_exponent": float(expo),
        "rms_s2s_deg": float(np.median(s2s)) if s2s else float("nan"),
        "std_deg": float(np.median(std)) if std else float("nan"),
        "disp_200ms_deg": float(np.median(disp)) if disp else float("nan"),
        "psd_slope_2_20": _slope(f, p, 2, 20) if f.size else float("nan"),
        "psd_slope_20_100": _slope(f, p, 20, 100) if f.size else float("nan"),
        "blink_per_min": len(bl) / dur_s * 60 if dur_s else float("nan"),
        "blink_dur_median_ms": float(np.median(bl)) if bl else float("nan"),
        "min_interval_ms": min_dt * 1e3,
        "after_peak_speed": after_speed, "after_back_deg": after_back, **swing,
        "peak_factor": float(np.median([s.peak_velocity * s.duration_s / s.amplitude
                                        for s in sacs if s.amplitude > 3]))
        if any(s.amplitude > 3 for s in sacs) else float("nan"),
        "small_sac_per_min": float(np.sum(amps < 1.5)) / dur_s * 60 if dur_s else float("nan"),
        "small_sac_amp_median": float(np.median(amps[amps < 1.5])) if (amps < 1.5).any()
        else float("nan"),
        "large_sac_amp_median": float(np.median(amps[amps >= 1.5])) if (amps >= 1.5).any()
        else float("nan"),
        "large_sac_per_min": float(np.sum(amps >= 1.5)) / dur_s * 60 if dur_s else float("nan"),
        **window_stats(window_rows(recs)),
    }
