"""One error hierarchy: every error class says its exit status, keeps the builtin
base callers catch, and ``cli.main`` alone prints it in one line."""

from __future__ import annotations

import os
import signal
from typing import Any

import pytest

from eyeviewer import errors, interrupts


def _classes() -> dict[str, tuple[type, int, tuple[type, ...]]]:
    from eyeviewer.cli import CLIError
    from eyeviewer.fit.api import FitError
    from eyeviewer.io.atomic import OutputError
    from eyeviewer.io.gaze import GazeWriteError
    from eyeviewer.io.presets import PresetError
    from eyeviewer.io.recordings import RecordingError
    from eyeviewer.io.video import EncoderError
    from eyeviewer.pipelines.export import ExportError
    from eyeviewer.pipelines.fit import FitOutputError
    from eyeviewer.pipelines.stimuli import StimuliError
    from eyeviewer.render.resources import ResourceError
    from eyeviewer.sim.detect import DetectionError
    from eyeviewer.sim.params import ParamError
    from eyeviewer.sim.sources import SourceError
    return {  # class, exit status, builtin bases kept
        "ParamError": (ParamError, 2, (ValueError,)),
        "SourceError": (SourceError, 2, (ValueError,)),
        "PresetError": (PresetError, 2, (ValueError,)),
        "RecordingError": (RecordingError, 2, (ValueError,)),
        "DetectionError": (DetectionError, 2, (ValueError,)),
        "StimuliError": (StimuliError, 2, (ValueError,)),
        "FitError": (FitError, 2, (ValueError,)),
        "ExportError": (ExportError, 2, ()),
        "CLIError": (CLIError, 2, ()),
        "OutputError": (OutputError, 2, (OSError,)),
        "GazeWriteError": (GazeWriteError, 2, (OSError,)),
        "FitOutputError": (FitOutputError, 2, (ValueError,)),
        "EncoderError": (EncoderError, 1, ()),
        "ResourceError": (ResourceError, 1, (FileNotFoundError,)),
    }


@pytest.mark.parametrize("name", list(_classes()))
def test_every_error_is_an_eyeviewer_error_with_its_status(name: str) -> None:
    cls, status, builtins = _classes()[name]
    assert issubclass(cls, errors.EyeviewerError)
    assert cls.exit_status == status
    for b in builtins:
        assert issubclass(cls, b)
    assert str(cls("what was wrong")) == "what was wrong"


def test_window_error_is_unavailable() -> None:
    pytest.importorskip("glfw")
    pytest.importorskip("imgui_bundle")
    from eyeviewer.app.window import WindowError
    assert issubclass(WindowError, errors.Unavailable) and issubclass(WindowError, RuntimeError)
    assert WindowError.exit_status == 2


def test_main_prints_one_line_and_the_class_status(monkeypatch: Any, capsys: Any) -> None:
    from eyeviewer import cli

    def boom(args: Any) -> int:
        raise errors.Failed("the job broke\u2014halfway")
    monkeypatch.setattr(cli, "cmd_presets", boom)
    assert cli.main(["presets"]) == 1
    assert capsys.readouterr().err == "eyeviewer presets: error: the job broke\u2014halfway\n"


def test_main_lets_programming_errors_through(monkeypatch: Any) -> None:
    from eyeviewer import cli

    def bug(args: Any) -> int:
        raise ZeroDivisionError("a bug, not a user error")
    monkeypatch.setattr(cli, "cmd_presets", bug)
    with pytest.raises(ZeroDivisionError):
        cli.main(["presets"])


def test_main_restores_the_signal_handlers() -> None:
    from eyeviewer import cli
    before = (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM))
    assert cli.main(["presets"]) == 0
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before


def test_deferred_holds_a_signal_until_the_block_ends() -> None:
    previous = interrupts.install()
    steps = []
    try:
        with pytest.raises(interrupts.Terminated):
            with interrupts.deferred():
                os.kill(os.getpid(), signal.SIGTERM)
                for _ in range(1000):      # bytecodes run: the handler would have fired
                    pass
                steps.append("block ran to its end")
        assert steps == ["block ran to its end"]
        assert interrupts.received() == signal.SIGTERM
        with interrupts.deferred():        # nothing held: nothing raised
            steps.append("quiet")
    finally:
        interrupts.restore(previous)
    assert steps[-1] == "quiet"


def test_stimuli_with_failed_trials_reports_each_and_exits_1(monkeypatch: Any, capsys: Any,
                                                              tmp_path: Any) -> None:
    """cmd_stimuli prints each failed trial and the summary; main's last line and
    status 1 say the job failed part way."""
    import eyeviewer.pipelines.stimuli as stimuli
    from eyeviewer import cli

    def fake(req: Any) -> Any:
        assert req.trials == 3 and req.out == tmp_path / "s"
        return stimuli.StimuliResult(tmp_path / "s" / "manifest.csv", 3, [1, 3], 0, 2,
                                     {2: "EncoderError: disk full"})
    monkeypatch.setattr(stimuli, "run_stimuli", fake)
    assert cli.main(["stimuli", "--trials", "3", "--out", str(tmp_path / "s")]) == 1
    out, err = capsys.readouterr()
    assert out == f"{tmp_path / 's' / 'manifest.csv'}\n"
    assert err.splitlines() == [
        "eyeviewer stimuli: trial 2 failed: EncoderError: disk full",
        "2 of 3 trials complete (0 already done, 2 rendered, 1 failed)",
        "eyeviewer stimuli: error: 1 of 3 trials failed (see above); a rerun redoes them"]


@pytest.mark.parametrize("out", ["", "a\tb"])
def test_stimuli_bad_out_names_exit_2(capsys: Any, out: str) -> None:
    from eyeviewer import cli
    assert cli.main(["stimuli", "--trials", "1", "--out", out]) == 2
    err = capsys.readouterr().err
    assert err.startswith("eyeviewer stimuli: error: --out") and len(err.splitlines()) == 1
