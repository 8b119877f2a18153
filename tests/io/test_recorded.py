"""Recorded gaze as a source: reading files, detecting fixations, the Fig. 16.1 round trip."""

from __future__ import annotations

import gzip
import json

import numpy as np
import pytest

from eyeviewer.io.gaze import write_gaze
from eyeviewer.io.recordings import read_gaze
from eyeviewer.sim import CalibrationSource, Params, Simulator, SourceError, simulate
from eyeviewer.sim.recorded import RecordedSource
from eyeviewer.source_spec import make_source, recorded_source

DUR = 60.0


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    """60 s of the calibration source, default model and with saccade.stochastic off."""
    out = {}
    for name, params in (("default", Params()),
                         ("exact", Params().replace(**{"saccade.stochastic": False}))):
        rec = simulate(DUR, seed=3, source=CalibrationSource(), params=params)
        d = tmp_path_factory.mktemp(name)
        out[name] = (rec, write_gaze(rec, d)[0])
    return out


def _truth(rec):
    """Ground-truth look-point fixations: fixation events joined across blinks that
    interrupt one fixation (same target); position = mean of x_clean, y_clean."""
    c = rec.to_columns()
    t = c["timestamp"]
    gt: list[list] = []
    for on, du, kind in rec.events:
        if kind != "fixation":
            continue
        sel = (t >= on) & (t < on + du)
        if not sel.any():
            continue
        tgt = (c["x_target"][sel][0], c["y_target"][sel][0])
        n = int(sel.sum())
        xm, ym = c["x_clean"][sel].mean(), c["y_clean"][sel].mean()
        if gt and gt[-1][4] == tgt:
            g = gt[-1]
            tot = g[5] + n
            gt[-1] = [g[0], on + du, (g[2] * g[5] + xm * n) / tot, (g[3] * g[5] + ym * n) / tot,
                      tgt, tot]
        else:
            gt.append([on, on + du, xm, ym, tgt, n])
    return gt


def _match(gt, det):
    """For each true fixation the detected one overlapping it most."""
    d = det.fixation_array()
    out = []
    for on, off, *_ in gt:
        ov = np.minimum(off, d[:, 0] + d[:, 1]) - np.maximum(on, d[:, 0])
        out.append(d[int(np.argmax(ov))])
    return np.array(out)


@pytest.mark.parametrize("method", ["idt", "ivt"])
def test_round_trip_recovers_fixations(recordings, method):
    """simulate -> BIDS -> recorded source -> detect: the fixations come back.

    Tolerance for positions, 0.05 deg against the mean clean eye position of each
    true fixation: the tracker noise (sigma 0.05 deg) averages to 0.05/sqrt(N) <
    0.005 deg over the >= 100 samples of a fixation, and the detected window may
    hold up to ~10 ms of a saccade's slow tail or lose ~10 ms at its ends (a bias
    of a few 0.01 deg at most for the shortest, 100 ms fixations).  Measured: max
    0.012 deg (I-DT), 0.008 deg (I-VT).
    """
    rec, path = recordings["default"]
    src = recorded_source(path, method=method)
    gt = _truth(rec)
    assert len(src.points) == len(gt)
    m = _match(gt, src.detection)
    g = np.array([[a[0], a[1], a[2], a[3]] for a in gt])
    err = np.hypot(m[:, 2] - g[:, 2], m[:, 3] - g[:, 3])
    assert err.max() < 0.05
    # onsets: within 20 ms, except where a blink hides the start of a fixation
    # (the detector cannot see it start); those at most the longest blink later
    d_on = m[:, 0] - g[:, 0]
    assert np.median(np.abs(d_on)) < 0.02
    assert np.all(d_on > -0.03) and np.all(d_on < 0.6)
    # durations: the look points carry the detected durations
    assert [p.duration_s for p in src.points] == pytest.approx(list(m[:, 1]))


