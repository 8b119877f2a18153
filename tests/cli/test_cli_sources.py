"""``--source`` on the command line, in-process: one line, exit 2, a close match."""

from __future__ import annotations

import pytest

from eyeviewer import cli


def _run(capsys, *argv):
    rc = cli.main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.mark.parametrize("spec, close", [("randm", "random"), ("readng", "reading")])
def test_misspelt_source_exit_2_with_a_suggestion(tmp_path, capsys, spec, close):
    rc, out, err = _run(capsys, "simulate", "--duration", "1", "--out", str(tmp_path / "o"),
                        "--source", spec)
    assert rc == 2 and out == ""
    assert err.strip().splitlines() == [
        f"eyeviewer: error: --source {spec!r} is not allowed (did you mean {close!r}?); "
        "allowed: interactive, calibration, reading, random, freeview, script:FILE, "
        "recorded:FILE"]
    assert not (tmp_path / "o").exists()


def test_binary_recorded_file_exit_2_in_one_printable_line(tmp_path, capsys):
    f = tmp_path / "photo.csv"
    f.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR" + bytes(range(256)) * 8)
    rc, out, err = _run(capsys, "simulate", "--duration", "1", "--out", str(tmp_path / "o"),
                        "--source", f"recorded:{f}")
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].isprintable() and "is binary, not text" in lines[0]


def test_recorded_option_typo_names_the_option(tmp_path, capsys):
    rc, _, err = _run(capsys, "simulate", "--duration", "1", "--out", str(tmp_path / "o"),
                      "--source", f"recorded:{tmp_path / 'g.csv'},velocty=40")
    assert rc == 2
    assert "option 'velocty=40' is not allowed (did you mean 'velocity='?)" in err


def test_script_source_from_the_command_line(tmp_path, capsys):
    f = tmp_path / "s.csv"
    f.write_text("x_deg,y_deg,duration_s\n0,0,0.3\n5,0,0.3\n")
    rc, out, err = _run(capsys, "simulate", "--duration", "1", "--out", str(tmp_path / "o"),
                        "--format", "csv", "--source", f"script:{f}", "--no-tracker-noise")
    assert rc == 0, err
    import numpy as np
    path = out.strip().splitlines()[0]
    data = np.genfromtxt(path, delimiter=",", names=True, dtype=None, encoding="utf-8")
    assert set(np.unique(data["x_target"])) == {0.0, 5.0}
