"""Random draws used by the model: truncated normals by rejection."""

from __future__ import annotations

import math

import numpy as np


def truncated_normal(rng: np.random.Generator, mean: float, sd: float, lo: float,
                     hi: float) -> float:
    """One draw of N(mean, sd) truncated to [lo, hi], by rejection.

    Rejection keeps the shape of the normal inside the interval exactly.  Where the
    interval holds under 1e-3 of the normal's mass (rejection would spin), the draw
    falls back to inverse-CDF sampling of the same truncated law.
    """
    if sd <= 1e-9 * max(hi - lo, abs(mean), 1e-300):   # a point mass (clamped)
        return min(max(mean, lo), hi)
    a = (lo - mean) / sd
    b = (hi - mean) / sd
    mass = 0.5 * (math.erf(b / math.sqrt(2)) - math.erf(a / math.sqrt(2)))
    if mass > 1e-3:
        while True:
            x = mean + sd * rng.standard_normal()
            if lo <= x <= hi:
                return float(x)
    from scipy.stats import truncnorm
    x = float(truncnorm.ppf(rng.random(), a, b, loc=mean, scale=sd))
    return x if math.isfinite(x) else (lo if mean < lo else hi)  # all mass at one edge


def truncated_normal_mean(mean: float, sd: float, lo: float, hi: float) -> float:
    """Mean of N(mean, sd) truncated to [lo, hi]."""
    if sd <= 1e-9 * max(hi - lo, abs(mean), 1e-300):
        return min(max(mean, lo), hi)
    a, b = (lo - mean) / sd, (hi - mean) / sd
    mass = 0.5 * (math.erf(b / math.sqrt(2)) - math.erf(a / math.sqrt(2)))
    if mass < 1e-12:
        from scipy.stats import truncnorm
        m = float(truncnorm.mean(a, b, loc=mean, scale=sd))
        return m if math.isfinite(m) else (lo if mean < lo else hi)

    def pdf(z: float) -> float:
        return math.exp(-0.5 * z * z) / math.sqrt(2 * math.pi)

    return mean + sd * (pdf(a) - pdf(b)) / mass
