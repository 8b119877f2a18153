"""Sampling clock, fixation and blink durations, tracker noise, labels and events."""

import math

import numpy as np
import pytest
from _util import filtered_noise_var_and_se, quiet
from scipy.stats import norm, truncnorm

from eyeviewer.sim import LookPoint, Params, Simulator, simulate
from eyeviewer.sim.distributions import truncated_normal
from eyeviewer.sim.sources import SequenceSource


def _still(duration_s, params, seed=0):
    """A single held fixation at (0, 0) for the whole run."""
    return simulate(duration_s, params=params, seed=seed,
                    source=SequenceSource([LookPoint(0.0, 0.0)]))


@pytest.mark.parametrize("rate", [60.0, 250.0, 500.0])
def test_sampling_periods_mean_and_sd(rate):
    """Periods N(1000/F, 0.5) ms; clipping at h = 0.1 ms is negligible at these rates."""
    rec = _still(600.0 if rate > 100 else 3000.0, quiet(**{"sampling.rate_hz": rate}))
    t = rec.samples["t_ns"]
    assert np.all(np.diff(t) > 0)
    per_ms = np.diff(t) * 1e-6
    n = per_ms.size
    assert abs(per_ms.mean() - 1000.0 / rate) < 5 * 0.5 / math.sqrt(n)
    assert abs(per_ms.std(ddof=1) - 0.5) < 5 * 0.5 / math.sqrt(2 * (n - 1))


def test_sampling_periods_at_1khz_follow_the_clipped_normal():
    """At 1 kHz, 2.3 % of N(1, 0.5) ms periods fall below zero and are clipped to
    1 ns; the moments are those of max(X, 1 ns), computed analytically."""
    rec = _still(600.0, quiet())
    per = np.diff(rec.samples["t_ns"]) * 1e-6
    mu, sd, m = 1.0, 0.5, 1e-6
    a = (m - mu) / sd
    mean = m * norm.cdf(a) + mu * (1 - norm.cdf(a)) + sd * norm.pdf(a)
    ex2 = (m * m * norm.cdf(a) + (mu * mu + sd * sd) * (1 - norm.cdf(a))
           + sd * (mu + m) * norm.pdf(a))
    sd_c = math.sqrt(ex2 - mean ** 2)
    n = per.size
    assert per.min() >= m - 1e-12
    assert abs(per.mean() - mean) < 5 * sd_c / math.sqrt(n)
    assert abs(per.std() - sd_c) < 5 * sd_c / math.sqrt(2 * n)
    assert abs(mean - 1.0) > 5 * sd_c / math.sqrt(n)   # the clipping is visible at this n


def test_timestamps_are_exact_integers_of_ns_for_a_day():
    p = quiet(**{"sampling.rate_hz": 1.0})
    rec = _still(24 * 3600.0, p)
    t = rec.samples["t_ns"]
    assert t.dtype == np.int64 and np.all(np.diff(t) > 0)
    ts = rec.to_columns()["timestamp"]
    np.testing.assert_array_equal(np.rint(ts * 1e9).astype(np.int64), t)


def test_truncated_normal_moments():
    rng = np.random.default_rng(0)
    mean, sd, lo, hi = 1.081, 2.9016, 0.1, 10.0
    x = np.array([truncated_normal(rng, mean, sd, lo, hi) for _ in range(40000)])
    a, b = (lo - mean) / sd, (hi - mean) / sd
    m, v, _, kurt = truncnorm.stats(a, b, loc=mean, scale=sd, moments="mvsk")
    assert x.min() >= lo and x.max() <= hi
    assert abs(x.mean() - m) < 5 * math.sqrt(v / x.size)
    # Var(s^2) = (mu4 - sigma^4) / n with mu4 = (excess kurtosis + 3) sigma^4
    assert abs(x.var() - v) < 5 * math.sqrt((kurt + 2) / x.size) * v


def test_fixation_durations_in_a_long_run():
    p = quiet(**{"sampling.rate_hz": 50.0})
    rec = simulate(3600.0, params=p, seed=2)
    fix = np.array([d for _, d, k in rec.events if k == "fixation"][:-1])  # last is cut
    assert fix.min() >= 0.1 - 1e-12 and fix.max() <= 10.0 + 1e-4
    m = truncnorm.mean((0.1 - 1.081) / 2.9016, (10 - 1.081) / 2.9016, loc=1.081, scale=2.9016)
    s = truncnorm.std((0.1 - 1.081) / 2.9016, (10 - 1.081) / 2.9016, loc=1.081, scale=2.9016)
    # durations are rounded up to the h = 0.1 ms grid: a bias < 0.1 ms
    assert abs(fix.mean() - m) < 5 * s / math.sqrt(fix.size) + 1e-4