@pytest.mark.parametrize("method", ["idt", "ivt"])
def test_round_trip_recovers_look_points_without_targeting_error(recordings, method):
    """With saccade.stochastic = false the eyes land on the targets: the detected
    fixations are the calibration grid points to within the jitter's mean over a
    fixation (and tracker noise); 0.1 deg (measured max 0.03 deg)."""
    rec, path = recordings["exact"]
    src = make_source(f"recorded:{path},method={method}")
    gt = _truth(rec)
    assert len(src.points) == len(gt)
    tx = np.array([a[4] for a in gt])
    got = np.array([[p.x_deg, p.y_deg] for p in src.points])
    assert np.hypot(*(got - tx).T).max() < 0.1


def test_pipeline_recorded_to_synthetic(recordings):
    """Fig. 16.1: the detected fixations drive a new simulation (new seed, jitter,
    tracker noise); its look points and fixation durations are the detected ones."""
    rec, path = recordings["exact"]
    src = make_source(f"recorded:{path}")
    new = simulate(20.0, seed=11, source=src,
                   params=Params().replace(**{"saccade.stochastic": False}))
    c = new.to_columns()
    targets = np.unique(np.stack([c["x_target"], c["y_target"]], 1), axis=0)
    pts = np.array([[p.x_deg, p.y_deg] for p in src.points])
    for tgt in targets:
        assert np.min(np.hypot(*(pts - tgt).T)) < 1e-9
    # the first fixation lasts as long as the first detected one
    first_fix = new.events[0]
    assert first_fix[2] == "fixation"
    assert first_fix[1] <= src.points[0].duration_s + 1e-3


def test_csv_degrees_with_header(tmp_path):
    t = np.arange(0, 2.0, 0.002)
    x = np.where(t < 1.0, -3.0, 4.0)
    y = np.where(t < 1.0, 1.0, -2.0)
    rows = ["# a comment", "time_ms,gaze_x,gaze_y"] + [f"{a * 1000:.3f},{b},{c}"
                                                    for a, b, c in zip(t, x, y)]
    rows[300] = rows[300].split(",")[0] + ",n/a,n/a"
    f = tmp_path / "g.csv"
    f.write_text("\n".join(rows) + "\n")
    src = recorded_source(f)
    assert [(round(p.x_deg, 6), round(p.y_deg, 6)) for p in src.points] == [(-3, 1), (4, -2)]
    assert src.points[0].duration_s == pytest.approx(1.0, abs=0.01)


def test_tsv_no_header_seconds_and_auto_ms(tmp_path):
    t = np.arange(0, 1.0, 0.001)
    f = tmp_path / "g.tsv"
    f.write_text("".join(f"{a:.4f}\t1.5\t-0.5\n" for a in t))
    tr = read_gaze(f)
    assert tr.t_s[-1] == pytest.approx(0.999)
    g = tmp_path / "ms.tsv.gz"
    with gzip.open(g, "wt") as fh:
        fh.write("".join(f"{a * 1000 + 5e6:.1f}\t1.5\t-0.5\n" for a in t))  # EyeLink-like ms
    assert read_gaze(g).t_s[-1] == pytest.approx(0.999)


def test_pixels_need_and_use_geometry(tmp_path):
    t = np.arange(0, 0.5, 0.001)
    f = tmp_path / "px.csv"
    f.write_text("t,x_px,y_px\n" + "".join(f"{a},960,540\n" for a in t))
    with pytest.raises(SourceError, match="screen_px"):
        recorded_source(f)
    src = make_source(f"recorded:{f},screen_px=1920x1080,screen_m=0.53x0.30,distance_m=0.6")
    assert (src.points[0].x_deg, src.points[0].y_deg) == pytest.approx((0.0, 0.0))
    # 1 cm right of the centre of a 0.53 m / 1920 px screen at 0.6 m: atan(0.01/0.6)
    g = tmp_path / "px2.csv"
    g.write_text("t,x,y\n" + "".join(f"{a},{960 + 0.01 * 1920 / 0.53},540\n" for a in t))
    src = recorded_source(g, units="px", screen_px=(1920, 1080), screen_m=(0.53, 0.30),
                         distance_m=0.6)
    assert src.points[0].x_deg == pytest.approx(np.degrees(np.arctan(0.01 / 0.6)))


