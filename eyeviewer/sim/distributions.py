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
    if sd == 0.0:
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
    return float(truncnorm.ppf(rng.random(), a, b, loc=mean, scale=sd))


def truncated_normal_mean(mean: float, sd: float, lo: float, hi: float) -> float:
    """Mean of N(mean, sd) truncated to [lo, hi]."""
    if sd == 0.0:
        return min(max(mean, lo), hi)
    a, b = (lo - mean) / sd, (hi - mean) / sd
    mass = 0.5 * (math.erf(b / math.sqrt(2)) - math.erf(a / math.sqrt(2)))
    if mass < 1e-12:
        from scipy.stats import truncnorm
        return float(truncnorm.mean(a, b, loc=mean, scale=sd))

    def pdf(z: float) -> float:
        return math.exp(-0.5 * z * z) / math.sqrt(2 * math.pi)

    return mean + sd * (pdf(a) - pdf(b)) / mass
