"""Interoperability, checked by running pymovements itself on eyeviewer's output.

1. BIDS physio (``_physio.tsv.gz`` + sidecar) -> ``pymovements.gaze.from_csv`` ->
   ``pos2vel`` -> pymovements' I-VT detector; its saccades are compared with the
   ground-truth saccades of ``_physioevents.tsv.gz`` (also loaded into pymovements).

   Velocity: Savitzky-Golay differentiator, window 21 samples (20 ms at 1 kHz),
   order 2 (Nystrom and Holmqvist 2010).  I-VT threshold 30 deg/s (Salvucci and
   Goldberg 2000; Olsen 2012, the Tobii I-VT default), minimum fixation 60 ms.
   pymovements' I-VT returns fixations; as in Salvucci and Goldberg's I-VT,
   every other sample with a valid velocity is a saccade sample, and a saccade
   is a maximal run of them.

   Matching (event-level F1 as in Hooge et al. 2018 and Startsev et al. 2019): a
   detected and a true saccade match when their intersection over union (of the
   time intervals) is at least 0.5; matching is one to one, each true saccade
   taking its best unmatched detection.  F1 = 2 TP / (2 TP + FP + FN) must be at
   least 0.9 at the default tracker noise (0.05 deg), for the default source
   (random look points, 120 s) and for reading (many small saccades).  Measured:
   0.93 to 1.0 (random, 60 s, seeds 0-3), 0.94 (reading, seeds 0-1); misses are
   saccades cut to slivers by a blink and the smallest reading saccades.

2. ``--format asc`` -> ``pymovements.gaze.from_asc(events=True)``: the same
   events (kind, onset, offset), the same samples, and pixels that map back to
   the degrees of the BIDS export.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

pm = pytest.importorskip("pymovements")   # in the test extras: runs wherever they are installed
pl = pytest.importorskip("polars")

from eyeviewer.io.asc import DEFAULT_SCREEN, deg_to_pixels, write_asc  # noqa: E402
from eyeviewer.io.gaze import write_gaze  # noqa: E402
from eyeviewer.sim import CalibrationSource, simulate  # noqa: E402
from eyeviewer.source_spec import make_source  # noqa: E402
from eyeviewer.sim.recording import NS  # noqa: E402

THRESHOLD_DEG_S = 30.0
MIN_FIXATION_MS = 60
IOU = 0.5


def _load_bids(paths):
    physio, side_path, events, _ = paths
    side = json.loads(side_path.read_text())
    exp = pm.Experiment(sampling_rate=side["SamplingFrequency"])
    gaze = pm.gaze.from_csv(
        physio, experiment=exp, time_column="timestamp", time_unit="s",
        position_columns=["x_coordinate", "y_coordinate"],
        read_csv_kwargs={"separator": "\t", "has_header": False,
                         "new_columns": side["Columns"], "null_values": "n/a"})
    ev = pl.read_csv(events, separator="\t", has_header=False,
                     new_columns=["onset", "duration", "trial_type"])
    truth = pm.Events(name=ev["trial_type"].to_list(),
                      onsets=(ev["onset"] * 1000).to_numpy(),
                      offsets=((ev["onset"] + ev["duration"]) * 1000).to_numpy())
    return gaze, truth


def _ivt_saccades(gaze):
    """pymovements I-VT fixations -> saccades (ms intervals), see the module doc."""
    gaze.pos2vel(method="savitzky_golay", window_length=21, degree=2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")   # "no events" and metadata warnings
        gaze.detect("ivt", velocity_threshold=THRESHOLD_DEG_S, minimum_duration=MIN_FIXATION_MS)
    fix = gaze.events.frame.filter(pl.col("name") == "fixation")
    t = gaze.samples["time"].to_numpy().astype(float)
    vel = np.array(gaze.samples["velocity"].to_list(), dtype=float)
    valid = np.isfinite(vel).all(axis=1)
    in_fix = np.zeros(t.size, bool)
    for on, off in zip(fix["onset"].to_numpy(), fix["offset"].to_numpy()):
        in_fix[(t >= on) & (t <= off)] = True
    sac = valid & ~in_fix
    d = np.diff(np.concatenate([[0], sac.astype(np.int8), [0]]))
    period = 1000.0 / gaze.experiment.sampling_rate
    return [(t[a], t[b - 1] + period) for a, b in zip(np.flatnonzero(d == 1),
                                                      np.flatnonzero(d == -1))]


def _f1(true, found):
    def iou(p, q):
        inter = max(0.0, min(p[1], q[1]) - max(p[0], q[0]))
        return inter / (max(p[1], q[1]) - min(p[0], q[0]))
    used: set[int] = set()
    tp = 0
    for q in true:
        cands = [(iou(p, q), k) for k, p in enumerate(found) if k not in used]
        best = max(cands, default=(0.0, -1))
        if best[0] >= IOU:
            used.add(best[1])
            tp += 1
    fp, fn = len(found) - tp, len(true) - tp
    return 2 * tp / max(2 * tp + fp + fn, 1), tp, fp, fn


@pytest.mark.parametrize("source, duration, seed", [("random", 120.0, 0), ("reading", 60.0, 0)])
def test_pymovements_ivt_matches_ground_truth_saccades(tmp_path, source, duration, seed):
    rec = simulate(duration, seed=seed, source=make_source(source))
    assert rec.params.tracker.enabled and rec.params.tracker.sigma_deg == 0.05
    paths = write_gaze(rec, tmp_path)
    gaze, truth = _load_bids(paths)
    assert gaze.samples.height == len(rec)
    assert gaze.experiment.eyetracker.sampling_rate == 1000.0
    # the physioevents file is the ground truth, and pymovements holds it as Events
    tf = truth.frame.filter(pl.col("name") == "saccade")
    true = list(zip(tf["onset"].to_numpy(), tf["offset"].to_numpy()))
    assert len(true) == sum(k == "saccade" for *_, k in rec.events) > 10
    found = _ivt_saccades(gaze)
    f1, tp, fp, fn = _f1(true, found)
    assert f1 >= 0.9, f"F1 = {f1:.3f} (TP {tp}, FP {fp}, FN {fn})"


def test_pymovements_from_asc_reads_the_same_events(tmp_path):
    rec = simulate(30.0, seed=2, source=CalibrationSource())
    path = write_asc(rec, tmp_path)[0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")   # no mount/vendor/model: synthetic data, on purpose
        gaze = pm.gaze.from_asc(path, events=True)
    # samples: all of them, times in ms, pixels as written
    assert gaze.samples.height == len(rec)
    t_ms = rec.samples["t_ns"] / 1e6
    assert np.allclose(gaze.samples["time"].to_numpy(), t_ms, atol=5e-4)
    pix = np.array([[np.nan if v is None else v for v in row]
                    for row in gaze.samples["pixel"].to_list()], dtype=float)
    xp, yp = deg_to_pixels(rec.samples["x"], rec.samples["y"], DEFAULT_SCREEN,
                           rec.params.geometry.plane_distance_m)
    assert np.array_equal(np.isnan(pix[:, 0]), np.isnan(xp))
    ok = np.isfinite(xp)
    assert np.allclose(pix[ok, 0], xp[ok], atol=0.051) and np.allclose(pix[ok, 1], yp[ok],
                                                                       atol=0.051)
    assert gaze.experiment.eyetracker.sampling_rate == 1000.0
    assert (gaze.experiment.screen.width_px, gaze.experiment.screen.height_px) == (1920, 1080)
    # events: kind, onset and offset = first and last sample of each ground-truth event
    t_ns = rec.samples["t_ns"]
    want = []
    for onset, dur, kind in rec.events:
        i = int(np.searchsorted(t_ns, round(onset * NS)))
        j = int(np.searchsorted(t_ns, round((onset + dur) * NS))) - 1
        if j >= i:
            want.append((kind, t_ms[i], t_ms[j]))
    assert len(want) >= len(rec.events) - 2      # events without a sample are rare slivers
    ev = gaze.events.frame.sort("onset")
    got = list(zip([n.removesuffix("_eyelink") for n in ev["name"].to_list()],
                   ev["onset"].to_numpy(), ev["offset"].to_numpy()))
    assert [g[0] for g in got] == [w[0] for w in want]
    assert np.allclose([g[1:] for g in got], [w[1:] for w in want], atol=5e-4)
    assert {"fixation", "saccade", "blink"} <= {g[0] for g in got}
