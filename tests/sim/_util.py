"""Shared helpers of the simulation tests."""

import math

import numpy as np
import scipy.signal as ss

from eyeviewer.sim import Params


def quiet(**changes) -> Params:
    """Params with jitter, tracker noise, blinks, pupil unrest and saccade noise off."""
    base = {"jitter.enabled": False, "tracker.enabled": False, "blink.enabled": False,
            "pupil.unrest": False, "saccade.stochastic": False}
    base.update(changes)
    return Params().replace(**base)


def filtered_noise_var_and_se(sos, n, fs):
    """Variance of unit white noise filtered by ``sos`` at rate ``fs``, and the SE of
    a sample variance of ``n`` consecutive values.

    Var = mean |H|^2 over [0, fs/2]; for a Gaussian process
    Var(s^2) ~ (2 / n) sum_tau gamma(tau)^2 = (2 / n) mean |H|^4 (Parseval).
    The effective sample size of a 1/f process is small, hence the second term.
    """
    f = np.linspace(0, fs / 2, 2 ** 21)
    _, h = ss.sosfreqz(sos, worN=f, fs=fs)
    p = np.abs(h) ** 2
    return p.mean(), math.sqrt(2.0 / n * (p ** 2).mean())
