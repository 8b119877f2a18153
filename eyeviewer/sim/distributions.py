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


def duration_draw(rng: np.random.Generator, family: str, mean: float, sd: float, lo: float,
                  hi: float, tau: float = 0.0) -> float:
    """One duration from a family with untruncated ``mean`` and ``sd``, truncated to [lo, hi].

    ``truncnormal`` is :func:`truncated_normal` (the chapter's); ``gamma`` and
    ``lognormal`` are parameterised by their mean and SD; ``exgauss`` is a normal
    plus an exponential of mean ``tau`` (normal mean ``mean - tau``, SD
    ``sqrt(sd^2 - tau^2)``, zero when ``tau >= sd``).  Truncation is by rejection;
    after 1000 rejections (under 1e-3 of the mass inside) the draw is clamped.
    """
    if family == "truncnormal":
        return truncated_normal(rng, mean, sd, lo, hi)
    x = mean
    for _ in range(1000):
        if family == "gamma":
            k = (mean / sd) ** 2
            x = rng.gamma(k, sd * sd / mean)
        elif family == "lognormal":
            x = lognormal_mean_sd(rng, mean, sd)
        elif family == "exgauss":
            sig = math.sqrt(max(sd * sd - tau * tau, 0.0))
            x = (mean - tau) + sig * rng.standard_normal() + rng.exponential(tau) if tau > 0 \
                else mean + sig * rng.standard_normal()
        else:
            raise ValueError(f"unknown duration family {family!r}")
        if lo <= x <= hi:
            return float(x)
    return float(min(max(x, lo), hi))


def lognormal_median(rng: np.random.Generator, median: float, sd_log: float) -> float:
    """One lognormal draw given its median and SD in log units."""
    return float(median * math.exp(sd_log * rng.standard_normal()))


def lognormal_mean_sd(rng: np.random.Generator, mean: float, sd: float) -> float:
    """One lognormal draw with the given mean and SD (the mean itself if sd <= 0)."""
    if sd <= 0:
        return mean
    s2 = math.log1p((sd / mean) ** 2)
    return math.exp(math.log(mean) - 0.5 * s2 + math.sqrt(s2) * rng.standard_normal())
