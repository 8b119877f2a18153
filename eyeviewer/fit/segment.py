"""Event detection for unlabelled recordings: adaptive velocity threshold with PSOs.

After Nystrom & Holmqvist (2010): the peak threshold is found iteratively as
``mean + 6 SD`` of the speeds below it (start 100 deg/s, until it moves by less
than 1 deg/s); saccades are the runs above it, widened to where the speed drops
below the onset threshold ``mean + 3 SD``; a PSO is the stretch up to 40 ms after
a saccade's end in which the speed rises above the onset threshold again; lost
samples are blinks; everything else is fixation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..analysis.measure import BLINK, FIX, PSO, SAC, Labelled, velocity


@dataclass(frozen=True)
class Detection:
    """What the detector used, for the report."""
    peak_deg_s: float
    onset_deg_s: float
    method: str = ("adaptive velocity threshold (Nystrom & Holmqvist 2010) on "
                   "Savitzky-Golay speed, PSO = re-acceleration within 40 ms")

    def __str__(self) -> str:
        return (f"{self.method}; peak threshold {self.peak_deg_s:.1f} deg/s, onset "
                f"threshold {self.onset_deg_s:.1f} deg/s")


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    d = np.diff(np.r_[0, mask.astype(np.int8), 0])
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def segment(rec: Labelled) -> tuple[Labelled, Detection]:
    """``rec`` with its labels replaced by detected ones."""
    fs = rec.rate_hz
    window = max(5, int(round(0.009 * fs)) | 1)
    vx, vy = velocity(rec, window)
    sp = np.hypot(vx, vy)
    ok = np.isfinite(sp)
    pt = 100.0
    for _ in range(100):
        below = sp[ok & (sp < pt)]
        if below.size < 2:
            break
        new = float(below.mean() + 6 * below.std())
        if abs(new - pt) < 1.0:
            pt = new
            break
        pt = new
    below = sp[ok & (sp < pt)]
    onset = float(below.mean() + 3 * below.std()) if below.size else pt
    lab = np.full(rec.t.size, FIX, dtype=np.int8)
    fast = ok & (sp > onset)
    min_len = max(2, int(round(0.006 * fs)))
    after = int(round(0.04 * fs))
    skip_until = 0
    for a, b in _runs(fast):
        if a < skip_until or b - a < min_len or not (sp[a:b] > pt).any():
            continue
        lab[a:b] = SAC
        # the PSO: the re-accelerations within 40 ms that stay below the peak
        # threshold (one above it is the next saccade, not a wobble)
        end = b
        for c, d in _runs(fast[b:b + after]):
            if (sp[b + c:b + d] > pt).any():
                break
            end = b + d
        if end > b:
            lab[b:end] = PSO
            skip_until = end
    lab[~np.isfinite(rec.x) | ~np.isfinite(rec.y)] = BLINK
    return Labelled(rec.t, rec.x, rec.y, lab), Detection(pt, onset)
