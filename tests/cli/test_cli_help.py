"""The help teaches: descriptions, examples, every option with help and default,
--version, the bundled presets named, and close-match suggestions for typos.

In-process (``cli.main`` with capsys); argparse's --help and --version exit 0.
"""

import argparse

import pytest

import eyeviewer
from eyeviewer import cli
from eyeviewer.io.presets import bundled

COMMANDS = ("simulate", "export", "view", "stimuli", "fit", "presets")


def _help(capsys, *argv):
    with pytest.raises(SystemExit) as e:
        cli.main(list(argv))
    assert e.value.code == 0
    return capsys.readouterr().out


def _subparsers():
    parser = cli.build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return parser, action.choices


def test_top_level_help_describes_the_tool(capsys):
    out = _help(capsys, "--help")
    assert "Synthetic eye movements" in out and "interactive viewer starts" in out
    assert cli.__doc__.splitlines()[0] not in out        # not the module docstring
    assert "examples:" in out and "eyeviewer simulate --duration" in out
    for name in COMMANDS:
        assert name in out


def test_version(capsys):
    assert _help(capsys, "--version").strip() == f"eyeviewer {eyeviewer.__version__}"


@pytest.mark.parametrize("name", COMMANDS)
def test_every_command_has_a_description_and_examples(capsys, name):
    out = _help(capsys, name, "--help")
    sub = _subparsers()[1][name]
    assert sub.description and len(sub.description) > 40
    assert "example" in out and f"eyeviewer {'' if name == 'presets' else name}" in out


@pytest.mark.parametrize("name", COMMANDS)
def test_every_option_has_help_and_states_its_default(capsys, name):
    sub = _subparsers()[1][name]
    out = " ".join(_help(capsys, name, "--help").split())
    for action in sub._actions:
        if not action.option_strings or action.help == argparse.SUPPRESS:
            continue
        flag = action.option_strings[-1]
        assert action.help, f"{name} {flag} has no help"
        default = action.default
        if default in (None, False, argparse.SUPPRESS) or flag in ("--help", "-h"):
            continue
        shown = "x".join(map(str, default)) if isinstance(default, tuple) else str(default)
        assert f"default: {shown}" in out, f"{name} {flag}: default {shown} not in the help"


def test_model_options_show_the_model_defaults_and_the_default_source(capsys):
    out = " ".join(_help(capsys, "simulate", "--help").split())
    assert "jitter spectral exponent, 0 to 2 [0.6]" in out
    assert "(default: random;" in out
    view = " ".join(_help(capsys, "view", "--help").split())
    assert "(default: interactive;" in view


def test_preset_help_names_the_bundled_presets(capsys):
    out = " ".join(_help(capsys, "simulate", "--help").split())
    names = list(bundled())
    assert names and all(n in out for n in names)


def _error(capsys, *argv):
    assert cli.main(list(argv)) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


@pytest.mark.parametrize("argv,needle", [
    (["simulat"], "'simulat' is not allowed; allowed: simulate, export, view, stimuli, fit, "
                  "presets; did you mean 'simulate'?"),
    (["simulate", "--duration", "1", "--out", "x", "--durration", "2"],
     "unrecognized arguments: --durration 2; did you mean '--duration'?"),
    (["simulate", "--duration", "1", "--out", "x", "--format", "bidss"],
     "did you mean 'bids'?"),
    (["simulate", "--duration", "1", "--out", "x", "--preset", "humna"],
     "--preset humna: no such file or bundled preset; did you mean 'human'?"),
    (["export", "--duration", "1", "--out", "x.mp4", "--size", "-640x360"],
     "argument --size: -640x360 is out of range; allowed: 16 to 8192 pixels each way"),
    (["export", "--duration", "1", "--out", "x.mp4", "--size", "640"],
     "argument --size: '640' is not WxH, e.g. 1280x720"),
    (["simulate", "--duration", "-5", "--out", "x"], "--duration: -5 is out of range"),
])
def test_typos_and_bad_values_get_one_clear_line(capsys, tmp_path, monkeypatch, argv, needle):
    monkeypatch.chdir(tmp_path)
    line = _error(capsys, *argv)
    assert needle in line, line
    assert not any(tmp_path.iterdir())


def test_no_suggestion_when_nothing_is_close(capsys):
    line = _error(capsys, "simulate", "--duration", "1", "--out", "x", "--zzzz")
    assert "unrecognized arguments: --zzzz" in line and "did you mean" not in line


def test_presets_lists_every_bundled_preset(capsys):
    assert cli.main(["presets"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in out] == list(bundled())
