"""Determinism (batch == streaming), look point sources, the interactive target."""

import numpy as np
import pytest
from _util import quiet

from eyeviewer.io.scripts import read_script
from eyeviewer.sim import (CalibrationSource, InteractiveSource, LookPoint, Params, ReadingSource,
                           Simulator, SourceError, simulate)
from eyeviewer.sim.sources import ScriptSource
from eyeviewer.source_spec import make_source


def _cols_equal(a, b, n=None):
    for k in a:
        x, y = a[k][:n], b[k][:n]
        if x.dtype.kind == "U":
            np.testing.assert_array_equal(x, y, err_msg=k)
        else:
            assert np.array_equal(x, y, equal_nan=True), k


@pytest.mark.parametrize("spec", ["random", "calibration", "reading"])
def test_same_seed_same_bits_different_seed_different(spec):
    a = simulate(30.0, seed=3, source=make_source(spec)).to_columns()
    b = simulate(30.0, seed=3, source=make_source(spec)).to_columns()
    c = simulate(30.0, seed=4, source=make_source(spec)).to_columns()
    _cols_equal(a, b)
    assert not np.array_equal(a["x_clean"], c["x_clean"])


@pytest.mark.parametrize("steps", ["frames", "irregular"])
@pytest.mark.parametrize("spec", ["random", "reading"])
def test_batch_equals_streaming(spec, steps):
    duration = 40.0
    batch = simulate(duration, seed=12, source=make_source(spec))
    sim = Simulator(seed=12, source=make_source(spec))
    rng = np.random.default_rng(0)
    blocks = []
    while sim.time_s < duration:
        dt = 1 / 60 if steps == "frames" else float(rng.uniform(0, 0.2))
        sim.advance(min(dt, duration - sim.time_s))
        blocks.append(sim.pop_samples())
    stream = sim.recording(type(blocks[0]).concat(blocks), duration)
    a, b = batch.to_columns(), stream.to_columns()
    n = min(len(a["timestamp"]), len(b["timestamp"]))
    assert n > 0.99 * duration * 1000
    _cols_equal(a, b, n)
    assert batch.events[:-1] == stream.events[:len(batch.events) - 1]


def test_switching_jitter_off_changes_nothing_else():
    on = simulate(60.0, seed=5).to_columns()
    off = simulate(60.0, seed=5, params=Params().replace(**{"jitter.enabled": False})).to_columns()
    for k in ("timestamp", "x_target", "y_target", "lid_openness", "pupil_size"):
        assert np.array_equal(on[k], off[k], equal_nan=True), k
    np.testing.assert_array_equal(on["label"], off["label"])
    assert not np.array_equal(on["x_clean"], off["x_clean"])


def test_calibration_visits_the_grid_in_order():
    src = CalibrationSource()
    rng = np.random.default_rng(0)
    pts = [src.first(rng)] + [src.next(rng) for _ in range(9)]
    assert (pts[0].x_deg, pts[0].y_deg) == (0.0, 0.0)
    assert len({(p.x_deg, p.y_deg) for p in pts[:9]}) == 9
    assert (pts[9].x_deg, pts[9].y_deg) == (0.0, 0.0)   # loops


def test_reading_saccades_regressions_and_return_sweeps():
    src = ReadingSource()
    rng = np.random.default_rng(1)
    pts = [src.first(rng)] + [src.next(rng) for _ in range(3000)]
    x = np.array([p.x_deg for p in pts])
    y = np.array([p.y_deg for p in pts])
    same_line = np.diff(y) == 0
    dx_chars = np.diff(x)[same_line] / src.char_deg
    forward = dx_chars[dx_chars > 0]
    assert 6.5 < forward.mean() < 9.5                   # about 7-9 characters
    assert 0.05 < np.mean(dx_chars < 0) < 0.2           # occasional regressions
    sweeps = np.diff(y) < 0
    assert sweeps.sum() > 100 and np.all(np.diff(x)[sweeps] < -5)  # back to line start
    dur = np.array([p.duration_s for p in pts])
    assert 0.2 < dur.mean() < 0.25 and dur.min() >= 0.08


