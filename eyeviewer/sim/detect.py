"""Fixation and saccade detection: dispersion threshold (I-DT) and velocity threshold (I-VT).

Both follow Salvucci and Goldberg (2000), "Identifying fixations and saccades in
eye-tracking protocols" (ETRA), on gaze in degrees of visual angle and times in
seconds (irregular sampling allowed).  numpy only; no GL or GUI imports.

Missing data (NaN gaze, e.g. blinks with tracker data loss) splits the
recording into valid segments: no fixation or saccade spans a NaN sample.

* **I-DT**: a window covering at least ``min_duration_s`` is a fixation when its
  dispersion ``D = (max x - min x) + (max y - min y)`` is at most
  ``dispersion_deg``; it is then grown while ``D`` stays within the threshold
  (D only grows with the window, so the largest window is found by bisection).
  Otherwise the window start moves on by one sample.  The samples between two
  fixations of one segment form a saccade.
* **I-VT**: the speed at each sample is the slope of a least-squares line
  through the positions within ``+- window_s / 2`` (an order-1 Savitzky-Golay
  differentiator that uses the true sample times, so irregular sampling is
  fine); samples faster than ``velocity_deg_s`` are saccade samples.  Runs of
  slower samples lasting at least ``min_fixation_s`` are fixations; runs of
  faster samples between two fixations of one segment are saccades.

A fixation's position is the mean of its samples.  :func:`merge_fixations`
joins consecutive fixations that lie close together across a short gap (a
blink, or a long fixation that I-DT cut in two).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import ArrayLike, NDArray

from ..errors import BadInput

METHODS = ("idt", "ivt")


class DetectionError(BadInput, ValueError):
    """The input of a detector or its thresholds are invalid (one-line message)."""


@dataclass(frozen=True)
class Fixation:
    """A detected fixation: onset (s), duration (s), mean position (deg), sample count."""
    onset_s: float
    duration_s: float
    x_deg: float
    y_deg: float
    n_samples: int = 0

    @property
    def offset_s(self) -> float:
        return self.onset_s + self.duration_s


@dataclass(frozen=True)
class Saccade:
    """A detected saccade: onset (s), duration (s), start and end position (deg)."""
    onset_s: float
    duration_s: float
    x0_deg: float
    y0_deg: float
    x1_deg: float
    y1_deg: float
    peak_velocity_deg_s: float = math.nan

    @property
    def offset_s(self) -> float:
        return self.onset_s + self.duration_s

    @property
    def amplitude_deg(self) -> float:
        """Great-circle angle between start and end (deg)."""
        from .geometry import amplitude_deg_scalar
        return amplitude_deg_scalar(self.x0_deg, self.y0_deg, self.x1_deg, self.y1_deg)


@dataclass
class Detection:
    """What a detector found, in time order."""
    fixations: list[Fixation] = field(default_factory=list)
    saccades: list[Saccade] = field(default_factory=list)
    method: str = ""

    def fixation_array(self) -> NDArray[np.float64]:
        """``(n, 4)`` float64: onset_s, duration_s, x_deg, y_deg."""
        return np.array([[f.onset_s, f.duration_s, f.x_deg, f.y_deg] for f in self.fixations],
                        dtype=np.float64).reshape(-1, 4)

    def saccade_array(self) -> NDArray[np.float64]:
        """``(n, 2)`` float64: onset_s, duration_s."""
        return np.array([[s.onset_s, s.duration_s] for s in self.saccades],
                        dtype=np.float64).reshape(-1, 2)


# ------------------------------------------------------------------ helpers
def _inputs(t_s: ArrayLike, x_deg: ArrayLike, y_deg: ArrayLike
            ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    t = np.asarray(t_s, dtype=np.float64).ravel()
    x = np.asarray(x_deg, dtype=np.float64).ravel()
    y = np.asarray(y_deg, dtype=np.float64).ravel()
    if not (t.size == x.size == y.size):
        raise DetectionError(f"time, x and y must have the same length, got "
                             f"{t.size}, {x.size}, {y.size}")
    if not np.all(np.isfinite(t)):
        raise DetectionError("sample times must all be finite")
    if t.size > 1 and not np.all(np.diff(t) > 0):
        k = int(np.argmin(np.diff(t) > 0)) + 1
        raise DetectionError(f"sample times must strictly increase; sample {k} "
                             f"(t = {t[k]:.9g} s) is not after the one before")
    return t, x, y


def _check_positive(name: str, value: float, allow_zero: bool = False) -> float:
    v = float(value)
    ok = math.isfinite(v) and (v >= 0 if allow_zero else v > 0)
    if not ok:
        kind = "non-negative" if allow_zero else "positive"
        raise DetectionError(f"{name} = {value!r} must be a {kind} finite number")
    return v


def valid_segments(x: NDArray[np.float64], y: NDArray[np.float64]) -> list[tuple[int, int]]:
    """Half-open index ranges ``[a, b)`` of consecutive samples with finite x and y."""
    ok = np.isfinite(x) & np.isfinite(y)
    if not ok.any():
        return []
    d = np.diff(np.concatenate([[0], ok.astype(np.int8), [0]]))
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1)
    return list(zip(starts.tolist(), ends.tolist()))


def _sample_period(t: NDArray[np.float64]) -> float:
    return float(np.median(np.diff(t))) if t.size > 1 else 1.0


def _fix(t: NDArray[np.float64], x: NDArray[np.float64], y: NDArray[np.float64],
         a: int, b: int, dt: float) -> Fixation:
    """Fixation of samples ``[a, b)``; it lasts until one sample period after its last."""
    return Fixation(float(t[a]), float(t[b - 1] - t[a] + dt), float(np.mean(x[a:b])),
                    float(np.mean(y[a:b])), b - a)


# --------------------------------------------------------------------- I-DT
def idt(t_s: ArrayLike, x_deg: ArrayLike, y_deg: ArrayLike, *, dispersion_deg: float = 1.0,
        min_duration_s: float = 0.1) -> Detection:
    """Dispersion-threshold identification (I-DT).

    Parameters
    ----------
    t_s : (n,) sample times (s), strictly increasing.
    x_deg, y_deg : (n,) gaze (deg); NaN marks lost samples.
    dispersion_deg : threshold on ``(max x - min x) + (max y - min y)`` (deg).
    min_duration_s : shortest fixation (s); the initial window spans at least this.

    Returns
    -------
    Detection : fixations (mean positions) and the saccades between them.
    """
    t, x, y = _inputs(t_s, x_deg, y_deg)
    thr = _check_positive("dispersion_deg", dispersion_deg)
    dmin = _check_positive("min_duration_s", min_duration_s, allow_zero=True)
    dt = _sample_period(t)
    out = Detection(method="idt")

    def disp(a: int, b: int) -> float:
        xs, ys = x[a:b], y[a:b]
        return float(xs.max() - xs.min() + ys.max() - ys.min())

    for s0, s1 in valid_segments(x, y):
        seg_fix: list[tuple[int, int]] = []
        i = s0
        # the window [i, j) must span >= dmin: t[j-1] - t[i] + dt >= dmin
        while i < s1:
            j = int(np.searchsorted(t, t[i] + dmin - dt - 1e-12, side="left")) + 1
            j = max(j, i + 1)
            if j > s1:
                break
            if disp(i, j) > thr:
                i += 1
                continue
            # grow: largest j' in [j, s1] with disp(i, j') <= thr (monotone in j')
            lo, step = j, 1
            hi = j
            while True:
                cand = min(lo + step, s1)
                if disp(i, cand) <= thr:
                    lo = cand
                    if cand == s1:
                        hi = s1
                        break
                    step *= 2
                else:
                    hi = cand
                    break
            # invariant: disp(i, lo) <= thr; disp(i, hi) > thr unless hi == lo == s1
            while hi - lo > 1:
                mid = (lo + hi) // 2
                if disp(i, mid) <= thr:
                    lo = mid
                else:
                    hi = mid
            seg_fix.append((i, lo))
            i = lo
        for (a, b) in seg_fix:
            out.fixations.append(_fix(t, x, y, a, b, dt))
        for (a0, b0), (a1, b1) in zip(seg_fix, seg_fix[1:]):
            if a1 > b0:   # samples between two fixations: a saccade
                out.saccades.append(Saccade(float(t[b0]), float(t[a1] - t[b0]),
                                            float(x[b0 - 1]), float(y[b0 - 1]),
                                            float(x[a1]), float(y[a1])))
    return out


# --------------------------------------------------------------------- I-VT
def velocity(t_s: ArrayLike, x_deg: ArrayLike, y_deg: ArrayLike, window_s: float = 0.02
             ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Gaze velocity (deg/s) per sample: slope of a least-squares line over a window.

    The window holds ``2 m + 1`` samples centred on each sample, ``m`` =
    ``round(window_s / 2 / median period)`` (at least 1).  Samples whose window
    leaves the recording or touches a NaN get NaN.

    Returns
    -------
    vx, vy : (n,) float64, deg/s.
    """
    t, x, y = _inputs(t_s, x_deg, y_deg)
    w = _check_positive("window_s", window_s)
    n = t.size
    vx = np.full(n, np.nan)
    vy = np.full(n, np.nan)
    m = max(1, int(round(w / 2.0 / _sample_period(t))))
    k = 2 * m + 1
    if n < k:
        return vx, vy
    chunk = max(1, 2_000_000 // k)
    for a in range(0, n - k + 1, chunk):
        b = min(a + chunk, n - k + 1) + k - 1
        T = sliding_window_view(t[a:b], k)
        T = T - T.mean(axis=1, keepdims=True)
        den = np.einsum("ij,ij->i", T, T)
        for src, dst in ((x, vx), (y, vy)):
            X = sliding_window_view(src[a:b], k)
            X = X - X.mean(axis=1, keepdims=True)   # NaN anywhere -> NaN slope
            dst[a + m:a + m + T.shape[0]] = np.einsum("ij,ij->i", T, X) / den
    return vx, vy


def ivt(t_s: ArrayLike, x_deg: ArrayLike, y_deg: ArrayLike, *, velocity_deg_s: float = 30.0,
        min_fixation_s: float = 0.06, window_s: float = 0.02,
        min_saccade_s: float = 0.0) -> Detection:
    """Velocity-threshold identification (I-VT).

    Parameters
    ----------
    t_s : (n,) sample times (s), strictly increasing.
    x_deg, y_deg : (n,) gaze (deg); NaN marks lost samples.
    velocity_deg_s : samples faster than this are saccade samples (default 30 deg/s,
        the common choice for research-grade trackers; Olsen 2012, Tobii I-VT filter).
    min_fixation_s : slower runs shorter than this are not fixations (default 60 ms).
    window_s : span of the velocity estimate (default 20 ms; see :func:`velocity`).
    min_saccade_s : faster runs shorter than this are ignored (merged into the
        fixation around them); default 0 (keep all).

    Returns
    -------
    Detection : fixations and saccades; a saccade is a run of fast samples that
    lies between two fixations with no lost sample in between.
    """
    t, x, y = _inputs(t_s, x_deg, y_deg)
    thr = _check_positive("velocity_deg_s", velocity_deg_s)
    fmin = _check_positive("min_fixation_s", min_fixation_s, allow_zero=True)
    smin = _check_positive("min_saccade_s", min_saccade_s, allow_zero=True)
    vx, vy = velocity(t, x, y, window_s)
    speed = np.hypot(vx, vy)
    dt = _sample_period(t)
    out = Detection(method="ivt")
    valid = np.isfinite(speed)
    fast = valid & (speed > thr)
    slow = valid & ~fast
    if smin > 0:  # fast runs too short to be saccades count as slow
        for a, b in _runs(fast):
            if t[b - 1] - t[a] + dt < smin:
                slow[a:b] = True
                fast[a:b] = False
    for s0, s1 in valid_segments(np.where(valid, 0.0, np.nan), np.zeros(t.size)):
        fixes = [(a, b) for a, b in _runs(slow[s0:s1], s0)
                 if t[b - 1] - t[a] + dt >= fmin - 1e-12]
        for a, b in fixes:
            out.fixations.append(_fix(t, x, y, a, b, dt))
        for (a0, b0), (a1, b1) in zip(fixes, fixes[1:]):
            if a1 <= b0:
                continue
            sel = slice(b0, a1)
            if not fast[sel].any():
                continue
            fi = np.flatnonzero(fast[sel]) + b0
            a, b = int(fi[0]), int(fi[-1]) + 1
            out.saccades.append(Saccade(float(t[a]), float(t[b - 1] - t[a] + dt),
                                        float(x[a0:b0].mean()), float(y[a0:b0].mean()),
                                        float(x[a1:b1].mean()), float(y[a1:b1].mean()),
                                        float(np.max(speed[a:b]))))
    return out


def _runs(mask: NDArray[np.bool_], offset: int = 0) -> list[tuple[int, int]]:
    """Half-open ranges of True runs in ``mask``."""
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return [(int(a) + offset, int(b) + offset)
            for a, b in zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1))]


