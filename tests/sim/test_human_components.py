"""The human-like components (issue 10), each against its own parameters.

Tolerances are from the sample sizes: a mean of n draws is checked to a few of
its standard errors, a rate of n events to a few sqrt(n).
"""

import math

import numpy as np
import pytest
from _util import quiet

from eyeviewer.sim import LookPoint, ParamError, Params, Simulator, simulate
from eyeviewer.sim.distributions import duration_draw
from eyeviewer.sim.geometry import amplitude_deg
from eyeviewer.sim.saccade import beta_peak_factor, skew_shape
from eyeviewer.sim.sources import FreeViewSource, SequenceSource
from eyeviewer.sim.timeline import CORRECTIVE, MICRO, PRIMARY, PSO, SAC

DENSE = {"sampling.rate_hz": 10000.0, "sampling.period_sd_ms": 0.0}


def _jumps(amp, n, dwell=0.4):
    return SequenceSource([LookPoint(0.0, 0.0, dwell), LookPoint(amp, 0.0, dwell)] * n)


def _clean_saccades(rec):
    """(amplitude, duration s, peak speed, time of peak / duration) per saccade run."""
    c = rec.to_columns()
    t, x, lab = c["timestamp"], c["x_clean"], c["label"]
    v = np.abs(np.gradient(x, t))
    out = []
    sac = lab == "saccade"
    edges = np.flatnonzero(np.diff(sac.astype(int)))
    for a, b in zip(edges[::2] + 1, edges[1::2] + 1):
        k = a + int(np.argmax(v[a:b]))
        out.append((abs(x[b] - x[a - 1]), t[b] - t[a - 1], v[k],
                    (t[k] - t[a - 1]) / (t[b] - t[a - 1])))
    return np.array(out)


def test_new_components_are_off_by_default_and_leave_the_chapter_bit_identical():
    """Defaults are the chapter; switching a new part on leaves the other streams as they were."""
    p = Params()
    for g in ("pso", "drift", "tremor", "microsaccade", "corrective", "freeview"):
        assert getattr(p, g).enabled is False
    assert (p.saccade.profile, p.saccade.main_sequence, p.fixation.family, p.tracker.noise,
            p.sampling.clock) == ("quintic", "linear", "truncnormal", "white", "chapter")
    base = Simulator(Params(), seed=4)
    base.advance(120)
    a = base.pop_samples()
    on = Simulator(Params().replace(**{"tremor.enabled": True}), seed=4)
    on.advance(120)
    b = on.pop_samples()
    np.testing.assert_array_equal(a["t_ns"], b["t_ns"])      # sampling stream untouched
    np.testing.assert_array_equal(a["label"], b["label"])    # timeline and blinks untouched
    np.testing.assert_array_equal(a["pupil_tracked"], b["pupil_tracked"])
    assert not np.array_equal(a["x_clean"], b["x_clean"])   # and tremor did something


@pytest.mark.parametrize("amp", [2.0, 10.0, 25.0])
def test_skewed_profile_peaks_where_its_beta_law_says_and_lands(amp):
    p = quiet(**DENSE, **{"saccade.profile": "skewed", "saccade.peak_time_large": 0.3})
    rec = simulate(0.9, params=p, source=_jumps(amp, 1), seed=1)
    (a_, dur, vpk, tpk), = _clean_saccades(rec)
    pa, pb = skew_shape(amp, 0.3, p.saccade.skew_scale_deg, p.saccade.profile_shape)
    step = 1e-4 / dur              # one sample, as a share of the duration
    assert tpk == pytest.approx((pa - 1) / (pa + pb - 2), abs=2 * step)
    assert a_ == pytest.approx(amp, rel=1e-9)                  # lands exactly
    assert vpk == pytest.approx(beta_peak_factor(pa, pb) * amp / dur, rel=0.01)
    assert tpk < 0.5                                             # fast rise, slow fall


