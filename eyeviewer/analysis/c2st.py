"""Classifier two-sample test (C2ST): can a classifier tell two sets of recordings apart?

Two kinds of items, each reduced to a feature vector computed from the tracked
signal the same way for both sets:

* fixation windows: non-overlapping 200 ms windows inside fixation runs, with
  no lost sample: RMS sample-to-sample deviation, STD, displacement, speed
  percentiles (50, 90, max), log band powers (5-20, 20-50, 50-100, 100-250 Hz);
* saccades: every complete saccade run with 40 ms of signal after it:
  amplitude, duration, peak velocity, time of peak / duration, velocity
  skewness, and the post-saccadic motion over those 40 ms (path length, net
  displacement, peak speed, the largest excursion back along the saccade).

Classes are balanced by subsampling the larger one (seeded); the classifier is
gradient boosting (scikit-learn's HistGradientBoostingClassifier), scored by
5-fold stratified cross-validation.  Accuracy 0.5 is chance; its standard
error under the null is ``0.5 / sqrt(n)`` for ``n`` items.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .measure import FIX, Labelled, runs, saccade_features, velocity

WINDOW_S = 0.2
FIX_FEATURES = ("rms_s2s", "std", "displacement", "speed_p50", "speed_p90", "speed_max",
                "pow_5_20", "pow_20_50", "pow_50_100", "pow_100_250")


def fixation_features(rec: Labelled) -> NDArray[np.float64]:
    """One row of :data:`FIX_FEATURES` per 200 ms fixation window."""
    fs = rec.rate_hz
    n = int(round(WINDOW_S * fs))
    vx, vy = velocity(rec)
    speed = np.hypot(vx, vy)
    freqs = np.fft.rfftfreq(n, 1.0 / fs)
    bands = [(5, 20), (20, 50), (50, 100), (100, 250)]
    win = np.hanning(n)
    rows = []
    for a, b, k in runs(rec.label):
        if k != FIX:
            continue
        for s in range(a, b - n + 1, n):
            xs, ys, sp = rec.x[s:s + n], rec.y[s:s + n], speed[s:s + n]
            if not (np.isfinite(xs).all() and np.isfinite(sp).all()):
                continue
            d = np.hypot(np.diff(xs), np.diff(ys))
            px = np.abs(np.fft.rfft((xs - xs.mean()) * win)) ** 2
            py = np.abs(np.fft.rfft((ys - ys.mean()) * win)) ** 2
            pw = px + py
            bp = [np.log10(pw[(freqs >= lo) & (freqs < hi)].mean() + 1e-20) for lo, hi in bands
                  if hi < fs / 2]
            bp += [0.0] * (4 - len(bp))
            rows.append([np.sqrt(np.mean(d ** 2)), np.sqrt(xs.var() + ys.var()),
                         np.hypot(xs[-1] - xs[0], ys[-1] - ys[0]),
                         np.percentile(sp, 50), np.percentile(sp, 90), sp.max(), *bp])
    return np.array(rows, dtype=np.float64).reshape(-1, len(FIX_FEATURES))


@dataclass
class C2STResult:
    accuracy: float
    fold_accuracies: list[float]
    n_per_class: int

    @property
    def se(self) -> float:
        """Standard error of the accuracy under the null (chance)."""
        return 0.5 / np.sqrt(2 * self.n_per_class) if self.n_per_class else float("nan")

    def __str__(self) -> str:
        return f"{self.accuracy:.3f} (n = {self.n_per_class} per class, chance SE {self.se:.3f})"


def c2st(a: NDArray[np.float64], b: NDArray[np.float64], seed: int = 0,
         max_per_class: int = 5000) -> C2STResult:
    """5-fold cross-validated accuracy of gradient boosting telling rows of ``a`` from ``b``."""
    from sklearn.ensemble import HistGradientBoostingClassifier
    from sklearn.model_selection import StratifiedKFold, cross_val_score
    rng = np.random.default_rng(seed)
    n = min(len(a), len(b), max_per_class)
    if n < 10:
        raise ValueError(f"too few items for a two-sample test ({len(a)} and {len(b)})")
    xa = a[rng.choice(len(a), n, replace=False)]
    xb = b[rng.choice(len(b), n, replace=False)]
    x = np.vstack([xa, xb])
    y = np.r_[np.zeros(n), np.ones(n)]
    clf = HistGradientBoostingClassifier(random_state=seed)
    cv = StratifiedKFold(5, shuffle=True, random_state=seed)
    scores = cross_val_score(clf, x, y, cv=cv, scoring="accuracy")
    return C2STResult(float(scores.mean()), [float(s) for s in scores], n)


def compare(real: list[Labelled], synth: list[Labelled], seed: int = 0
            ) -> dict[str, C2STResult]:
    """C2ST accuracies on fixation windows and on saccades."""
    fa = np.vstack([fixation_features(r) for r in real])
    fb = np.vstack([fixation_features(r) for r in synth])
    sa = np.vstack([saccade_features(r) for r in real])
    sb = np.vstack([saccade_features(r) for r in synth])
    return {"fixation": c2st(fa, fb, seed), "saccade": c2st(sa, sb, seed)}