# ---------------------------------------------------------------- merging
def merge_fixations(fixations: list[Fixation], *, max_gap_s: float, max_distance_deg: float
                    ) -> list[Fixation]:
    """Join consecutive fixations less than ``max_distance_deg`` apart across a gap of at
    most ``max_gap_s``; the joined position is the sample-weighted mean."""
    out: list[Fixation] = []
    for f in fixations:
        if out:
            p = out[-1]
            gap = f.onset_s - p.offset_s
            if gap <= max_gap_s and math.hypot(f.x_deg - p.x_deg, f.y_deg - p.y_deg) \
                    <= max_distance_deg:
                n0, n1 = max(p.n_samples, 1), max(f.n_samples, 1)
                out[-1] = Fixation(p.onset_s, f.offset_s - p.onset_s,
                                   (p.x_deg * n0 + f.x_deg * n1) / (n0 + n1),
                                   (p.y_deg * n0 + f.y_deg * n1) / (n0 + n1), n0 + n1)
                continue
        out.append(f)
    return out


def detect(t_s: ArrayLike, x_deg: ArrayLike, y_deg: ArrayLike, method: str = "idt",
           **thresholds: float) -> Detection:
    """Run ``method`` ("idt" or "ivt") with its keyword thresholds."""
    if method == "idt":
        return idt(t_s, x_deg, y_deg, **thresholds)
    if method == "ivt":
        return ivt(t_s, x_deg, y_deg, **thresholds)
    raise DetectionError(f"detection method {method!r} is not allowed; allowed: idt, ivt")


__all__ = ["METHODS", "DetectionError", "Fixation", "Saccade", "Detection", "idt", "ivt",
           "velocity", "merge_fixations", "detect", "valid_segments"]