def test_blinks_durations_rate_and_lid():
    p = Params().replace(**{"jitter.enabled": False, "tracker.enabled": False,
                            "sampling.rate_hz": 200.0})
    rec = simulate(3600.0, params=p, seed=8)
    blinks = [(o, d) for o, d, k in rec.events if k == "blink"]
    dur = np.array([d for _, d in blinks])
    n = dur.size
    # rate 17/min over 60 min: inter-onset intervals ~ duration + exponential, so the
    # count is close to Poisson(1020); 5 SD = 160
    assert abs(n - 1020) < 5 * math.sqrt(1020)
    assert dur.min() >= 0.040 - 1e-9 and dur.max() <= 0.600 + 1e-4
    a, b = (40 - 120) / 70, (600 - 120) / 70
    m = truncnorm.mean(a, b, loc=120, scale=70) * 1e-3
    s = truncnorm.std(a, b, loc=120, scale=70) * 1e-3
    assert abs(dur.mean() - m) < 5 * s / math.sqrt(n) + 1e-4
    c = rec.to_columns()
    lid = c["lid_openness"]
    assert lid.min() >= 0.0 and lid.max() <= 1.0
    inb = c["label"] == "blink"
    assert np.all(lid[~inb] == 1.0)
    assert lid[inb].min() < 0.05          # lids shut in blinks
    assert np.all(np.isnan(c["x_coordinate"][inb])) and np.all(np.isnan(c["pupil_size"][inb]))
    assert np.all(np.isfinite(c["x_clean"]))
    assert np.all(np.isfinite(c["x_coordinate"][~inb]))


def test_closing_is_faster_than_opening():
    p = quiet(**{"blink.enabled": True, "blink.rate_per_min": 30.0,
                 "sampling.rate_hz": 5000.0, "sampling.period_sd_ms": 0.0})
    sim = Simulator(p, seed=3, source=SequenceSource([LookPoint(0, 0)]))
    sim.advance(20.0)
    b = sim.blinks
    closing = (b["tc"] - b["t0"]) / (b["t1"] - b["t0"])
    np.testing.assert_allclose(closing, 0.4, atol=0.01)   # h-grid rounding of ~100 ms
    c = sim.pop_samples().to_columns()
    t, lid = c["timestamp"], c["lid_openness"]
    k = (t >= b["t0"][0] / 1e9) & (t < b["t1"][0] / 1e9)
    tb, lb = t[k], lid[k]
    kmin = int(np.argmin(lb))
    assert lb[kmin] < 0.01
    assert (tb[kmin] - tb[0]) < (tb[-1] - tb[kmin])    # reaches shut in 40 %, opens in 60 %


def test_tracker_noise_is_white():
    """RMS sample-to-sample / STD = sqrt(2) for white noise (MODEL.md section 8).

    Jitter off, one held fixation: the tracked signal is the tracker noise alone.
    n = 200k; the ratio's relative SE is about 1/sqrt(n) (0.2 %)."""
    p = quiet(**{"tracker.enabled": True})
    rec = _still(200.0, p)
    x = rec.to_columns()["x_coordinate"]
    r = np.sqrt(np.mean(np.diff(x) ** 2)) / x.std()
    assert r == pytest.approx(math.sqrt(2), rel=5 / math.sqrt(x.size))
    assert x.std() == pytest.approx(0.05, rel=5 / math.sqrt(2 * x.size))


def test_clean_signal_is_kept_beside_tracked():
    rec = simulate(20.0, seed=4)
    c = rec.to_columns()
    ok = np.isfinite(c["x_coordinate"])
    d = c["x_coordinate"][ok] - c["x_clean"][ok]
    assert d.std() == pytest.approx(0.05, rel=0.05)


def test_labels_and_events_agree():
    rec = simulate(120.0, seed=6)
    c = rec.to_columns()
    t = c["timestamp"]
    onsets = np.array([e[0] for e in rec.events])
    kinds = np.array([e[2] for e in rec.events])
    k = np.searchsorted(onsets, t + 1e-12, side="right") - 1
    np.testing.assert_array_equal(kinds[k], c["label"])
    ends = onsets + np.array([e[1] for e in rec.events])
    np.testing.assert_allclose(ends[:-1], onsets[1:], atol=1e-9)   # contiguous, no overlap
    assert set(kinds) == {"fixation", "saccade", "blink"}


