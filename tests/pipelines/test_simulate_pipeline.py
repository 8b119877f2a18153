"""The simulate pipeline: streamed output equals the batch output byte for byte,
is deterministic, refuses to overwrite, and leaves nothing behind on failure."""

import gzip
from pathlib import Path

import numpy as np
import pytest

import eyeviewer.io.gaze as gaze
import eyeviewer.pipelines.simulate as ps
from eyeviewer.io.gaze import GazeWriteError, read_bids_physio, write_gaze
from eyeviewer.pipelines.simulate import SimulateError, SimulateRequest, run_simulate
from eyeviewer.sim import Params, Simulator, simulate
from eyeviewer.source_spec import make_source

FORMATS = ("bids", "csv", "asc")


def _req(out, fmt="bids", duration=20.0, seed=4, **kw):
    params = kw.pop("params", Params())
    return SimulateRequest(duration, Path(out), params, make_source("random", params),
                           seed=seed, fmt=fmt, **kw)


def _contents(paths):
    return {p.name: p.read_bytes() for p in paths}


@pytest.mark.parametrize("fmt", FORMATS)
def test_streamed_equals_batch_byte_for_byte(tmp_path, monkeypatch, fmt):
    """Odd block sizes (simulated and written) cannot change a byte."""
    monkeypatch.setattr(ps, "BLOCK_SAMPLES", 3001)
    monkeypatch.setattr(gaze, "BLOCK_ROWS", 4096)
    streamed = run_simulate(_req(tmp_path / "s", fmt))
    rec = simulate(20.0, seed=4)
    batch = write_gaze(rec, tmp_path / "b", fmt=fmt)
    assert [p.name for p in streamed] == [p.name for p in batch]
    assert _contents(streamed) == _contents(batch)


def test_samples_and_events_of_blocks_equal_the_batch_run():
    rec = simulate(30.0, seed=9)
    sim = Simulator(Params(), seed=9)
    blocks, events, since = [], [], 0
    for t in range(1, 31):
        sim.advance_to_ns(t * 10**9)
        blocks.append(sim.pop_samples())
        new = ps._new_events(sim, since, t * 10**9)
        if new:
            since = int(round((new[-1][0] + new[-1][1]) * 1e9))
        events += new
    cols = {k: np.concatenate([b[k] for b in blocks]) for k in rec.samples.cols}
    for k, v in rec.samples.cols.items():
        np.testing.assert_array_equal(cols[k], v, err_msg=k)
    final = sim.events(30.0)
    assert final == rec.events
    assert events == final[:len(events)] and len(events) >= len(final) - 3


@pytest.mark.parametrize("fmt", FORMATS)
def test_same_seed_same_bytes_other_seed_other_bytes(tmp_path, fmt):
    a = _contents(run_simulate(_req(tmp_path / "a", fmt, duration=5)))
    b = _contents(run_simulate(_req(tmp_path / "b", fmt, duration=5)))
    c = _contents(run_simulate(_req(tmp_path / "c", fmt, duration=5, seed=5)))
    assert a == b
    first = next(iter(a))
    assert a[first] != c[first]


def test_gzip_is_one_member_any_reader_reads(tmp_path):
    paths = run_simulate(_req(tmp_path, "bids", duration=8))
    raw = paths[0].read_bytes()
    assert raw[:2] == b"\x1f\x8b" and raw.count(b"\x1f\x8b\x08") >= 1
    text = gzip.decompress(raw)
    assert text.endswith(b"\n") and text.count(b"\n") == len(simulate(8.0, seed=4))
    import zlib
    d = zlib.decompressobj(wbits=31)
    assert d.decompress(raw) == text and d.eof and d.unused_data == b""   # a single member
    cols, side = read_bids_physio(paths[0])
    assert side["EyeviewerSeed"] == 4 and cols["timestamp"].size == text.count(b"\n")


def test_existing_outputs_are_refused_unless_overwrite(tmp_path):
    out = tmp_path / "o"
    paths = run_simulate(_req(out, duration=2))
    before = _contents(paths)
    with pytest.raises(SimulateError, match=r"exists \(and 3 more\); give --overwrite"):
        run_simulate(_req(out, duration=3, seed=8))
    assert _contents(paths) == before
    run_simulate(_req(out, duration=3, seed=8, overwrite=True))
    assert _contents(paths) != before
    # another format's files do not block this one
    run_simulate(_req(out, "csv", duration=2))


def test_bad_subject_is_refused_with_the_reason(tmp_path):
    for bad in ("a/b c", "sub-01", "", "ü1"):
        with pytest.raises(SimulateError, match="letters and digits only"):
            run_simulate(_req(tmp_path / "o", subject=bad))
    assert not (tmp_path / "o").exists()


def test_a_run_the_disk_cannot_hold_is_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(ps, "_free_bytes", lambda folder: 1000)
    with pytest.raises(SimulateError, match="GB are free; shorten --duration"):
        run_simulate(_req(tmp_path / "o", duration=60))
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("error", [KeyboardInterrupt, OSError(28, "No space left on device")])
def test_failure_midway_leaves_nothing(tmp_path, monkeypatch, fmt, error):
    monkeypatch.setattr(ps, "BLOCK_SAMPLES", 2000)
    keep = tmp_path / "keep"
    keep.mkdir()
    (keep / "mine.txt").write_text("mine")
    calls = {"n": 0}

    def progress(done_s):
        calls["n"] += 1
        if calls["n"] == 3:
            raise error
    with pytest.raises((KeyboardInterrupt, GazeWriteError)):
        run_simulate(_req(keep, fmt, duration=20), progress)
    assert calls["n"] == 3
    assert sorted(p.name for p in keep.iterdir()) == ["mine.txt"]   # no staging folder
    fresh = tmp_path / "fresh"
    calls["n"] = 0
    with pytest.raises((KeyboardInterrupt, GazeWriteError)):
        run_simulate(_req(fresh, fmt, duration=20), progress)
    assert not fresh.exists()


def test_progress_reaches_the_duration(tmp_path):
    seen = []
    run_simulate(_req(tmp_path, duration=7.5), seen.append)
    assert seen == sorted(seen) and seen[-1] == pytest.approx(7.5)


@pytest.mark.parametrize("fmt,names", [
    ("bids", ["eye_physio.tsv.gz", "eye_physio.json", "eye_physioevents.tsv.gz",
              "eye_physioevents.json"]),
    ("csv", ["eye_gaze.csv", "eye_events.csv"]),
    ("asc", ["eye.asc"]),
])
def test_write_gaze_named_after_a_stem(tmp_path, fmt, names):
    rec = simulate(2.0, seed=1)
    paths = write_gaze(rec, tmp_path, fmt=fmt, stem="eye")
    assert [p.name for p in paths] == names
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(names)


@pytest.mark.parametrize("threads", [0, 1, 3])
def test_bytes_do_not_depend_on_the_writer_threads(tmp_path, threads):
    rec = simulate(6.0, seed=2)
    meta = gaze.GazeMeta.of(rec)
    ref = write_gaze(rec, tmp_path / "ref")
    with gaze.GazeStream(tmp_path / "t", "bids", meta, threads=threads) as gs:
        gs.write(rec.samples)
        paths = gs.finish(rec.events)
    assert _contents(paths) == _contents(ref)