def test_script_file(tmp_path):
    f = tmp_path / "s.csv"
    f.write_text("x_deg,y_deg,duration_s\n# comment\n0,0,0.3\n10,0\n-5,5,0.4\n")
    pts = read_script(f)
    assert pts == [LookPoint(0, 0, 0.3), LookPoint(10, 0, None), LookPoint(-5, 5, 0.4)]
    p = quiet(**{"sampling.rate_hz": 200.0})
    rec = simulate(15.0, params=p, source=ScriptSource(pts))  # fixations <= 10 s
    tx = rec.to_columns()["x_target"]
    seen = [tx[0]] + [v for a, v in zip(tx[:-1], tx[1:]) if v != a]
    assert seen == [0.0, 10.0, -5.0]                     # in the order given, then held
    assert rec.events[0] == pytest.approx((0.0, 0.3, "fixation"))


@pytest.mark.parametrize("text,msg", [
    ("1,2\nfoo,3\n", ":2:"), ("1,2,3,4\n", "expected 2 or 3"), ("nan,1\n", "finite"),
    ("1,2,-1\n", "duration_s"), ("", "no targets"), ("100,0\n", "outside"),
])
def test_script_errors_name_line(tmp_path, text, msg):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(SourceError, match=msg):
        read_script(f)


def test_unknown_source_spec():
    with pytest.raises(SourceError, match="allowed: interactive, calibration") as e:
        make_source("spiral")
    assert "did you mean" not in str(e.value)      # nothing is close to it


@pytest.mark.parametrize("spec, close", [("randm", "random"), ("calibraton", "calibration"),
                                         ("freevew", "freeview"), ("scrpt:a.csv", "script"),
                                         ("Reading", "reading")])
def test_misspelt_source_gets_a_suggestion(spec, close):
    with pytest.raises(SourceError, match="allowed: interactive, calibration") as e:
        make_source(spec)
    assert f"did you mean {close!r}?" in str(e.value)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("spec, msg", [("script", "needs a file; allowed: script:FILE"),
                                       ("recorded:", "needs a file; allowed: recorded:FILE"),
                                       ("random:3", "random takes no ':' argument")])
def test_source_spec_arguments(spec, msg):
    with pytest.raises(SourceError, match=msg):
        make_source(spec)


def test_script_spec_reads_the_file(tmp_path):
    f = tmp_path / "s.csv"
    f.write_text("1,2\n3,4,0.5\n")
    src = make_source(f"script:{f}")
    assert isinstance(src, ScriptSource) and src.name == "script"
    assert src.points == [LookPoint(1, 2), LookPoint(3, 4, 0.5)]


