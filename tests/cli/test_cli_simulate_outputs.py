"""`eyeviewer simulate` in-process: outputs never replaced silently, no bar off a terminal."""

from eyeviewer import cli


def test_existing_files_are_refused_then_replaced_with_overwrite(capsys, tmp_path):
    argv = ["simulate", "--duration", "2", "--out", str(tmp_path)]
    assert cli.main(argv) == 0
    out = capsys.readouterr()
    paths = out.out.split()
    assert len(paths) == 4 and out.err == ""          # no progress bar off a terminal
    first = {p: open(p, "rb").read() for p in paths}
    assert cli.main(argv + ["--seed", "7"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "exists" in err[0] and "--overwrite" in err[0]
    assert {p: open(p, "rb").read() for p in paths} == first
    assert cli.main(argv + ["--seed", "7", "--overwrite"]) == 0
    assert {p: open(p, "rb").read() for p in capsys.readouterr().out.split()} != first


def test_subject_label_is_checked(capsys, tmp_path):
    assert cli.main(["simulate", "--duration", "1", "--out", str(tmp_path / "o"),
                     "--subject", "a/b c"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == ("eyeviewer: error: --subject 'a/b c': subject label 'a/b c' is not "
                   "allowed: BIDS labels are letters and digits only (A-Z, a-z, 0-9), "
                   "e.g. 01 or pilot3")
    assert not (tmp_path / "o").exists()
    assert cli.main(["simulate", "--duration", "1", "--out", str(tmp_path / "o"),
                     "--subject", "pilot3"]) == 0
    assert all("sub-pilot3_" in p for p in capsys.readouterr().out.split())


def test_progress_bar_only_on_a_terminal(monkeypatch, capsys):
    import sys
    update, close = cli._progress_bar(10.0, "simulate")
    assert update is None                       # capsys' stderr is not a terminal
    close()
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    update, close = cli._progress_bar(10.0, "simulate")
    assert update is not None
    update(5.0)
    update(10.0)
    close()
    assert "simulate" in capsys.readouterr().err
