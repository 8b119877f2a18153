"""Property-based: any valid parameter set simulates to finite, well-formed output."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from eyeviewer.sim import ParamError, Params, Simulator, simulate
from eyeviewer.source_spec import make_source
from eyeviewer.sim.params import field_info

FIELDS = ["saccade.d_ms_per_deg", "saccade.d0_ms", "saccade.targeting_error",
          "fixation.mean_s", "fixation.sd_s", "jitter.alpha", "jitter.f0_hz",
          "jitter.sigma_deg", "pupil.amplitude", "pupil.d0_mm", "blink.rate_per_min",
          "blink.duration_mean_ms", "blink.duration_sd_ms", "blink.closing_fraction",
          "tracker.sigma_deg", "sampling.rate_hz", "sampling.period_sd_ms", "clock.h_s"]
FLAGS = ["jitter.enabled", "tracker.enabled", "blink.enabled", "pupil.unrest",
         "saccade.stochastic", "lid.gaze_coupling", "tracker.loss_in_blinks"]


@st.composite
def params(draw):
    changes = {}
    for name in draw(st.lists(st.sampled_from(FIELDS), max_size=8, unique=True)):
        lo, hi = field_info(name)["range"]
        if name == "sampling.rate_hz":
            hi = 2000.0
        if name == "jitter.f0_hz":
            hi = 4.0
        changes[name] = draw(st.floats(lo, hi))
    for name in draw(st.lists(st.sampled_from(FLAGS), max_size=4, unique=True)):
        changes[name] = draw(st.booleans())
    try:
        return Params().replace(**changes)
    except ParamError:
        return Params()


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(params(), st.integers(0, 2 ** 32 - 1), st.sampled_from(["random", "reading",
                                                               "calibration"]))
def test_any_valid_params_give_finite_output(p, seed, spec):
    rec = simulate(3.0, params=p, seed=seed, source=make_source(spec))
    c = rec.to_columns()
    assert len(c["timestamp"]) >= 1
    assert np.all(np.diff(c["timestamp"]) > 0)
    for k in ("x_clean", "y_clean", "x_target", "y_target", "lid_openness"):
        assert np.all(np.isfinite(c[k])), k
    lost = ~np.isfinite(c["x_coordinate"])
    assert np.all(c["label"][lost] == "blink")
    assert np.all((c["lid_openness"] >= 0) & (c["lid_openness"] <= 1))
    pupil = c["pupil_size"][np.isfinite(c["pupil_size"])]
    assert np.all((pupil >= p.pupil.min_mm) & (pupil <= p.pupil.max_mm))
    assert set(np.unique(c["label"])) <= {"fixation", "saccade", "blink"}


@settings(max_examples=25, deadline=None)
@given(params(), params())
def test_live_parameter_changes_keep_output_finite(p1, p2):
    sim = Simulator(p1, seed=1)
    sim.advance(1.0)
    if p2.clock.noise_rate_hz == p1.clock.noise_rate_hz:
        sim.set_params(p2)
    st_ = sim.advance(1.0)
    c = sim.pop_samples().to_columns()
    assert np.isfinite(st_.x_deg) and np.isfinite(st_.pupil_mm)
    assert np.all(np.isfinite(c["x_clean"]))