def test_interactive_target_saccade_after_latency():
    p = quiet()
    sim = Simulator(p, seed=0, source=InteractiveSource())
    for _ in range(30):
        s = sim.advance(1 / 60)
    assert s.label == "fixation" and s.x_deg == 0.0
    t_set = sim.time_s
    sim.set_target(10.0, -5.0)
    states = [sim.advance(1 / 600) for _ in range(600)]
    moving = [st for st in states if st.label == "saccade"]
    assert moving, "the eyes must saccade to the new target"
    assert moving[0].t_s - t_set == pytest.approx(0.2, abs=1 / 600 + 1e-4)
    xs = [st.x_deg for st in moving]
    assert 0 < xs[len(xs) // 2] < 10                      # moves, does not snap
    assert states[-1].x_deg == pytest.approx(10.0) and states[-1].y_deg == pytest.approx(-5.0)
    assert states[-1].target_x_deg == 10.0


def test_interactive_drag_during_saccade_goes_to_last_target():
    sim = Simulator(quiet(), seed=0, source=InteractiveSource())
    sim.set_target(10.0, 0.0)
    st = sim.advance(0.21)
    assert st.label == "saccade"
    for x in np.linspace(10, -8, 20):           # dragging while the eye is in flight
        sim.set_target(float(x), 2.0)
        sim.advance(0.001)
    for _ in range(100):
        st = sim.advance(0.01)
    assert (st.x_deg, st.y_deg) == pytest.approx((-8.0, 2.0))


def test_live_params_take_effect_without_reset():
    sim = Simulator(seed=1)
    sim.advance(5.0)
    t = sim.time_s
    sim.set_params(sim.params.replace(**{"jitter.alpha": 1.6, "tracker.enabled": False}))
    assert sim.time_s == t
    sim.pop_samples()
    sim.advance(1.0)
    c = sim.pop_samples().to_columns()
    ok = np.isfinite(c["x_coordinate"])
    np.testing.assert_array_equal(c["x_coordinate"][ok], c["x_clean"][ok])


def test_streaming_memory_is_bounded():
    """50 minutes of streaming keep a bounded noise window (not the whole history)."""
    sim = Simulator(seed=2)
    for _ in range(3000):
        sim.advance(1.0)
        sim.pop_samples()
    assert sim.noise["jitter_x"].held < (1 << 21) + 1100


def test_target_on_a_scripted_source_switches_with_the_latency():
    """Dragging while a non-interactive source runs: the saccade follows after
    fixation.latency_s, not after the fixation the old source had drawn."""
    sim = Simulator(quiet(), seed=0)
    sim.advance(0.05)
    t = sim.time_s
    sim.set_target(10.0, -5.0)
    for _ in range(1000):
        st = sim.advance(0.001)
        if st.label == "saccade":
            break
    assert st.t_s - t == pytest.approx(0.2, abs=0.0011)
    with pytest.raises(ValueError, match="finite"):
        sim.set_target(float("nan"), 0.0)


def test_batch_equals_streaming_with_live_calls():
    """The same live parameter changes at the same times give the same samples,
    whatever the frame pattern (here 60 Hz frames and 123 ms steps)."""
    def run(step):
        sim = Simulator(seed=8)
        blocks, changed = [], False
        while sim.time_s < 30.0:
            if not changed and sim.time_s + step >= 10.0:
                sim.advance_to_ns(10 * 1_000_000_000)      # the change happens at 10 s
                sim.set_params(sim.params.replace(**{"jitter.alpha": 1.2,
                                                     "pupil.f0_hz": 0.5}))
                changed = True
            sim.advance(min(step, 30.0 - sim.time_s))
            blocks.append(sim.pop_samples())
        return type(blocks[0]).concat(blocks).to_columns()
    a, b = run(1 / 60), run(0.123)
    n = min(len(a["timestamp"]), len(b["timestamp"]))
    assert n > 29_000
    _cols_equal(a, b, n)


def test_batch_equals_streaming_across_noise_trims():
    """700 s at 250 Hz: long enough that streaming trims its noise buffers (they
    are trimmed from 524 288 values on), and still bit-identical to one batch."""
    from eyeviewer.sim.recording import SampleBlock
    p = Params().replace(**{"sampling.rate_hz": 250.0})
    batch = simulate(700.0, params=p, seed=3).to_columns()
    sim = Simulator(p, seed=3)
    rng = np.random.default_rng(1)
    blocks = []
    while sim.time_s < 700.0:
        sim.advance(min(float(rng.uniform(0, 0.3)), 700.0 - sim.time_s))
        blocks.append(sim.pop_samples())
    assert sim.noise["jitter_x"].first_index > 0   # the trim did happen
    stream = SampleBlock.concat(blocks).to_columns()
    n = min(len(batch["timestamp"]), len(stream["timestamp"]))
    assert n > 174_000
    _cols_equal(batch, stream, n)