def test_skew_grows_with_amplitude():
    m = [(lambda ab: (ab[0] - 1) / (sum(ab) - 2))(skew_shape(a, 0.38, 5.0, 6.0))
         for a in (0.1, 1, 5, 20, 60)]
    assert m[0] == pytest.approx(0.5, abs=0.01) and m[-1] == pytest.approx(0.38, abs=1e-4)
    assert all(np.diff(m) < 0)


@pytest.mark.parametrize("amp", [1.0, 8.0, 30.0])
def test_saturating_main_sequence_peak_velocity(amp):
    p = quiet(**DENSE, **{"saccade.main_sequence": "saturating", "saccade.vmax_deg_s": 550.0,
                          "saccade.c_deg": 9.0})
    rec = simulate(0.9, params=p, source=_jumps(amp, 1), seed=1)
    (_, dur, vpk, _), = _clean_saccades(rec)
    assert vpk == pytest.approx(550.0 * (1 - math.exp(-amp / 9.0)), rel=0.01)


def test_pso_follows_saccades_at_its_probability_with_its_overshoot_law():
    p = quiet(**{"pso.enabled": True, "pso.probability": 0.7, "pso.overshoot_deg": 0.2,
                 "pso.overshoot_exponent": 0.3, "pso.overshoot_sd": 0.3})
    n = 600
    sim = Simulator(p, seed=2, source=_jumps(8.0, n // 2))
    sim.advance(n * 0.4 + 0.5)
    seg = sim.timeline
    sac = np.flatnonzero(seg["kind"] == SAC)
    sac = sac[sac + 1 < seg.n]
    followed = seg["kind"][sac + 1] == PSO
    k = followed.size
    assert abs(followed.mean() - 0.7) < 4 * math.sqrt(0.7 * 0.3 / k)
    i = sac[followed]
    ov = np.hypot(seg["x1"][i] - seg["x1"][i + 1], seg["y1"][i] - seg["y1"][i + 1])
    med = 0.2 * 8.0 ** 0.3
    # median of a lognormal: SE of log-median ~ 1.25 sd / sqrt(n)
    assert abs(math.log(np.median(ov)) - math.log(med)) < 4 * 1.25 * 0.3 / math.sqrt(ov.size)
    # the PSO ends on the landing point and the saccade starts from the last one
    np.testing.assert_allclose(seg["x0"][i + 1], seg["x1"][i])


def test_pso_is_continuous_labelled_and_events_agree():
    p = quiet(**DENSE, **{"pso.enabled": True, "pso.probability": 1.0})
    rec = simulate(2.0, params=p, source=_jumps(10.0, 3), seed=3)
    c = rec.to_columns()
    x, lab = c["x_clean"], c["label"]
    assert (lab == "pso").any()
    pso = (lab == "pso").astype(int)
    starts = np.flatnonzero(np.diff(pso) == 1)
    ends = np.flatnonzero(np.diff(pso) == -1)
    # both ends of a PSO are at rest (velocity 0): steps there are tiny, no jump
    for k in np.r_[starts, ends]:
        assert abs(x[k + 1] - x[k]) < 2e-3, k
    ev = [e for e in rec.events if e[2] == "pso"]
    assert len(ev) == sum(e[2] == "saccade" for e in rec.events) >= 4    # probability 1
    n_lab = int((lab == "pso").sum())
    assert n_lab == pytest.approx(sum(d for _, d, _ in ev) * 1e4, abs=len(ev))
    on = np.array([e[0] for e in rec.events])
    end = np.array([e[0] + e[1] for e in rec.events])
    assert np.all(on[1:] >= end[:-1] - 1e-12)                     # events never overlap


def test_drift_diffusion_constant_from_the_mean_squared_displacement():
    D, tau = 0.04, 2.0
    p = quiet(**{"drift.enabled": True, "drift.diffusion_deg2_s": D, "drift.tau_s": tau})
    rec = simulate(400.0, params=p, source=SequenceSource([LookPoint(0, 0, 1000.0)]), seed=5)
    x = rec.to_columns()["x_clean"]
    lag = 50                                                     # 50 ms at 1 kHz
    d = x[lag::lag] - x[:-lag:lag]                              # independent-ish increments
    expect = 2 * D * tau * (1 - math.exp(-0.05 / tau))
    se = expect * math.sqrt(2.0 / d.size)                       # SE of a variance
    assert abs(np.mean(d ** 2) - expect) < 4 * se


def _ar1_lag_se(phi, k, n):
    """Bartlett's SE of the lag-k autocorrelation of an AR(1) series (coefficient phi, n values)."""
    var = ((1 + phi ** 2) * (1 - phi ** (2 * k)) / (1 - phi ** 2) - 2 * k * phi ** (2 * k)) / n
    return math.sqrt(var)


def test_persistent_drift_velocity_rms_and_correlation_time():
    """The persistent drift's velocity (the walk off, no relaxation to speak of) has the
    set RMS per axis and the autocorrelation exp(-lag / tau_v) of an OU process."""
    sv, tv = 0.5, 0.2
    p = quiet(**{"drift.enabled": True, "drift.diffusion_deg2_s": 0.0, "drift.tau_s": 100.0,
                 "drift.velocity_rms_deg_s": sv, "drift.velocity_tau_s": tv,
                 "sampling.clock": "grid", "sampling.jitter_ms": 0.0})
    T, fs = 400.0, 1000.0
    rec = simulate(T, params=p, source=SequenceSource([LookPoint(0, 0, 10 * T)]), seed=8)
    c = rec.to_columns()
    v = np.diff(c["x_clean"]) * fs
    n_eff = T / (2 * tv)                       # independent stretches of the velocity
    assert abs(np.mean(v ** 2) / sv ** 2 - 1) < 4 * math.sqrt(2 / n_eff)
    k = int(0.1 * fs)
    r = np.corrcoef(v[:-k], v[k:])[0, 1]
    phi = math.exp(-1 / (tv * fs))
    assert abs(r - math.exp(-0.1 / tv)) < 4 * _ar1_lag_se(phi, k, v.size)


def test_session_noise_level_varies_between_seeds_not_within():
    """tracker.session_level_sd: each seed's noise SD is sigma exp(sd z), z ~ N(0, 1) once
    per run: the log SD across 40 seeds is sd (to 4 of its SEs), and a run keeps one level."""
    sd, sigma = 0.5, 0.05
    p = quiet(**{"tracker.enabled": True, "tracker.sigma_deg": sigma,
                 "tracker.session_level_sd": sd})
    logs, halves = [], []
    for seed in range(40):
        c = simulate(2.0, params=p, seed=seed).to_columns()
        e = (c["x_coordinate"] - c["x_clean"])[np.isfinite(c["x_coordinate"])]
        logs.append(math.log(np.std(e)))
        halves.append(math.log(np.std(e[: e.size // 2]) / np.std(e[e.size // 2:])))
    assert abs(np.std(logs, ddof=1) - sd) < 4 * sd / math.sqrt(2 * 39)
    assert abs(np.median(logs) - math.log(sigma)) < 4 * 1.25 * sd / math.sqrt(40)
    # within a run: halves differ only by sampling (about 1 / sqrt(n / 2) each)
    assert np.std(halves) < 0.1


def test_microsaccade_rate_amplitude_and_main_sequence():
    rate, med = 1.5, 0.3
    p = quiet(**{"microsaccade.enabled": True, "microsaccade.rate_hz": rate,
                 "microsaccade.min_interval_s": 0.1, "microsaccade.amplitude_median_deg": med,
                 "microsaccade.amplitude_sd": 0.4})
    T = 600.0
    sim = Simulator(p, seed=6, source=SequenceSource([LookPoint(0, 0, 10 * T)]))
    sim.advance(T)
    seg = sim.timeline
    micro = (seg["kind"] == SAC) & (seg["sub"] == MICRO)
    n = int(micro.sum())
    # intervals: t_sac + 0.1 s + Exp, with the saccade's own duration added on top
    mean_iv = 1.0 / rate + np.mean(seg["dur"][micro]) / 1e9
    assert abs(n - T / mean_iv) < 4 * math.sqrt(T / mean_iv)
    amp = amplitude_deg(seg["x0"][micro], seg["y0"][micro], seg["x1"][micro], seg["y1"][micro])
    assert abs(math.log(np.median(amp) / med)) < 4 * 1.25 * 0.4 / math.sqrt(n)
    dur_ms = seg["dur"][micro] / 1e6
    np.testing.assert_allclose(dur_ms, 2.2 * amp + 21.0, rtol=1e-9)


def test_microsaccades_aim_back_at_the_look_point():
    p = quiet(**{"microsaccade.enabled": True, "microsaccade.aim": 4.0, "drift.enabled": True,
                 "drift.diffusion_deg2_s": 0.2})
    sim = Simulator(p, seed=7, source=SequenceSource([LookPoint(0, 0, 1e4)]))
    sim.advance(300)
    seg = sim.timeline
    m = (seg["kind"] == SAC) & (seg["sub"] == MICRO)
    back = np.arctan2(-seg["y0"][m], -seg["x0"][m])
    way = np.arctan2(seg["y1"][m] - seg["y0"][m], seg["x1"][m] - seg["x0"][m])
    # mean resultant length of the angle error of von Mises(kappa 4): I1(4)/I0(4) = 0.86
    r = abs(np.mean(np.exp(1j * (way - back))))
    assert r == pytest.approx(0.8635, abs=4 * math.sqrt(0.5 / m.sum()))


def test_undershoot_and_corrective_saccades():
    p = quiet(**{"corrective.enabled": True, "corrective.gain_mean": 0.9,
                 "corrective.gain_sd": 0.03, "corrective.probability": 1.0,
                 "corrective.min_error_deg": 0.0})
    n = 400
    sim = Simulator(p, seed=8, source=_jumps(10.0, n // 2, dwell=0.6))
    sim.advance(n * 0.6 + 1)
    seg = sim.timeline
    prim = np.flatnonzero((seg["kind"] == SAC) & (seg["sub"] == PRIMARY))[1:-1]
    amp = np.abs(seg["x1"][prim] - seg["x0"][prim])
    assert abs(np.mean(amp) / 10.0 - 0.9) < 4 * 0.03 / math.sqrt(prim.size)
    corr = (seg["kind"] == SAC) & (seg["sub"] == CORRECTIVE)
    assert abs(int(corr.sum()) - prim.size) <= 2
    assert np.all(np.isin(np.round(seg["x1"][corr], 9), [0.0, 10.0]))   # lands on target


@pytest.mark.parametrize("family", ["gamma", "lognormal", "exgauss"])
def test_fixation_duration_families_have_their_moments(family):
    rng = np.random.default_rng(1)
    n = 20000
    # mean 0.8 s, SD 0.25 s: under 1e-3 of the mass is below 0, so truncation at 0
    # does not move the moments measurably
    x = np.array([duration_draw(rng, family, 0.8, 0.25, 0.0, 1e3, 0.15) for _ in range(n)])
    assert abs(x.mean() - 0.8) < 4 * 0.25 / math.sqrt(n)
    assert abs(x.std() - 0.25) < 0.02
    assert (np.mean(x) - np.median(x)) > 0                       # right-skewed


def test_grid_clock_timestamps_any_rate():
    for rate in (1000.0, 7777.0, 10000.0):
        period_ns = 1e9 / rate
        p = quiet(**{"sampling.clock": "grid", "sampling.rate_hz": rate,
                     "sampling.jitter_ms": 0.3 * 1000 / rate})
        sim = Simulator(p, seed=1)
        for _ in range(120):
            sim.advance(1 / 60)
        t = sim.pop_samples()["t_ns"]
        iv = np.diff(t)
        assert iv.min() >= 0.5 * period_ns - 1
        assert np.mean(iv) == pytest.approx(period_ns, rel=1e-3)
        assert t.size == pytest.approx(2.0 * rate, abs=2)


def test_coloured_tracker_noise_has_its_rms_and_std():
    p = quiet(**{"tracker.enabled": True, "tracker.noise": "coloured",
                 "tracker.rms_s2s_deg": 0.02, "tracker.std_deg": 0.03})
    rec = simulate(200.0, params=p, seed=3, source=SequenceSource([LookPoint(0, 0, 1e3)]))
    c = rec.to_columns()
    e = c["x_coordinate"] - c["x_clean"]
    assert np.std(e) == pytest.approx(0.03, rel=0.05)
    assert np.sqrt(np.mean(np.diff(e) ** 2)) == pytest.approx(0.02, rel=0.03)


def test_data_loss_and_blink_artefact():
    p = quiet(**{"tracker.enabled": True, "tracker.sigma_deg": 0.0,
                 "tracker.dropout_rate_per_min": 30.0, "tracker.dropout_median_ms": 30.0,
                 "blink.enabled": True, "blink.artefact_down_deg": 3.0,
                 "tracker.loss_openness": 0.3})
    rec = simulate(300.0, params=p, seed=4, source=SequenceSource([LookPoint(0, 0, 1e3)]))
    c = rec.to_columns()
    lost = ~np.isfinite(c["x_coordinate"])
    blink = c["label"] == "blink"
    # dropouts: 30/min of mean 30 e^0.5 ms -> 2.5 % of the time outside blinks
    share = lost[~blink].mean()
    assert share == pytest.approx(30 / 60 * 0.030 * math.exp(0.5), rel=0.35)
    seen = blink & ~lost
    assert seen.any() and (c["lid_openness"][seen] >= 0.3).all()
    dip = c["y_clean"][seen] - c["y_coordinate"][seen]
    np.testing.assert_allclose(dip, 3.0 * (1 - c["lid_openness"][seen]), atol=1e-9)


def test_free_viewing_source_amplitudes_and_screen():
    from eyeviewer.sim.params import FreeViewParams
    fv = FreeViewParams(amplitude_median_deg=6.0, amplitude_shape=2.0, horizontal_bias=2.0,
                        extent_x_deg=30.0, extent_y_deg=20.0)
    src = FreeViewSource(fv)
    rng = np.random.default_rng(0)
    pts = [src.first(rng)] + [src.next(rng) for _ in range(5000)]
    xy = np.array([(q.x_deg, q.y_deg) for q in pts])
    d = np.diff(xy, axis=0)
    amp = np.hypot(*d.T)
    assert (np.abs(xy[:, 0]) <= 30).all() and (np.abs(xy[:, 1]) <= 20).all()
    assert np.median(amp) == pytest.approx(6.0, rel=0.1)      # redraws at edges bias it a little
    # horizontal bias: P(|angle| < 45 deg about the horizontal) of von Mises(2) is
    # 0.674 (isotropic: 0.5); screen-edge redraws move it a little
    assert np.mean(np.abs(d[:, 0]) > np.abs(d[:, 1])) == pytest.approx(0.674, abs=0.04)


def test_human_preset_streams_like_batch():
    from eyeviewer.io.presets import load_preset
    p = load_preset("human")
    a = simulate(20.0, params=p, seed=9)
    sim = Simulator(p, seed=9)
    for _ in range(20 * 60):
        sim.advance(1 / 60)
    b = sim.pop_samples()
    for k in ("t_ns", "x", "y", "x_clean", "label"):
        np.testing.assert_array_equal(a.samples[k], b[k])


@pytest.mark.parametrize("changes, needle", [
    ({"pso.enabled": True, "pso.duration_ms": 150.0}, "shorter than the shortest fixation"),
    ({"freeview.amplitude_median_deg": 30.0, "freeview.extent_x_deg": 5.0},
     "too small for a mean amplitude"),
    ({"saccade.profile": "gamma"}, "saccade.profile = 'gamma' is not allowed; allowed: quintic"),
    ({"tracker.noise": "coloured", "tracker.rms_s2s_deg": 0.1, "tracker.std_deg": 0.01},
     "cannot be reached by 1/f^alpha noise"),
    ({"microsaccade.rate_hz": 5.0, "microsaccade.min_interval_s": 0.3}, "must be below 1 /"),
    ({"sampling.clock": "grid", "sampling.jitter_ms": 2.0}, "too large for sampling.rate_hz"),
])
def test_combinations_that_cannot_work_are_refused(changes, needle):
    with pytest.raises(ParamError, match=None) as e:
        Params().replace(**changes)
    assert needle in str(e.value)


def test_pso_tail_runs_into_the_fixation_without_a_jump_and_dies_out():
    p = quiet(**DENSE, **{"pso.enabled": True, "pso.probability": 1.0, "pso.tail_ms": 30.0,
                          "pso.damping": 0.1})
    rec = simulate(0.9, params=p, source=_jumps(10.0, 1), seed=2)
    c = rec.to_columns()
    t, x, lab = c["timestamp"], c["x_clean"], c["label"]
    end = int(np.flatnonzero(lab == "pso")[-1])          # last PSO sample
    step = np.abs(np.diff(x))
    assert step[end - 3:end + 3].max() < 2e-2 * 1e-4 * 2 * np.pi * 40 * 10   # no jump at the seam
    after = (t > t[end]) & (t < t[end] + 0.02)
    assert np.ptp(x[after]) > 0.01                        # the fixation still oscillates
    late = t > t[end] + 0.031
    assert np.allclose(x[late], x[late][0], atol=1e-12)    # and is still after the tail
    assert x[late][0] == pytest.approx(10.0, abs=1e-9)    # on the landing point


def test_long_microsaccades_never_run_the_timeline_backwards():
    """Regression (review): a microsaccade plus its PSO may outlast the episode."""
    for ch in ({"microsaccade.enabled": True, "pso.enabled": True, "saccade.d0_ms": 45.0,
                "microsaccade.rate_hz": 3.0},
               {"microsaccade.enabled": True, "microsaccade.amplitude_median_deg": 2.0,
                "microsaccade.amplitude_sd": 1.0, "microsaccade.rate_hz": 5.0}):
        sim = Simulator(Params().replace(**ch), seed=1)
        sim.advance(120.0)
        seg = sim.timeline
        assert np.all(seg["t1"] > seg["t0"]) and np.all(np.diff(seg["t0"]) > 0)
        assert np.all(np.diff(sim.pop_samples()["t_ns"]) > 0)


def test_live_filter_change_applies_from_the_current_instant():
    """The noise is generated ahead in blocks; a new alpha must not wait for the next block."""
    a = Simulator(quiet(**{"jitter.enabled": True}), seed=3)
    b = Simulator(quiet(**{"jitter.enabled": True}), seed=3)
    a.advance(1.0)
    b.advance(1.0)
    b.set_params(b.params.replace(**{"jitter.alpha": 2.0}))
    xa = [a.advance(0.01).x_deg for _ in range(20)]
    xb = [b.advance(0.01).x_deg for _ in range(20)]
    assert xa[0] != xb[0]


def test_grid_clock_keeps_every_sample_across_a_live_change():
    p = quiet(**{"sampling.clock": "grid", "sampling.rate_hz": 300.0,
                 "sampling.jitter_ms": 0.1})
    sim = Simulator(p, seed=1)
    sim.advance(0.005)
    sim.set_params(p.replace(**{"sampling.period_sd_ms": 0.3}))   # unused by the grid clock
    sim.advance(0.05)
    t = sim.pop_samples()["t_ns"] / 1e9
    np.testing.assert_allclose(t, np.arange(t.size) / 300.0, atol=0.26 / 300.0)


def test_coloured_noise_can_change_colour_live():
    p = quiet(**{"tracker.enabled": True, "tracker.noise": "coloured",
                 "tracker.rms_s2s_deg": 0.028285, "tracker.std_deg": 0.02})
    sim = Simulator(p, seed=1)
    sim.advance(1.0)
    sim.set_params(p.replace(**{"tracker.rms_s2s_deg": 0.02}))   # 1 section -> 2 sections
    sim.advance(1.0)
    s = sim.pop_samples()
    assert np.isfinite(s["x"]).all()
