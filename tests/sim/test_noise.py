"""The 1/f^alpha filter P(alpha, f0): slope, unity gain at f0, stationarity."""

import math

import numpy as np
import pytest
import scipy.signal as ss
from hypothesis import given, settings
from hypothesis import strategies as st

from _util import filtered_noise_var_and_se

from eyeviewer.sim.noise import NoiseProcess, tilt_filter_sos
from eyeviewer.sim.params import jitter_band_hz

FS = 1000.0


def _sos(alpha, f0, fs=FS):
    lo, hi = jitter_band_hz(f0, fs, None, None)
    return tilt_filter_sos(alpha, f0, fs, lo, hi), lo, hi


@settings(max_examples=60, deadline=None)
@given(st.floats(0.05, 2.0), st.floats(0.05, 4.0))
def test_unity_gain_at_f0(alpha, f0):
    """The design's normalisation holds over the parameter space (a regression
    check of the design; test_measured_gain_at_f0_is_one checks the filter as run)."""
    sos, _, _ = _sos(alpha, f0)
    _, h = ss.sosfreqz(sos, worN=[f0], fs=FS)
    assert abs(h[0]) == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("alpha,f0", [(0.6, 0.85), (1.6, 0.85), (1.6, 0.35), (2.0, 0.85)])
def test_response_slope_in_band(alpha, f0):
    """The designed |H|^2 follows f^-alpha over the band (fit on a log grid)."""
    sos, lo, hi = _sos(alpha, f0)
    f = np.geomspace(lo, hi, 400)
    _, h = ss.sosfreqz(sos, worN=f, fs=FS)
    slope = np.polyfit(np.log10(f), np.log10(np.abs(h) ** 2), 1)[0]
    assert abs(slope + alpha) < 0.1


def _welch_slope(y, fs, f_lo, f_hi, nperseg):
    f, pxx = ss.welch(y, fs=fs, nperseg=nperseg)
    k = (f >= f_lo) & (f <= f_hi)
    # log-spaced bins of equal weight, so that the fit is not dominated by high f
    edges = np.geomspace(f_lo, f_hi, 25)
    lf, lp, w = [], [], []
    for a, b in zip(edges[:-1], edges[1:]):
        m = k & (f >= a) & (f < b)
        if m.sum() >= 1:
            lf.append(np.log10(f[m]).mean())
            lp.append(np.log10(pxx[m].mean()))
            w.append(m.sum())
    lf, lp = np.array(lf), np.array(lp)
    slope, icpt = np.polyfit(lf, lp, 1)
    return slope, lf, lp, np.array(w)


@pytest.mark.parametrize("alpha", [0.0, 0.6, 1.6])
def test_generated_noise_psd_slope(alpha):
    """Welch PSD of 2000 s of generated jitter: log-log slope within 0.1 of -alpha.

    Fit band [0.1, 30] Hz (inside [f_lo, f_hi] = [0.0085, 85] Hz, away from the
    edges).  With nperseg = 2^15 (32.8 s) there are ~120 half-overlapping
    segments; a Welch bin then has relative SD ~ 1/sqrt(120 * 0.9) ~ 0.1, and
    each log bin of the fit averages >= 3 of them; the slope's standard error
    computed from the fit residuals is asserted to be < 0.02, so the 0.1 bound
    tests the filter, not the estimator's noise.
    """
    f0 = 0.85
    sos, _, _ = _sos(alpha, f0) if alpha > 0 else (None, 0, 0)
    proc = NoiseProcess(sos, FS, np.random.default_rng(11))
    y = proc.grid(int(2000 * FS))
    slope, lf, lp, _ = _welch_slope(y, FS, 0.1, 30.0, 2 ** 15)
    resid = lp - np.polyval(np.polyfit(lf, lp, 1), lf)
    se = math.sqrt(resid.var(ddof=2) / ((lf - lf.mean()) ** 2).sum())
    assert se < 0.02
    assert abs(slope + alpha) < 0.1


