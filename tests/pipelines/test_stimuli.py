"""The ``stimuli`` pipeline: manifest, files, counterbalancing, matched conditions,
resume, refusals (GL-free: the schematic renderer, in spawned workers)."""

from __future__ import annotations

import csv
import os
import stat
from dataclasses import FrozenInstanceError, replace
from pathlib import Path

import numpy as np
import pytest
from _schematic import SchematicRenderer

from eyeviewer.errors import BadInput
from eyeviewer.io.gaze import read_bids_physio
from eyeviewer.pipelines.stimuli import (
    StimuliError,
    StimuliRequest,
    parse_conditions,
    rotation,
    run_stimuli,
    trial_seed,
)
from eyeviewer.sim import Params
from eyeviewer.source_spec import make_source


def _req(out: Path, **kw) -> StimuliRequest:
    base = dict(out=Path(out), trials=2, params=Params(), source=make_source("random"),
                conditions="jitter,nojitter", duration_s=1.0, fps=10, size=(160, 90),
                workers=1, seed=0, renderer_factory=SchematicRenderer)
    base.update(kw)
    return StimuliRequest(**base)


def _manifest(out: Path) -> list[dict[str, str]]:
    with open(out / "manifest.csv", newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def stimset(tmp_path_factory):
    out = tmp_path_factory.mktemp("set")
    res = run_stimuli(_req(out, workers=2))      # two spawned worker processes
    assert res.failures == {} and res.complete == [1, 2] and res.rendered == 2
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


def test_files_are_written_with_the_umask_mode(stimset):
    """Every file (videos from ffmpeg, gaze data, manifests, markers) is 0666 less
    the umask, not tempfile's 0600."""
    mask = os.umask(0)
    os.umask(mask)
    want = 0o666 & ~mask
    modes = {p.relative_to(stimset).as_posix(): stat.S_IMODE(p.stat().st_mode)
             for p in stimset.rglob("*") if p.is_file()}
    assert len(modes) >= 2 * 2 + 2 * 2 * 4 + 2 + 2
    assert {k: oct(v) for k, v in modes.items() if v != want} == {}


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


def test_resume_skips_complete_trials(stimset):
    videos = sorted(stimset.glob("*.mp4"))
    before = {p: p.stat().st_mtime_ns for p in videos}
    res = run_stimuli(_req(stimset))
    assert (res.skipped, res.rendered, res.complete) == (2, 0, [1, 2])
    assert {p: p.stat().st_mtime_ns for p in videos} == before
    # other settings into the same folder are refused (no mixing of sets)
    with pytest.raises(StimuliError, match=r"other settings \(differs in: duration_s\)"):
        run_stimuli(_req(stimset, duration_s=2.0))


def test_fewer_trials_than_the_folder_holds_are_refused(stimset):
    """A set of 2 asked for --trials 1 would leave trial 2 beside a manifest that
    does not list it: refused (also with overwrite), and nothing changes."""
    manifest = (stimset / "manifest.csv").read_bytes()
    for overwrite in (False, True):
        with pytest.raises(StimuliError, match=r"holds trials up to 2; --trials 1 would "
                                                r"leave trial\(s\) 2 out of its manifest"):
            run_stimuli(_req(stimset, trials=1, overwrite=overwrite))
    assert (stimset / "manifest.csv").read_bytes() == manifest


def test_more_trials_extend_the_set(tmp_path):
    run_stimuli(_req(tmp_path, trials=1))
    first = (tmp_path / "trial-001_jitter.mp4").stat().st_mtime_ns
    res = run_stimuli(_req(tmp_path, trials=3))
    assert (res.skipped, res.rendered, res.complete) == (1, 2, [1, 2, 3])
    assert (tmp_path / "trial-001_jitter.mp4").stat().st_mtime_ns == first
    assert sorted({r["trial"] for r in _manifest(tmp_path)}) == ["1", "2", "3"]
    # 1000 trials would be named with 4 digits beside these 3-digit ones: refused
    with pytest.raises(StimuliError, match="numbered with 3 digits, --trials 1000 needs 4"):
        run_stimuli(_req(tmp_path, trials=1000))


def test_failed_trial_reported_others_intact_then_resumed(tmp_path):
    (tmp_path / "trial-002_nojitter.mp4").mkdir(parents=True)   # blocks trial 2's video
    res = run_stimuli(_req(tmp_path))
    assert list(res.failures) == [2] and res.complete == [1]
    rows = _manifest(tmp_path)
    assert {r["trial"] for r in rows} == {"1"}
    assert (tmp_path / "trial-001_jitter.mp4").is_file()
    assert not (tmp_path / ".trials" / "trial-002.json").exists()
    assert not [p for p in tmp_path.rglob("*.part*")]
    os.rmdir(tmp_path / "trial-002_nojitter.mp4")
    mtime = (tmp_path / "trial-001_jitter.mp4").stat().st_mtime_ns
    res = run_stimuli(_req(tmp_path))
    assert (res.skipped, res.rendered, res.failures) == (1, 1, {})
    assert (tmp_path / "trial-001_jitter.mp4").stat().st_mtime_ns == mtime
    assert {r["trial"] for r in _manifest(tmp_path)} == {"1", "2"}
    res = run_stimuli(_req(tmp_path, overwrite=True, trials=2))
    assert res.rendered == 2
    assert (tmp_path / "trial-001_jitter.mp4").stat().st_mtime_ns != mtime


def test_condition_table_and_bad_input(tmp_path):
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
    with pytest.raises(StimuliError, match="exactly 2 conditions"):
        run_stimuli(_req(tmp_path / "a", conditions="jitter,nojitter,noblinks",
                         side_by_side=True))
    with pytest.raises(StimuliError, match="even"):
        run_stimuli(_req(tmp_path / "b", size=(161, 90)))
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
    assert issubclass(StimuliError, BadInput) and issubclass(StimuliError, ValueError)


@pytest.mark.parametrize("text, suggestion", [
    ("nojiter", "did you mean nojitter?"),
    ("blink", "did you mean blinks?"),
    ("jitter.alpah=0.5", "did you mean jitter.alpha?"),
    ("jiter.alpha=0.5", "did you mean jitter.alpha?"),
])
def test_unknown_conditions_get_the_closest_suggested(text, suggestion):
    with pytest.raises(StimuliError) as e:
        parse_conditions(f"jitter,{text}", Params())
    assert suggestion in str(e.value) and "\n" not in str(e.value)


def test_no_suggestion_for_names_far_from_any():
    with pytest.raises(StimuliError) as e:
        parse_conditions("zzzzqqq", Params())
    assert "did you mean" not in str(e.value)


@pytest.mark.gl
def test_side_by_side_with_the_gl_renderer(tmp_path):
    av = pytest.importorskip("av")
    try:
        from eyeviewer.render import create_context
        create_context().release()
    except Exception as e:  # pragma: no cover
        pytest.skip(f"no EGL context: {e}")
    run_stimuli(_req(tmp_path, side_by_side=True, renderer_factory=None))
    rows = _manifest(tmp_path)
    assert [r["file"] for r in rows] == ["trial-001.mp4"] * 2 + ["trial-002.mp4"] * 2
    with av.open(str(tmp_path / "trial-001.mp4")) as c:
        frames = [f.to_ndarray(format="rgb24") for f in c.decode(video=0)]
    assert len(frames) == 10 and frames[0].shape == (90, 160, 3)
    # both halves show a pair of eyes: similar content, not blank
    left, right = frames[0][:, :80].astype(float), frames[0][:, 80:].astype(float)
    assert left.std() > 5 and right.std() > 5
    assert abs(left.mean() - right.mean()) < 10


def test_request_is_frozen(tmp_path):
    req = _req(tmp_path)
    with pytest.raises(FrozenInstanceError):
        req.trials = 3      # type: ignore[misc]
    assert replace(req, trials=3).trials == 3
