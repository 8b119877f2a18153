"""The ``export`` pipeline without GL (the schematic renderer): outputs never
replaced or mixed silently, gaze files named after the video, file modes, and
the CLI's one-line refusals."""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import Any

import pytest
from _schematic import FailingRenderer, SchematicRenderer

from eyeviewer.cli import main
from eyeviewer.errors import OutputRefused, Unavailable
from eyeviewer.io.atomic import OutputError
from eyeviewer.pipelines.export import (
    EXPORT_ENV,
    ExportError,
    ExportRequest,
    parse_output,
    run_export,
)
from eyeviewer.sim import Params
from eyeviewer.source_spec import make_source

GAZE = ("_physio.tsv.gz", "_physio.json", "_physioevents.tsv.gz", "_physioevents.json")


@pytest.fixture(autouse=True)
def _own_environment(monkeypatch: Any) -> None:
    for key in EXPORT_ENV:            # run_export sets them in os.environ
        monkeypatch.delenv(key, raising=False)


def _req(out: str, **kw: Any) -> ExportRequest:
    path, kind = parse_output(out)
    base: dict[str, Any] = dict(out=path, kind=kind, duration_s=0.5, fps=10, size=(64, 36),
                                params=Params(), source=make_source("random"), seed=3,
                                renderer_factory=SchematicRenderer)
    base.update(kw)
    return ExportRequest(**base)


def _names(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_gaze_files_are_named_after_the_video(tmp_path: Path) -> None:
    """Two exports into one folder keep their own gaze data (eye.mp4 -> eye_physio...)."""
    a = run_export(_req(str(tmp_path / "eye.mp4"), gaze=True))
    b = run_export(_req(str(tmp_path / "other.mp4"), gaze=True, seed=4))
    assert [p.name for p in a.files] == ["eye.mp4", *(f"eye{s}" for s in GAZE)]
    assert [p.name for p in b.files] == ["other.mp4", *(f"other{s}" for s in GAZE)]
    assert _names(tmp_path) == sorted(p.name for p in a.files + b.files)
    assert (tmp_path / "eye_physio.tsv.gz").read_bytes() != \
        (tmp_path / "other_physio.tsv.gz").read_bytes()


def test_frames_folder_gaze_goes_beside_the_folder(tmp_path: Path) -> None:
    res = run_export(_req(f"{tmp_path}/frames/", gaze=True))
    assert _names(tmp_path / "frames") == [f"frame_{k:06d}.png" for k in range(5)]
    assert _names(tmp_path) == sorted(["frames", *(f"frames{s}" for s in GAZE)])
    assert res.files[0] == tmp_path / "frames"


def test_existing_video_is_refused_unless_overwrite(tmp_path: Path) -> None:
    out = tmp_path / "eye.mp4"
    out.write_bytes(b"precious")
    with pytest.raises(OutputError, match=f"{out} exists; give --overwrite to replace it"):
        run_export(_req(str(out)))
    assert out.read_bytes() == b"precious" and _names(tmp_path) == ["eye.mp4"]
    run_export(_req(str(out), overwrite=True))
    assert out.read_bytes()[4:8] == b"ftyp"          # an MP4 now


def test_existing_gaze_files_are_refused_before_rendering(tmp_path: Path) -> None:
    (tmp_path / "eye_physioevents.json").write_text("{}")
    with pytest.raises(OutputError, match="eye_physioevents.json exists .*--overwrite"):
        run_export(_req(str(tmp_path / "eye.mp4"), gaze=True))
    assert _names(tmp_path) == ["eye_physioevents.json"]     # no video either
    run_export(_req(str(tmp_path / "eye.mp4"), gaze=True, overwrite=True))
    assert (tmp_path / "eye_physioevents.json").read_text() != "{}"


def test_non_empty_frames_folder_is_refused_and_overwrite_drops_stale_frames(
        tmp_path: Path) -> None:
    frames = tmp_path / "frames"
    run_export(_req(f"{frames}/", duration_s=0.5))             # 5 frames
    with pytest.raises(OutputError, match="is not empty; give --overwrite"):
        run_export(_req(f"{frames}/", duration_s=0.2))
    (frames / "notes.txt").write_text("mine")
    run_export(_req(f"{frames}/", duration_s=0.2, overwrite=True))   # 2 frames
    assert _names(frames) == ["frame_000000.png", "frame_000001.png", "notes.txt"]


def test_files_get_the_umask_mode(tmp_path: Path) -> None:
    old = os.umask(0o027)
    try:
        run_export(_req(str(tmp_path / "eye.mp4"), gaze=True))
        run_export(_req(f"{tmp_path}/frames/", duration_s=0.1))
    finally:
        os.umask(old)
    files = [p for p in tmp_path.rglob("*") if p.is_file()]
    assert len(files) == 6
    assert {p.name: oct(stat.S_IMODE(p.stat().st_mode)) for p in files} == {
        p.name: oct(0o640) for p in files}


def test_no_gl_context_is_unavailable_in_one_line(tmp_path: Path) -> None:
    with pytest.raises(Unavailable) as e:
        run_export(_req(str(tmp_path / "eye.mp4"), renderer_factory=FailingRenderer))
    assert str(e.value) == ("cannot create an off-screen OpenGL context (EGL): "
                            "eglInitialize failed")
    assert e.value.exit_status == 2 and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("out, why", [
    ("", "--out is empty; give FILE.mp4, or DIR/ for PNG frames"),
    ("  ", "--out is empty"),
    ("eye\nfake.mp4", "contains a control character"),
    ("x" * 300 + ".mp4", "bytes long; allowed: up to 255"),
    ("eye.avi", "unknown output type '.avi'"),
])
def test_bad_output_names_are_refused(out: str, why: str) -> None:
    with pytest.raises(ExportError, match=why.replace("(", r"\(").replace(")", r"\)")):
        parse_output(out)


@pytest.mark.parametrize("args, why", [
    (["--out", ""], "eyeviewer export: error: --out is empty"),
    (["--out", "EXISTING"], "exists; give --overwrite to replace it"),
    (["--out", "FRAMES/"], "is not empty; give --overwrite"),
])
def test_cli_refuses_in_one_line_with_status_2(tmp_path: Path, capsys: Any, args: list[str],
                                               why: str) -> None:
    (tmp_path / "old.mp4").write_bytes(b"x")
    (tmp_path / "frames").mkdir()
    (tmp_path / "frames" / "frame_000000.png").write_bytes(b"x")
    args = [a.replace("EXISTING", str(tmp_path / "old.mp4"))
            .replace("FRAMES", str(tmp_path / "frames")) for a in args]
    before = _names(tmp_path)
    assert main(["export", "--duration", "0.2", "--size", "64x36", *args]) == 2
    err = capsys.readouterr().err
    assert why in err and len(err.strip().splitlines()) == 1, err
    assert _names(tmp_path) == before and (tmp_path / "old.mp4").read_bytes() == b"x"


def test_errors_carry_their_exit_status() -> None:
    assert issubclass(OutputError, OutputRefused) and issubclass(OutputError, OSError)
    assert OutputError("x").exit_status == 2
    from eyeviewer.io.video import EncoderError
    assert EncoderError("x").exit_status == 1
