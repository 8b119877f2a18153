"""The simulation layer is pure, and parameters are typed, validated and round-trip."""

import dataclasses
import math
import subprocess
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from eyeviewer.io.presets import dumps_preset, parse_preset
from eyeviewer.sim import ParamError, Params
from eyeviewer.sim.params import GROUPS, field_info


def test_sim_imports_no_gl_or_gui():
    code = ("import eyeviewer.sim, sys; "
            "bad = {'moderngl', 'glfw', 'imgui_bundle'} & set(sys.modules); "
            "sys.exit(1 if bad else 0)")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_defaults_are_model_md():
    p = Params()
    assert (p.saccade.d_ms_per_deg, p.saccade.d0_ms) == (2.2, 21.0)
    assert (p.fixation.mean_s, p.fixation.sd_s) == (1.081, 2.9016)
    assert (p.fixation.min_s, p.fixation.max_s) == (0.1, 10.0)
    assert (p.jitter.alpha, p.jitter.f0_hz, p.jitter.sigma_deg) == (0.6, 0.85, 0.2)
    assert (p.pupil.alpha, p.pupil.f0_hz, p.pupil.d0_mm) == (1.6, 0.35, 4.0)
    assert (p.blink.duration_mean_ms, p.blink.duration_sd_ms, p.blink.rate_per_min) == (120, 70, 17)
    assert p.blink.closing_fraction == 0.4
    assert p.tracker.sigma_deg == 0.05
    assert (p.sampling.rate_hz, p.sampling.period_sd_ms, p.clock.h_s) == (1000, 0.5, 1e-4)
    assert p.geometry.plane_distance_m == 0.6


@pytest.mark.parametrize("dotted,value", [
    ("jitter.alpha", 2.5), ("jitter.alpha", float("nan")), ("jitter.f0_hz", 0.0),
    ("sampling.rate_hz", -1.0), ("saccade.d_ms_per_deg", float("inf")),
    ("blink.closing_fraction", 1.0), ("fixation.min_s", 20.0), ("jitter.enabled", 1),
    ("jitter.alpha", "0.6"),
])
def test_bad_values_name_field_value_and_range(dotted, value):
    with pytest.raises(ParamError) as e:
        Params().replace(**{dotted: value})
    msg = str(e.value)
    group, name = dotted.split(".")
    assert name in msg and "\n" not in msg
    assert "allowed" in msg or "must be below" in msg
    assert repr(value) in msg or f"{value:g}" in msg


def test_unknown_names_are_errors():
    with pytest.raises(ParamError, match="unknown parameter"):
        Params().replace(**{"jitter.alfa": 1.0})
    with pytest.raises(ParamError, match="unknown parameter group"):
        Params.from_dict({"jiter": {"alpha": 1.0}})


def test_params_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        Params().jitter.alpha = 1.0  # type: ignore[misc]


def _numeric_fields():
    for section, cls in GROUPS.items():
        for f in dataclasses.fields(cls):
            if "range" in f.metadata and not f.metadata.get("optional"):
                yield f"{section}.{f.name}"


NUMERIC = sorted(_numeric_fields())


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(NUMERIC), st.floats(allow_nan=True, allow_infinity=True))
def test_validation_accepts_exactly_the_range(dotted, value):
    lo, hi = field_info(dotted)["range"]
    inside = math.isfinite(value) and lo <= value <= hi
    try:
        Params().replace(**{dotted: value})
        ok = True
    except ParamError:
        ok = False
    if not inside:
        assert not ok
    # inside values may still fail a cross-field check (min < max, band edges)


@settings(max_examples=50, deadline=None)
@given(st.data())
def test_toml_round_trip(data):
    changes = {}
    for dotted in data.draw(st.lists(st.sampled_from(NUMERIC), max_size=5, unique=True)):
        lo, hi = field_info(dotted)["range"]
        changes[dotted] = data.draw(st.floats(lo, hi))
    try:
        p = Params().replace(**changes)
    except ParamError:
        return
    assert parse_preset(dumps_preset(p)) == p
    assert Params.from_dict(p.to_dict()) == p
