"""Saccades: the normalised quintic profile and the main sequence (eq. 16.1, 16.2).

The chapter's ``H(t) = t^5/10 - t^4/4 + t^3/6`` reaches only 1/60 at ``t = 1``;
eyeviewer uses the normalised minimum-jerk form ``H(t) = 10 t^3 - 15 t^4 + 6 t^5``
(H(0) = 0, H(1) = 1, zero velocity and acceleration at both ends, peak velocity
``1.875 theta / dt`` at ``t = 0.5``) and interpolates
``p(t) = C_{i-1} + H(t / dt) (C_i - C_{i-1})``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

PEAK_VELOCITY_FACTOR = 1.875  # max of H'(u) = 30 u^2 (1 - u)^2, at u = 0.5


def quintic(u: ArrayLike) -> NDArray[np.float64]:
    """Normalised position profile ``H(u)``, ``u`` clipped to [0, 1]."""
    u = np.clip(np.asarray(u, dtype=np.float64), 0.0, 1.0)
    return u * u * u * (10.0 + u * (-15.0 + 6.0 * u))


def quintic_velocity(u: ArrayLike) -> NDArray[np.float64]:
    """``dH/du = 30 u^2 (1 - u)^2`` (zero outside [0, 1])."""
    u = np.asarray(u, dtype=np.float64)
    v = 30.0 * u * u * (1.0 - u) ** 2
    return np.where((u >= 0) & (u <= 1), v, 0.0)


def main_sequence_s(amplitude_deg: ArrayLike, d_ms_per_deg: float, d0_ms: float
                    ) -> NDArray[np.float64]:
    """Saccade duration (s) of eq. 16.1: ``dt = d theta + D0`` (ms)."""
    return (d_ms_per_deg * np.asarray(amplitude_deg, dtype=np.float64) + d0_ms) * 1e-3


def peak_velocity_deg_s(amplitude_deg: ArrayLike, duration_s: ArrayLike) -> NDArray[np.float64]:
    """Peak velocity (deg/s) of the quintic profile: ``1.875 theta / dt``."""
    return PEAK_VELOCITY_FACTOR * np.asarray(amplitude_deg, float) / np.asarray(duration_s, float)
