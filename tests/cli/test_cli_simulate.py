"""`eyeviewer simulate`: BIDS / CSV output, and bad input (exit 2, one line, no output)."""

import gzip
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from eyeviewer.cli import main
from eyeviewer.io.gaze import read_bids_physio
from eyeviewer.sim import COLUMNS, Params, Simulator, simulate


def run_cli(*args, cwd=None):
    r = subprocess.run([sys.executable, "-m", "eyeviewer.cli", *args], capture_output=True,
                       text=True, cwd=cwd)
    return r.returncode, r.stdout, r.stderr


def test_simulate_writes_bids_physio(tmp_path):
    out = tmp_path / "gaze"
    assert main(["simulate", "--duration", "10", "--out", str(out), "--seed", "3",
                 "--source", "calibration", "--alpha", "1.0"]) == 0
    stem = "sub-01_task-calibration_recording-eye1"
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted([f"{stem}_physio.tsv.gz", f"{stem}_physio.json",
                            f"{stem}_physioevents.tsv.gz", f"{stem}_physioevents.json"])
    side = json.loads((out / f"{stem}_physio.json").read_text())
    assert side["SamplingFrequency"] == 1000.0 and side["PhysioType"] == "eyetrack"
    assert side["Columns"] == list(COLUMNS) and side["StartTime"] == 0.0
    assert side["EyeviewerSeed"] == 3 and side["EyeviewerParameters"]["jitter"]["alpha"] == 1.0
    assert side["x_coordinate"]["Units"] == "deg" and side["pupil_size"]["Units"] == "mm"
    cols, _ = read_bids_physio(out / f"{stem}_physio.tsv.gz")
    rec = simulate(10.0, seed=3, params=Params().replace(**{"jitter.alpha": 1.0}),
                   source=__import__("eyeviewer.sim", fromlist=["x"]).CalibrationSource())
    ref = rec.to_columns()
    np.testing.assert_allclose(cols["timestamp"], ref["timestamp"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(cols["x_coordinate"], ref["x_coordinate"], rtol=0, atol=1e-6)
    np.testing.assert_array_equal(cols["label"], ref["label"])
    with gzip.open(out / f"{stem}_physioevents.tsv.gz", "rt") as fh:
        rows = [line.split("\t") for line in fh.read().splitlines()]
    assert [r[2] for r in rows] == [e[2] for e in rec.events]
    with gzip.open(out / f"{stem}_physio.tsv.gz", "rt") as fh:
        first = fh.readline().split("\t")
    assert len(first) == len(COLUMNS) and first[0] == "0.000000000"   # no header


def test_simulate_csv(tmp_path):
    assert main(["simulate", "--duration", "2", "--out", str(tmp_path), "--format", "csv",
                 "--no-tracker-noise", "--no-blinks"]) == 0
    f = next(tmp_path.glob("*_gaze.csv"))
    lines = f.read_text().splitlines()
    assert lines[0] == ",".join(COLUMNS)
    data = np.genfromtxt(f, delimiter=",", skip_header=1, usecols=range(9))
    np.testing.assert_allclose(data[:, 1], data[:, 4], atol=1e-12)   # no tracker noise


@pytest.mark.parametrize("args,needle", [
    (["--alpha", "nan"], "--alpha nan is out of range; allowed: 0 to 2"),
    (["--alpha", "3"], "--alpha 3 is out of range; allowed: 0 to 2"),
    (["--f0", "-1"], "--f0 -1 is out of range"),
    (["--rate", "0"], "--rate 0 is out of range; allowed: 1 to 10000 Hz"),
    (["--sigma", "abc"], "--sigma: 'abc' is not a number"),
    (["--duration", "0"], "--duration: 0 is out of range"),
    (["--duration", "inf"], "--duration: inf is out of range"),
    (["--source", "spiral"], "--source 'spiral' is not allowed"),
    (["--source", "script:missing.csv"], "cannot read script file"),
    (["--preset", "missing.toml"], "--preset missing.toml: no such file or bundled preset"),
    (["--preset", "humn"], "did you mean 'human'?"),
    (["--format", "xls"], "--format: 'xls' is not allowed; allowed: bids, csv, asc"),
    (["--subject", "a/b c"], "--subject 'a/b c': subject label 'a/b c' is not allowed"),
    (["--subject", ""], "BIDS labels are letters and digits only"),
    (["--source", "interactive"], "needs the viewer"),
    (["--seed", "-1"], "--seed: -1 is out of range; allowed: 0 to"),
    (["--seed", "x"], "--seed: 'x' is not a whole number"),
    (["--rate", "2000"], "sampling.period_sd_ms = 0.5 is too large"),
])
def test_bad_input_exits_2_with_one_line(tmp_path, args, needle):
    out = tmp_path / "never"
    base = ["simulate", "--duration", "1", "--out", str(out)]
    if args[0] == "--duration":
        base = ["simulate", "--out", str(out)]
    code, stdout, stderr = run_cli(*base, *args, cwd=tmp_path)
    assert code == 2
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert needle in lines[0]
    assert "Traceback" not in stderr
    assert not out.exists()


def test_bad_preset_content(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[jitter]\nalpha = 7\n")
    code, _, err = run_cli("simulate", "--duration", "1", "--out", str(tmp_path / "o"),
                           "--preset", str(bad))
    assert code == 2 and "jitter.alpha = 7" in err and "allowed: 0 to 2" in err
    bad.write_text("[jitter\n")
    code, _, err = run_cli("simulate", "--duration", "1", "--out", str(tmp_path / "o"),
                           "--preset", str(bad))
    assert code == 2 and "not valid TOML" in err and len(err.strip().splitlines()) == 1


def test_unwritable_output_leaves_nothing(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code, _, err = run_cli("simulate", "--duration", "1", "--out", str(blocker))
    assert code == 2 and "is not a folder" in err and len(err.strip().splitlines()) == 1
    assert blocker.read_text() == "x"
    if os.geteuid() != 0:   # root can write anywhere
        ro = tmp_path / "ro"
        ro.mkdir(mode=0o500)
        code, _, err = run_cli("simulate", "--duration", "1", "--out", str(ro / "x"))
        assert code == 2


def test_failure_while_writing_leaves_no_partial_files(tmp_path, monkeypatch):
    import eyeviewer.io.gaze as gaze

    def boom(*a, **k):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(gaze, "physio_sidecar", boom)
    out = tmp_path / "o"
    code = main(["simulate", "--duration", "1", "--out", str(out)])
    assert code == 2
    assert not out.exists()
    existing = tmp_path / "keep"
    existing.mkdir()
    (existing / "mine.txt").write_text("keep")
    assert main(["simulate", "--duration", "1", "--out", str(existing)]) == 2
    assert sorted(p.name for p in existing.iterdir()) == ["mine.txt"]


@pytest.mark.parametrize("content,needle", [
    (b"\xff\xfe\x00garbage", "not a UTF-8 text"),
    (b"[jitter]\nalpha = 1" + b"0" * 400 + b"\n", "jitter.alpha"),
])
def test_unreadable_preset_content(tmp_path, content, needle):
    f = tmp_path / "p.toml"
    f.write_bytes(content)
    code, _, err = run_cli("simulate", "--duration", "1", "--out", str(tmp_path / "o"),
                           "--preset", str(f))
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1
    assert "Traceback" not in err


def test_binary_script_file(tmp_path):
    f = tmp_path / "s.csv"
    f.write_bytes(b"\xff\xfe\x00\x01")
    code, _, err = run_cli("simulate", "--duration", "1", "--out", str(tmp_path / "o"),
                           "--source", f"script:{f}")
    assert code == 2 and "not UTF-8 text" in err and "Traceback" not in err


def test_script_with_a_byte_order_mark(tmp_path):
    from eyeviewer.io.scripts import read_script
    f = tmp_path / "s.csv"
    f.write_bytes("\ufeff1,2\n5,5\n".encode("utf-8"))
    assert [(p.x_deg, p.y_deg) for p in read_script(f)] == [(1.0, 2.0), (5.0, 5.0)]


def test_default_seed_gives_a_first_export_with_saccades_and_blinks():
    """The default ``eyeviewer export --duration 5`` (30 frames/s) must show what the
    model does: fixations with jitter, saccades between look points, blinks and pupil
    unrest, in the frames themselves (not only between them)."""
    from eyeviewer.cli import DEFAULT_SEED, build_parser
    from eyeviewer.io import video
    args = build_parser().parse_args(["export", "--duration", "5", "--out", "eye.mp4"])
    assert args.seed == DEFAULT_SEED
    sim = Simulator(Params(), seed=args.seed)
    states = list(video.iter_states(sim, video.frame_count(5.0, 30), 30))
    labels = [s.label for s in states]
    onsets = {k: sum(1 for a, b in zip(labels, labels[1:]) if b == k != a)
              for k in ("saccade", "blink")}
    assert onsets["saccade"] >= 1 and onsets["blink"] >= 1, onsets
    assert len({(s.target_x_deg, s.target_y_deg) for s in states}) >= 2   # look points
    pupil = np.array([s.pupil_mm for s in states])
    assert np.ptp(pupil) > 0.05                                            # unrest (mm)
    fix = [s for s in states if s.label == "fixation"]
    assert np.std([s.x_deg - s.target_x_deg for s in fix]) > 0.0           # jitter
