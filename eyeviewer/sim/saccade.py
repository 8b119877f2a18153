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
    x = np.clip(np.asarray(u, dtype=np.float64), 0.0, 1.0)
    return x * x * x * (10.0 + x * (-15.0 + 6.0 * x))


def quintic_velocity(u: ArrayLike) -> NDArray[np.float64]:
    """``dH/du = 30 u^2 (1 - u)^2`` (zero outside [0, 1])."""
    x = np.asarray(u, dtype=np.float64)
    v = 30.0 * x * x * (1.0 - x) ** 2
    return np.where((x >= 0) & (x <= 1), v, 0.0)


def main_sequence_s(amplitude_deg: ArrayLike, d_ms_per_deg: float, d0_ms: float
                    ) -> NDArray[np.float64]:
    """Saccade duration (s) of eq. 16.1: ``dt = d theta + D0`` (ms)."""
    return (d_ms_per_deg * np.asarray(amplitude_deg, dtype=np.float64) + d0_ms) * 1e-3


def peak_velocity_deg_s(amplitude_deg: ArrayLike, duration_s: ArrayLike) -> NDArray[np.float64]:
    """Peak velocity (deg/s) of the quintic profile: ``1.875 theta / dt``."""
    return (PEAK_VELOCITY_FACTOR * np.asarray(amplitude_deg, np.float64)
            / np.asarray(duration_s, np.float64))


# --- human-like saccades (issue 10) ---------------------------------------------

def skew_shape(amplitude_deg: float, peak_time_large: float, skew_scale_deg: float,
               shape: float, shift: float = 0.0) -> tuple[float, float]:
    """Beta parameters ``(a, b)`` of the skewed velocity profile of one saccade.

    The velocity is the Beta(a, b) density on [0, 1] (so the position is the
    regularised incomplete beta function), with ``a + b = shape`` and its mode,
    the time of peak velocity as a fraction of the duration, moving from 0.5
    for tiny saccades to ``peak_time_large`` as ``1 - exp(-A / skew_scale_deg)``.
    Beta(3, 3) is the quintic's velocity ``30 u^2 (1 - u)^2``.  ``shift`` moves
    the time of peak of this saccade (kept inside [0.1, 0.9]).
    """
    m = 0.5 - (0.5 - peak_time_large) * (1.0 - np.exp(-amplitude_deg / skew_scale_deg))
    m = min(max(m + shift, 0.1), 0.9)
    a = 1.0 + m * (shape - 2.0)
    return float(a), float(shape - a)


def beta_peak_factor(a: float, b: float) -> float:
    """Peak of the Beta(a, b) density: peak velocity = factor * amplitude / duration."""
    from scipy.special import betaln
    m = (a - 1.0) / (a + b - 2.0)
    return float(np.exp((a - 1) * np.log(m) + (b - 1) * np.log1p(-m) - betaln(a, b)))


def beta_profile(u: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]
                 ) -> NDArray[np.float64]:
    """Position profile of the skewed saccade: ``I_u(a, b)``, ``u`` clipped to [0, 1]."""
    from scipy.special import betainc
    i: NDArray[np.float64] = betainc(a, b, np.clip(u, 0.0, 1.0))
    return i


def saturating_duration_s(amplitude_deg: float, vmax_deg_s: float, c_deg: float,
                          peak_factor: float) -> float:
    """Duration (s) for a peak velocity ``Vmax (1 - exp(-A / c))`` with a profile's peak factor."""
    v = vmax_deg_s * -np.expm1(-amplitude_deg / c_deg)
    return float(peak_factor * amplitude_deg / v)


def pso_response(tau_s: NDArray[np.float64], freq_hz: float | NDArray[np.float64],
                 zeta: float | NDArray[np.float64], length_s: float | NDArray[np.float64],
                 tail_s: float | NDArray[np.float64] = 0.0) -> NDArray[np.float64]:
    """The PSO's share of its overshoot left at ``tau_s`` after the saccade ended.

    A damped oscillator released at rest from the overshoot,
    ``e^(-zeta w t) (cos(w_d t) + zeta w / w_d sin(w_d t))``, faded out over the
    PSO's length by ``1 - H(t / length)`` so that it meets the fixation with no
    jump in position or velocity (1 at ``tau = 0`` with zero velocity, 0 at the end).
    With a ``tail_s``, the oscillation runs on unfaded through the PSO and is faded
    out over the ``tail_s`` after it instead (``1 - H((t - length) / tail)``).
    """
    w = 2.0 * np.pi * np.asarray(freq_hz)
    zeta = np.asarray(zeta)
    wd = w * np.sqrt(np.maximum(1.0 - zeta * zeta, 1e-6))
    osc = np.exp(-zeta * w * tau_s) * (np.cos(wd * tau_s) + zeta * w / wd * np.sin(wd * tau_s))
    tail = np.asarray(tail_s)
    if np.all(tail <= 0):
        return osc * (1.0 - quintic(tau_s / length_s))
    fade = np.where(tail > 0, 1.0 - quintic((tau_s - length_s) / np.where(tail > 0, tail, 1.0)),
                    1.0 - quintic(tau_s / length_s))
    return osc * fade