def test_bids_sidecar_without_timestamp_uses_sampling_frequency(tmp_path):
    f = tmp_path / "sub-01_task-x_physio.tsv.gz"
    with gzip.open(f, "wt") as fh:
        fh.write("".join("2.0\t3.0\t4.0\n" for _ in range(500)))
    (tmp_path / "sub-01_task-x_physio.json").write_text(json.dumps(
        {"SamplingFrequency": 500, "StartTime": 0, "Columns": ["x_coordinate", "y_coordinate",
                                                                "pupil_size"]}))
    src = recorded_source(f)
    assert (src.points[0].x_deg, src.points[0].y_deg) == (2.0, 3.0)
    assert src.points[0].duration_s == pytest.approx(1.0)


@pytest.mark.parametrize("text, match", [
    ("t,x,y\n0,1,2\n0.001,abc,2\n", r"g\.csv:3: x value 'abc' is not a number"),
    ("t,x,y\n0,1,2\n0,1,2\n", r"g\.csv:3: time 0 does not increase"),
    ("t,foo,bar\n0,1,2\n", "no gaze columns among t, foo, bar"),
    ("0,1\n", r"g\.csv:1: expected time, x, y columns, got 2"),
    ("t,x,y\n0,500,2\n0.001,500,2\n", r"g\.csv:2: gaze \(500, 2\) deg is outside"),
    ("t,x,y\n" + "".join(f"{i / 1000},{(i % 2) * 5},0\n" for i in range(300)), "no fixations"),
    ("", "is empty"),
])
def test_errors_name_file_line_value(tmp_path, text, match):
    f = tmp_path / "g.csv"
    f.write_text(text)
    with pytest.raises(SourceError, match=match) as e:
        recorded_source(f)
    assert "\n" not in str(e.value)


def test_bad_spec_options_and_missing_file(tmp_path):
    with pytest.raises(SourceError, match="does not exist"):
        make_source(f"recorded:{tmp_path / 'nope.csv'}")
    with pytest.raises(SourceError, match="allowed: method="):
        make_source(f"recorded:{tmp_path / 'nope.csv'},colour=blue")
    with pytest.raises(SourceError, match="allowed: idt, ivt"):
        make_source(f"recorded:{tmp_path / 'nope.csv'},method=hmm")


def test_eyeviewer_csv_export_reads_back(recordings, tmp_path):
    rec, path = recordings["default"]
    csv_path = write_gaze(rec, tmp_path, fmt="csv")[0]
    a = recorded_source(csv_path)
    b = recorded_source(path)
    pa = np.array([(p.x_deg, p.y_deg) for p in a.points])
    pb = np.array([(p.x_deg, p.y_deg) for p in b.points])
    assert pa.shape == pb.shape
    np.testing.assert_allclose(pa, pb, rtol=0, atol=1e-6)


def test_recorded_points_get_no_targeting_error_unless_asked(recordings):
    """Recorded landing points already hold the person's targeting error (issue 11):
    replayed with the stochastic model, the saccades land on them exactly; with
    targeting=true the model's error is added (and the landings scatter)."""
    rec, path = recordings["exact"]
    p = Params().replace(**{"saccade.stochastic": True, "saccade.targeting_error": 0.1})
    for spec, exact in ((f"recorded:{path}", True), (f"recorded:{path},targeting=true", False)):
        sim = Simulator(p, seed=3, source=make_source(spec))
        sim.advance(20.0)
        seg = sim.timeline
        sac = (seg["kind"] == 1) & (seg["sub"] == 0)
        miss = np.hypot(seg["x1"][sac] - seg["tx"][sac], seg["y1"][sac] - seg["ty"][sac])
        assert sac.sum() >= 5
        assert (miss.max() < 1e-9) == exact, (spec, miss.max())