def test_pupil_unrest_in_physiological_range():
    p = Params().replace(**{"pupil.amplitude": 2.0})
    p = p.replace(**{"blink.enabled": False})
    rec = simulate(300.0, params=p, seed=1, rate_hz=100.0)
    d = rec.to_columns()["pupil_size"]
    assert d.min() >= 2.0 and d.max() <= 8.0
    assert d.std() > 0.1
    assert np.all(simulate(5.0, params=p.replace(**{"pupil.unrest": False}),
                           rate_hz=100).to_columns()["pupil_size"] == 4.0)


def test_sampling_sd_too_large_for_the_rate_is_refused():
    from eyeviewer.sim import ParamError
    with pytest.raises(ParamError, match="sampling.period_sd_ms = 0.5 is too large"):
        Params().replace(**{"sampling.rate_hz": 2000.0})
    Params().replace(**{"sampling.rate_hz": 2000.0, "sampling.period_sd_ms": 0.05})


def test_jitter_variance_does_not_depend_on_sampling_phase():
    """The noise is held between its 1 kHz grid points: samples on the grid
    (period SD 0) and samples at jittered times see the same variance.
    400 s at 250 Hz; both runs use the same jitter stream, so the difference
    between the two variances is far below the sampling error of either."""
    p0 = quiet(**{"jitter.enabled": True, "sampling.rate_hz": 250.0,
                  "sampling.period_sd_ms": 0.0})
    p1 = p0.replace(**{"sampling.period_sd_ms": 0.5})
    v0 = _still(400.0, p0, seed=3).to_columns()["x_clean"].var()
    v1 = _still(400.0, p1, seed=3).to_columns()["x_clean"].var()
    assert v1 == pytest.approx(v0, rel=0.05)


@pytest.mark.slow
def test_noise_starts_in_its_stationary_state():
    """Pupil unrest at t = 0 across 300 seeds has the stationary variance.

    Started from rest, the slowest pole (f_lo = 0.0035 Hz, time constant 45 s)
    would leave the first seconds at a fraction of it.  The reference is the
    same processes' values 300 s in; the sample variance of 300 values has a
    relative SD of sqrt(2/300) = 8 %, so 5 SD of the difference of two is 58 %."""
    p = Params().replace(**{"blink.enabled": False, "sampling.rate_hz": 10.0})
    first, late = [], []
    for seed in range(300):
        sim = Simulator(p, seed=seed, source=SequenceSource([LookPoint(0, 0)]))
        first.append(sim.state().pupil_mm)
        late.append(sim.advance(300.0).pupil_mm)
    v0, v1 = np.var(first), np.var(late)
    assert abs(v0 / v1 - 1) < 5 * math.sqrt(2 / 300) * math.sqrt(2)


def test_pupil_unrest_amplitude_matches_the_filter():
    """Pupil diameter SD = d0 * a * SD(P(1.6, 0.35)) over 2 h at 1 kHz.

    SD(P) and the SE of a sample variance of this strongly correlated process
    come from the filter response (Parseval); 5 SE.  Clipping to 2-8 mm is
    negligible at a = 0.25 (the diameter stays within 4 +- 1 mm)."""
    from eyeviewer.sim.noise import tilt_filter_sos
    from eyeviewer.sim.params import jitter_band_hz
    p = Params().replace(**{"blink.enabled": False, "jitter.enabled": False,
                            "sampling.period_sd_ms": 0.0})
    d = _still(7200.0, p, seed=4).to_columns()["pupil_size"]
    lo, hi = jitter_band_hz(0.35, 1000.0, None, None)
    var, se = filtered_noise_var_and_se(tilt_filter_sos(1.6, 0.35, 1000.0, lo, hi), d.size, 1000.0)
    expected = (4.0 * 0.25) ** 2 * var
    assert d.min() > 2.0 and d.max() < 8.0
    assert abs(d.var() - expected) < 5 * (4.0 * 0.25) ** 2 * se
    assert abs(d.var() - 0.1 * expected) > 5 * (4.0 * 0.25) ** 2 * se   # it can tell 10x
