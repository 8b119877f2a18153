"""The bundled presets: they load, round-trip, are listed, and do what they say."""

from __future__ import annotations

import numpy as np
import pytest

from eyeviewer.io.presets import (bundled, dumps_preset, load_preset, parse_preset,
                                  preset_description)
from eyeviewer.sim import Params, simulate
from eyeviewer.sim.saccade import main_sequence_s, peak_velocity_deg_s
from eyeviewer.sim.sources import LookPoint, SequenceSource

NAMES = ("chapter", "animation", "eyetracker-test", "human-velocity")
HUMAN = {5.0: 213.0, 15.0: 352.0, 30.0: 455.0}          # MODEL.md section 2, deg/s
STATED_RESIDUAL = {5.0: -7.2, 15.0: 11.1, 30.0: -6.1}   # human-velocity.toml comments


def test_all_bundled_with_description():
    b = bundled()
    for name in NAMES:
        assert name in b
        d = preset_description(b[name])
        assert d and "\n" not in d and len(d) < 120


@pytest.mark.parametrize("name", NAMES)
def test_loads_and_round_trips(name, tmp_path):
    p = load_preset(name)                         # by bundled name
    assert load_preset(bundled()[name]) == p      # and by path
    assert parse_preset(dumps_preset(p)) == p
    assert parse_preset(dumps_preset(p, only_changed=True)) == p


def test_chapter_is_the_defaults():
    assert load_preset("chapter") == Params()


def test_what_each_preset_switches():
    a = load_preset("animation")
    assert a.jitter.enabled and a.blink.enabled and not a.tracker.enabled
    e = load_preset("eyetracker-test")
    assert e.tracker.enabled and e.tracker.sigma_deg > 0 and e.tracker.loss_in_blinks
    assert e.blink.enabled
    rec = simulate(20.0, seed=1, params=e)
    c = rec.to_columns()
    blink = c["label"] == "blink"
    assert blink.any() and np.isnan(c["x_coordinate"][blink]).all()
    assert np.isfinite(c["x_coordinate"][~blink]).all()
    rec = simulate(5.0, seed=1, params=a)
    c = rec.to_columns()
    assert np.array_equal(c["x_coordinate"], c["x_clean"])


def test_human_velocity_main_sequence_within_stated_residuals():
    p = load_preset("human-velocity").saccade
    for theta, v_human in HUMAN.items():
        v = float(peak_velocity_deg_s(theta, main_sequence_s(theta, p.d_ms_per_deg, p.d0_ms)))
        assert v - v_human == pytest.approx(STATED_RESIDUAL[theta], abs=0.05)
        assert abs(v - v_human) <= 12.0
    # the chapter's defaults are far off (MODEL.md: about 293 / 521 / 647 deg/s)
    q = Params().saccade
    assert peak_velocity_deg_s(30.0, main_sequence_s(30.0, q.d_ms_per_deg, q.d0_ms)) > 640


def test_human_velocity_simulated_saccades_peak_as_stated():
    """Simulate 5, 15 and 30 deg saccades (no jitter, no noise, no targeting error,
    10 kHz sampling) and measure the peak speed of the eye signal."""
    params = load_preset("human-velocity").replace(**{
        "jitter.enabled": False, "tracker.enabled": False, "blink.enabled": False,
        "saccade.stochastic": False, "sampling.rate_hz": 10000.0,
        "sampling.period_sd_ms": 0.0})
    pts = [LookPoint(-10.0, 0.0, 0.2), LookPoint(-5.0, 0.0, 0.2), LookPoint(10.0, 0.0, 0.2),
           LookPoint(-20.0, 0.0, 0.2)]      # amplitudes 5, 15, 30 deg (along x)
    rec = simulate(1.0, seed=0, params=params, source=SequenceSource(pts))
    t = rec.t_s
    x = rec.samples["x_clean"]
    v = np.abs(np.diff(x) / np.diff(t))
    sacs = [(on, on + du) for on, du, k in rec.events if k == "saccade"]
    assert len(sacs) == 3
    for (a, b), theta in zip(sacs, (5.0, 15.0, 30.0)):
        sel = (t[1:] > a) & (t[1:] <= b)
        peak = float(v[sel].max())
        assert abs(peak - HUMAN[theta]) <= 12.0 + 1.0, (theta, peak)