def test_recorded_source_takes_arrays_not_files():
    """The simulation's source works on gaze arrays; a file is read only in io."""
    t = np.arange(0, 2.0, 0.002)
    x = np.where(t < 1.0, -3.0, 4.0)
    y = np.where(t < 1.0, 1.0, -2.0)
    src = RecordedSource(t, x, y, method="ivt", origin="two fixations")
    assert [(round(p.x_deg, 6), round(p.y_deg, 6)) for p in src.points] == [(-3, 1), (4, -2)]
    assert src.thresholds == {"velocity_deg_s": 30.0, "min_fixation_s": 0.06, "window_s": 0.02}
    with pytest.raises(SourceError, match="no fixations found in flicker with idt"):
        RecordedSource(t, np.where(np.arange(t.size) % 2, 5.0, 0.0), y, origin="flicker")


@pytest.mark.parametrize("content", [
    b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR" + bytes(range(256)) * 4,   # an image
    b"\x7fELF\x02\x01\x01\x00" + b"\x00\xff" * 500,                    # a program
])
@pytest.mark.parametrize("gz", [False, True])
def test_binary_file_gets_one_line_without_its_bytes(tmp_path, content, gz):
    """A binary file named as a recording is refused in one line that echoes none of it."""
    f = tmp_path / ("g.csv.gz" if gz else "g.csv")
    f.write_bytes(gzip.compress(content) if gz else content)
    with pytest.raises(SourceError) as e:
        make_source(f"recorded:{f}")
    msg = str(e.value)
    assert "is binary, not text" in msg and str(f) in msg
    assert msg.isprintable() and "PNG" not in msg and "ELF" not in msg


def test_control_characters_in_a_header_are_not_echoed(tmp_path):
    """Text with terminal control codes (and no NUL) is named, not replayed."""
    f = tmp_path / "g.csv"
    f.write_bytes(b"\x1b[2J\x1b]0;title\x07,\x08\x08,zz\n1,2,3\n")
    with pytest.raises(SourceError, match="no gaze columns among") as e:
        recorded_source(f)
    assert str(e.value).isprintable()


def test_long_bad_cells_are_clipped_in_messages(tmp_path):
    f = tmp_path / "g.csv"
    f.write_text("t,x,y\n0,1,2\n0.001," + "z" * 5000 + ",2\n")
    with pytest.raises(SourceError, match=r"g\.csv:3: x value 'z+\.\.\.' is not a number") as e:
        recorded_source(f)
    assert len(str(e.value)) < 200


def test_labels_are_read_with_the_gaze(recordings, tmp_path):
    """One reader: the label column comes back beside the gaze it belongs to."""
    rec, path = recordings["default"]
    tr = read_gaze(path)
    labels = rec.to_columns()["label"]
    assert tr.labels is not None and tr.labels.shape == tr.t_s.shape == labels.shape
    assert list(np.unique(tr.labels)) == sorted(set(str(v).lower() for v in labels))
    plain = tmp_path / "g.csv"
    plain.write_text("t,x,y\n0,1,2\n0.001,1,2\n")
    assert read_gaze(plain).labels is None


@pytest.mark.parametrize("spec, hint", [
    ("recorded:{f},methd=ivt", "did you mean 'method='"),
    ("recorded:{f},velocty=40", "did you mean 'velocity='"),
])
def test_misspelt_recorded_options_get_a_suggestion(tmp_path, spec, hint):
    with pytest.raises(SourceError, match="allowed: method=") as e:
        make_source(spec.format(f=tmp_path / "g.csv"))
    assert hint in str(e.value)
