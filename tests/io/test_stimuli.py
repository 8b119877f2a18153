"""``eyeviewer stimuli``: manifest, files, counterbalancing, matched conditions, resume."""

from __future__ import annotations

import argparse
import csv
import os

import numpy as np
import pytest

from eyeviewer.io.gaze import read_bids_physio
from eyeviewer.io.stimuli import (StimuliError, parse_conditions, rotation, run_stimuli,
                                  trial_seed)
from eyeviewer.sim import Params
from eyeviewer.source_spec import make_source

SCHEMATIC = "eyeviewer.io.stimuli:SchematicRenderer"   # GL-free, same interface


def _args(out, **kw):
    a = dict(trials=2, out=str(out), conditions="jitter,nojitter", duration=1.0, fps=10,
             size=(160, 90), side_by_side=False, workers=1, overwrite=False, seed=0,
             preset=None, source=None, renderer=SCHEMATIC)
    a.update(kw)
    return argparse.Namespace(**a)


def _run(args, params=None, source="random"):
    return run_stimuli(args, params or Params(), make_source(source))


def _manifest(out):
    with open(out / "manifest.csv", newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def stimset(tmp_path_factory):
    out = tmp_path_factory.mktemp("set")
    assert _run(_args(out, workers=2)) == 0      # two spawned worker processes
    return out


def test_manifest_and_files(stimset):
    rows = _manifest(stimset)
    assert [(r["trial"], r["condition"]) for r in rows] == [
        ("1", "jitter"), ("1", "nojitter"), ("2", "jitter"), ("2", "nojitter")]
    assert list(rows[0]) == ["trial", "condition", "file", "gaze", "seed", "position",
                             "jitter.enabled"]   # every parameter that differs: just one
    assert [r["jitter.enabled"] for r in rows] == ["true", "false", "true", "false"]
    for r in rows:
        assert (stimset / r["file"]).stat().st_size > 0
        assert (stimset / r["gaze"]).exists()
        assert r["file"] == f"trial-00{r['trial']}_{r['condition']}.mp4"
        assert int(r["seed"]) == trial_seed(0, int(r["trial"]))
    assert rows[0]["seed"] == rows[1]["seed"] != rows[2]["seed"]
    assert (stimset / "manifest.json").exists()
    assert not [p for p in stimset.rglob("*.part*")]


def test_counterbalanced_positions(stimset):
    rows = _manifest(stimset)
    by_trial = {}
    for r in rows:
        by_trial.setdefault(r["trial"], {})[r["condition"]] = r["position"]
    for pos in by_trial.values():
        assert sorted(pos.values()) == ["left", "right"]
    assert sorted(p["jitter"] for p in by_trial.values()) == ["left", "right"]
    # blocks of k trials are Latin squares, whatever the seed and k
    for seed in (0, 1, 99):
        for k in (2, 3):
            for block in range(4):
                assert sorted(rotation(seed, block * k + i + 1, k) for i in range(k)) == \
                    list(range(k))


def test_conditions_share_look_points_and_differ_in_jitter(stimset):
    rows = _manifest(stimset)
    for t in ("1", "2"):
        a, _ = read_bids_physio(stimset / next(r["gaze"] for r in rows
                                               if r["trial"] == t and r["condition"] == "jitter"))
        b, _ = read_bids_physio(stimset / next(r["gaze"] for r in rows
                                               if r["trial"] == t and r["condition"] == "nojitter"))
        assert np.array_equal(a["timestamp"], b["timestamp"])
        assert np.array_equal(a["x_target"], b["x_target"])
        assert np.array_equal(a["y_target"], b["y_target"])
        assert np.array_equal(a["label"], b["label"])
        d = np.abs(a["x_clean"] - b["x_clean"])
        assert d.max() > 0.01         # jitter is there in one and not in the other
    # the two trials are different draws
    a1, _ = read_bids_physio(stimset / rows[0]["gaze"])
    a2, _ = read_bids_physio(stimset / rows[2]["gaze"])
    n = min(a1["x_clean"].size, a2["x_clean"].size)
    assert not np.array_equal(a1["x_clean"][:n], a2["x_clean"][:n])


def test_resume_skips_complete_trials(stimset, capsys):
    videos = sorted(stimset.glob("*.mp4"))
    before = {p: p.stat().st_mtime_ns for p in videos}
    assert _run(_args(stimset)) == 0
    assert "2 already done, 0 rendered" in capsys.readouterr().err
    assert {p: p.stat().st_mtime_ns for p in videos} == before
    # other settings into the same folder are refused (no mixing of sets)
    assert _run(_args(stimset, duration=2.0)) == 2
    assert "other settings (differs in: duration_s)" in capsys.readouterr().err


def test_failed_trial_reported_others_intact_then_resumed(tmp_path, capsys):
    (tmp_path / "trial-002_nojitter.mp4").mkdir(parents=True)   # blocks trial 2's video
    assert _run(_args(tmp_path)) == 1
    err = capsys.readouterr().err
    assert "trial 2 failed" in err and "trial 1 failed" not in err
    rows = _manifest(tmp_path)
    assert {r["trial"] for r in rows} == {"1"}
    assert (tmp_path / "trial-001_jitter.mp4").is_file()
    assert not (tmp_path / ".trials" / "trial-002.json").exists()
    assert not [p for p in tmp_path.rglob("*.part*")]
    os.rmdir(tmp_path / "trial-002_nojitter.mp4")
    mtime = (tmp_path / "trial-001_jitter.mp4").stat().st_mtime_ns
    assert _run(_args(tmp_path)) == 0
    assert "1 already done, 1 rendered" in capsys.readouterr().err
    assert (tmp_path / "trial-001_jitter.mp4").stat().st_mtime_ns == mtime
    assert {r["trial"] for r in _manifest(tmp_path)} == {"1", "2"}
    assert _run(_args(tmp_path, overwrite=True, trials=1)) == 0
    assert (tmp_path / "trial-001_jitter.mp4").stat().st_mtime_ns != mtime


def test_condition_table_and_bad_input(tmp_path, capsys):
    conds = parse_conditions("jitter.alpha=0.6,jitter.alpha=1.2,noblinks", Params())
    assert [c.changes for c in conds] == [{"jitter.alpha": 0.6}, {"jitter.alpha": 1.2},
                                         {"blink.enabled": False}]
    assert conds[1].label == "jitter.alpha-1.2"
    for text, msg in (("jitter,wobble", "'wobble' is not allowed"),
                      ("jitter.alpha=9", "out of range"),
                      ("jitter,jitter", "once"),
                      ("nope.x=1", "unknown parameter")):
        with pytest.raises(StimuliError, match=msg):
            parse_conditions(text, Params())
    assert _run(_args(tmp_path / "a", conditions="jitter,nojitter,noblinks",
                      side_by_side=True)) == 2
    assert "exactly 2 conditions" in capsys.readouterr().err
    assert _run(_args(tmp_path / "b", size=(161, 90))) == 2
    assert "even" in capsys.readouterr().err
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


@pytest.mark.gl
def test_side_by_side_with_the_gl_renderer(tmp_path):
    av = pytest.importorskip("av")
    try:
        from eyeviewer.render import create_context
        create_context().release()
    except Exception as e:  # pragma: no cover
        pytest.skip(f"no EGL context: {e}")
    args = _args(tmp_path, side_by_side=True, renderer=None)
    assert _run(args) == 0
    rows = _manifest(tmp_path)
    assert [r["file"] for r in rows] == ["trial-001.mp4"] * 2 + ["trial-002.mp4"] * 2
    with av.open(str(tmp_path / "trial-001.mp4")) as c:
        frames = [f.to_ndarray(format="rgb24") for f in c.decode(video=0)]
    assert len(frames) == 10 and frames[0].shape == (90, 160, 3)
    # both halves show a pair of eyes: similar content, not blank
    left, right = frames[0][:, :80].astype(float), frames[0][:, 80:].astype(float)
    assert left.std() > 5 and right.std() > 5
    assert abs(left.mean() - right.mean()) < 10
