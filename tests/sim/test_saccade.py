"""Saccades: the normalised quintic, the main sequence, landing, peak velocity."""

import math

import numpy as np
import pytest
from _util import quiet

from eyeviewer.sim import LookPoint, Simulator, simulate
from eyeviewer.sim.geometry import amplitude_deg
from eyeviewer.sim.saccade import main_sequence_s, quintic, quintic_velocity
from eyeviewer.sim.sources import SequenceSource


def test_quintic_boundary_conditions():
    assert quintic(0.0) == 0.0 and quintic(1.0) == 1.0
    u = np.linspace(0, 1, 100001)
    h = quintic(u)
    du = u[1] - u[0]
    v = np.gradient(h, du)
    a = np.gradient(v, du)
    assert abs(v[0]) < 1e-4 and abs(v[-1]) < 1e-4
    assert abs(a[1]) < 1e-2 and abs(a[-2]) < 1e-2
    assert np.all(np.diff(h) >= 0)
    k = int(np.argmax(v))
    assert u[k] == pytest.approx(0.5, abs=1e-4)
    assert v[k] == pytest.approx(1.875, rel=1e-6)
    assert quintic_velocity(0.5) == 1.875
    np.testing.assert_allclose(h, 1 - quintic(1 - u), rtol=0, atol=1e-12)  # odd symmetry about 0.5


def _one_saccade(amp, stochastic=False, rate=10000.0, **kw):
    """Fixate at 0, then saccade to (amp, 0); sample densely with an exact clock."""
    pts = [LookPoint(0.0, 0.0, 0.2), LookPoint(amp, 0.0, 1.0)]
    p = quiet(**{"sampling.rate_hz": rate, "sampling.period_sd_ms": 0.0,
                 "saccade.stochastic": stochastic}, **kw)
    return simulate(0.2 + 0.4, params=p, source=SequenceSource(pts), seed=1)


@pytest.mark.parametrize("amp", [1.0, 5.0, 15.0, 30.0])
def test_saccade_lands_on_target_with_main_sequence_duration(amp):
    rec = _one_saccade(amp)
    c = rec.to_columns()
    t, x = c["timestamp"], c["x_clean"]
    sac = rec.events[1]
    assert sac[2] == "saccade"
    dt = main_sequence_s(amp, 2.2, 21.0)
    h = 1e-4
    assert sac[0] == pytest.approx(0.2, abs=1e-12)
    # the saccade occupies ceil(dt / h) steps of the simulation clock h
    assert sac[1] == pytest.approx(math.ceil(dt / h - 1e-9) * h, abs=1e-12)
    after = t >= 0.2 + sac[1]
    np.testing.assert_allclose(x[after], amp, atol=1e-12)
    np.testing.assert_array_equal(x[t <= 0.2], 0.0)


@pytest.mark.parametrize("amp", [5.0, 15.0, 30.0])
def test_peak_velocity_at_mid_saccade(amp):
    rec = _one_saccade(amp, rate=10000.0)
    c = rec.to_columns()
    t, x = c["timestamp"], c["x_clean"]
    v = np.gradient(x, t)
    k = int(np.argmax(v))
    dt = main_sequence_s(amp, 2.2, 21.0)
    assert v[k] == pytest.approx(1.875 * amp / dt, rel=1e-3)
    assert t[k] - 0.2 == pytest.approx(dt / 2, abs=1e-4)
    # symmetric profile: v(t0 + s) == v(t0 + dt - s)
    s = np.linspace(0.0, dt, 41)
    vs = np.interp(0.2 + s, t, v)
    np.testing.assert_allclose(vs, vs[::-1], atol=1e-3 * v[k])


def test_documented_peak_velocities_of_the_chapter_model():
    # MODEL.md section 2: about 293 / 521 / 647 deg/s at 5 / 15 / 30 deg
    for amp, vp in [(5, 293), (15, 521), (30, 647)]:
        assert 1.875 * amp / main_sequence_s(amp, 2.2, 21.0) == pytest.approx(vp, abs=1.0)


def test_targeting_error_statistics():
    """Landing amplitude ~ N(theta, 0.1 theta); durations follow the landed amplitude."""
    theta = 10.0
    pts = [LookPoint(0.0, 0.0, 0.15), LookPoint(theta, 0.0, 0.15)] * 1000
    p = quiet(**{"saccade.stochastic": True, "sampling.rate_hz": 100.0})
    sim = Simulator(p, seed=5, source=SequenceSource(pts))
    sim.advance(len(pts) * 0.25)
    seg = sim.timeline
    sac = seg["kind"] == 1
    amps = amplitude_deg(seg["x0"][sac], seg["y0"][sac], seg["x1"][sac], seg["y1"][sac])
    # the start is the previous landing, so compare the landed displacement to the
    # commanded one: ratio ~ N(1, 0.1)
    commanded = amplitude_deg(seg["x0"][sac], seg["y0"][sac], seg["tx"][sac], seg["ty"][sac])
    ratio = amps / commanded
    n = ratio.size
    assert n > 1900
    se_mean = 0.1 / math.sqrt(n)
    se_sd = 0.1 / math.sqrt(2 * (n - 1))
    assert abs(ratio.mean() - 1.0) < 5 * se_mean
    assert abs(ratio.std(ddof=1) - 0.1) < 5 * se_sd
    # duration = main sequence of the landed amplitude + N(0, 0.01 ms)
    dur_ms = seg["dur"][sac] * 1e-6
    resid = dur_ms - (2.2 * amps + 21.0)
    assert abs(resid.std(ddof=1) - 0.01) < 5 * 0.01 / math.sqrt(2 * (n - 1))