@pytest.mark.parametrize("alpha", [0.6, 1.6])
def test_measured_gain_at_f0_is_one(alpha):
    """Transfer function estimated from the process's own input and output.

    H = Pxy / Pxx from the white input and the filtered output of the process;
    for a noiseless linear system the coherence is 1, so the estimate's error is
    the Welch window's leakage only; |H(f0)| must be 1 within 1 %.
    """
    f0 = 0.85
    sos, _, _ = _sos(alpha, f0)
    proc = NoiseProcess(sos, FS, np.random.default_rng(3))
    y = proc.grid(int(1200 * FS))
    w = proc.white(0, y.size)
    nper = 2 ** 17   # 131 s: f0 = 0.85 Hz is ~111 bins from DC
    f, pxy = ss.csd(w, y, fs=FS, nperseg=nper)
    _, pxx = ss.welch(w, fs=FS, nperseg=nper)
    k = int(np.argmin(np.abs(f - f0)))
    fk = f[k]
    _, h_design = ss.sosfreqz(sos, worN=[fk], fs=FS)
    gain = abs(pxy[k] / pxx[k])
    assert gain == pytest.approx(abs(h_design[0]), rel=0.01)
    assert abs(h_design[0]) == pytest.approx(1.0, rel=0.01)  # bin is next to f0


def test_chunking_does_not_change_values():
    sos, _, _ = _sos(0.6, 0.85)
    a = NoiseProcess(sos, FS, np.random.default_rng(9))
    b = NoiseProcess(sos, FS, np.random.default_rng(9))
    ya = a.grid(50_000)
    t = np.arange(0, 50_000 - 2, dtype=np.int64) * 1_000_000 + 123
    parts = [b.at_ns(c) for c in np.array_split(t, 97)]
    np.testing.assert_array_equal(np.concatenate(parts), a.at_ns(t))
    np.testing.assert_array_equal(b.grid(50_000), ya)


def test_jitter_is_stationary_and_bounded_over_an_hour():
    """No random-walk drift: over 1 h of 1 kHz jitter, every 6-minute block has the
    variance the filter predicts (within 5 SE of a block's sample variance), and no
    value exceeds 7 SD.  A random walk's block variances would grow with time."""
    sos, _, _ = _sos(0.6, 0.85)
    proc = NoiseProcess(sos, FS, np.random.default_rng(21))
    y = proc.grid(int(3600 * FS))
    blocks = y.reshape(10, -1)
    var, se = filtered_noise_var_and_se(sos, blocks.shape[1], FS)
    for b in blocks:
        assert abs(b.var() - var) < 5 * se
    assert np.abs(y).max() < 7 * math.sqrt(var)
    assert abs(y.mean()) < 0.1 * math.sqrt(var)


def test_set_filter_warms_up_state():
    """A filter swapped while running continues as if it had always been running.

    After the swap the new filter's state is warmed up on the last 100 s of white
    input; the slowest pole (f_lo = 0.0085 Hz) has a time constant of 18.7 s, so
    the state left out decays to e^-5.3 = 0.5 % and the output must match the
    new filter run over the whole white history to within 1 % of its SD.
    A filter restarted from rest would miss the low-frequency part entirely.
    """
    sos06, _, _ = _sos(0.6, 0.85)
    sos16, _, _ = _sos(1.6, 0.85)
    proc = NoiseProcess(sos06, FS, np.random.default_rng(4))
    proc.grid(200_000)
    proc.set_filter(sos16)
    y = proc.grid(260_000)[200_000:]
    ref = ss.sosfilt(sos16, proc.white(0, 260_000))[200_000:]
    sd = ref.std()
    assert np.abs(y - ref).max() < 0.01 * sd
    cold = ss.sosfilt(sos16, proc.white(200_000, 260_000))
    assert np.abs(cold - ref).max() > 0.1 * sd   # the check can tell the difference
