"""The ``eyeviewer`` command: parses, validates, and calls the layers.

Bad input exits with status 2 and one line on stderr naming the option, the
value and what is allowed (no traceback, no partial output).
"""

from __future__ import annotations

# Only the standard library at import time: main() installs the signal handlers
# before anything heavy loads (an interrupt during start-up exits cleanly too).
import argparse
import math
import os
import signal
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, NoReturn, Sequence

from .errors import BadInput, EyeviewerError, Failed

if TYPE_CHECKING:
    from .sim.params import Params
    from .sim.sources import LookPointSource


class CLIError(BadInput):
    """Bad input: reported as one line, exit status 2."""

    def __init__(self, message: str, prog: str = "eyeviewer") -> None:
        super().__init__(message)
        self.prog = prog


def _did_you_mean(word: str, choices: Sequence[str]) -> str:
    """``"; did you mean 'x'?"`` for the closest of ``choices`` (difflib), or ""."""
    import difflib
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


def _wrap(text: str) -> str:
    """A paragraph wrapped for the help (descriptions are printed as written)."""
    import textwrap
    return textwrap.fill(" ".join(text.split()), 79)


class _Formatter(argparse.RawDescriptionHelpFormatter):
    """Descriptions and epilogs as written; each option's default appended to its
    help unless the help already states it (or there is none to state)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if ("%(default)" in text or "default" in text.lower() or default is None
                or default is False or default is argparse.SUPPRESS or not action.option_strings):
            return text
        return text + " (default: %(default)s)"


class _Parser(argparse.ArgumentParser):
    """One-line errors (status 2) with close-match suggestions for typos."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", _Formatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:  # one line, status 2
        import re
        m = re.match(r"argument (\S+): invalid choice: '([^']*)' \(choose from (.*)\)$", message)
        if m:
            choices = re.findall(r"'([^']*)'", m.group(3))
            message = (f"argument {m.group(1)}: {m.group(2)!r} is not allowed; allowed: "
                       f"{', '.join(choices)}{_did_you_mean(m.group(2), choices)}")
        raise CLIError(message, self.prog)

    def _value_options(self) -> set[str]:
        return {o for a in self._actions if a.nargs is None and a.option_strings
                for o in a.option_strings}

    def parse_known_args(self, args: Any = None, namespace: Any = None) -> Any:
        # ``--size -640x360``: argparse takes the value for an option and says
        # "expected one argument"; joined as ``--size=-640x360`` it reaches the
        # option's own check, which says what is allowed.
        import re
        args = list(sys.argv[1:] if args is None else args)
        takes = self._value_options()
        out: list[str] = []
        i = 0
        while i < len(args):
            tok = args[i]
            if (tok in takes and i + 1 < len(args)
                    and re.match(r"^-[0-9.]", args[i + 1]) and args[i + 1] not in takes):
                out.append(f"{tok}={args[i + 1]}")
                i += 2
                continue
            out.append(tok)
            i += 1
        ns, extras = super().parse_known_args(out, namespace)
        return ns, extras

    def parse_args(self, args: Any = None, namespace: Any = None) -> Any:
        ns, extras = self.parse_known_args(args, namespace)
        if extras:
            sub = self._command_parser(ns)
            opts = [o for a in sub._actions for o in a.option_strings] if sub else []
            word = next((e for e in extras if e.startswith("-")), extras[0])
            hint = _did_you_mean(word.split("=")[0], opts) if word.startswith("-") else ""
            raise CLIError(f"unrecognized arguments: {' '.join(extras)}{hint}",
                           sub.prog if sub else self.prog)
        return ns

    def _command_parser(self, ns: argparse.Namespace) -> "argparse.ArgumentParser | None":
        for a in self._actions:
            if isinstance(a, argparse._SubParsersAction):
                return a.choices.get(getattr(ns, "command", None) or "")
        return self


#: CLI option -> dotted model parameter.
OPTION_PARAMS: dict[str, str] = {
    "alpha": "jitter.alpha",
    "f0": "jitter.f0_hz",
    "sigma": "jitter.sigma_deg",
    "rate": "sampling.rate_hz",
    "tracker_sigma": "tracker.sigma_deg",
    "jitter": "jitter.enabled",
    "tracker_noise": "tracker.enabled",
    "blinks": "blink.enabled",
}


def _number(text: str) -> float:
    """argparse type: a float (NaN and inf pass through to the range check)."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None


def _allowed(dotted: str) -> str:
    from .sim.params import field_info
    info = field_info(dotted)
    lo, hi = info["range"]
    return f"{lo:g} to {hi:g} {info['unit']}".rstrip()


#: the seed when none is given.  Every seed is a draw from the same statistics;
#: under them a 5 s clip holds no saccade for 19 % of seeds and no blink for 20 %
#: (README).  Seed 1's first 5 s have two of each, so a newcomer's first
#: ``eyeviewer export --duration 5`` shows what the model does
#: (tests/cli/test_cli_simulate.py checks it).
DEFAULT_SEED = 1


def _model_default(dotted: str) -> str:
    from .sim.params import Params
    group, _, name = dotted.partition(".")
    value = getattr(getattr(Params(), group), name)
    return "on" if value is True else "off" if value is False else f"{value:g}"


def add_model_options(p: argparse.ArgumentParser, default_source: str = "random") -> None:
    """The shared model options of every command (ARCHITECTURE.md)."""
    from .io.presets import bundled
    from .source_spec import SOURCE_NAMES
    g = p.add_argument_group(
        "model", _wrap("Parameters not given keep the preset's value (or the model's "
                       "default, shown in brackets)."))
    g.add_argument("--seed", type=_int_range(0, 2 ** 63 - 1), default=DEFAULT_SEED,
                   help="seed of every random stream: the same seed gives the same output "
                        "(default: %(default)s)")
    g.add_argument("--preset", metavar="NAME|FILE.toml",
                   help="parameters from a bundled preset (" + ", ".join(bundled()) +
                        "; `eyeviewer presets` describes them) or from a TOML file")
    g.add_argument("--source", default=None, metavar="SPEC",
                   help=f"look points: {' | '.join(SOURCE_NAMES)} (default: {default_source}; "
                        "freeview when the preset enables free viewing)")
    g.add_argument("--alpha", type=_number,
                   help=f"jitter spectral exponent, {_allowed('jitter.alpha')} "
                        f"[{_model_default('jitter.alpha')}]")
    g.add_argument("--f0", type=_number,
                   help=f"jitter unity-gain frequency, {_allowed('jitter.f0_hz')} "
                        f"[{_model_default('jitter.f0_hz')}]")
    g.add_argument("--sigma", type=_number,
                   help=f"jitter white-noise SD, {_allowed('jitter.sigma_deg')} "
                        f"[{_model_default('jitter.sigma_deg')}]")
    g.add_argument("--tracker-sigma", type=_number,
                   help=f"tracker noise SD, {_allowed('tracker.sigma_deg')} "
                        f"[{_model_default('tracker.sigma_deg')}]")
    g.add_argument("--rate", type=_number,
                   help=f"sampling rate, {_allowed('sampling.rate_hz')} "
                        f"[{_model_default('sampling.rate_hz')}]")
    g.add_argument("--jitter", action=argparse.BooleanOptionalAction, default=None,
                   help=f"fixational jitter on/off [{_model_default('jitter.enabled')}]")
    g.add_argument("--tracker-noise", action=argparse.BooleanOptionalAction, default=None,
                   help=f"eye-tracker noise on/off [{_model_default('tracker.enabled')}]")
    g.add_argument("--blinks", action=argparse.BooleanOptionalAction, default=None,
                   help=f"blinks on/off [{_model_default('blink.enabled')}]")


def model_from_args(args: argparse.Namespace, default_source: str = "random",
                    headless: bool = True) -> tuple[Params, LookPointSource]:
    """Params and source from the shared options; CLIError on bad input.

    ``headless`` commands (everything but the viewer) refuse the interactive source.
    """
    from .sim.params import ParamError, Params, field_info, in_range
    from .sim.sources import SourceError
    from .source_spec import make_source
    params = Params()
    if args.preset:
        from .io.presets import PresetError, load_preset
        try:
            params = load_preset(args.preset)
        except PresetError as e:
            raise CLIError(f"--preset {args.preset}: {e}") from None
    for opt, dotted in OPTION_PARAMS.items():
        value = getattr(args, opt, None)
        if value is None:
            continue
        flag = "--" + opt.replace("_", "-")
        rng = field_info(dotted).get("range")
        if rng is not None and not in_range(value, *rng):
            raise CLIError(f"{flag} {value:g} is out of range; allowed: {_allowed(dotted)}")
        try:
            params = params.replace(**{dotted: value})
        except ParamError as e:        # a cross-field check (e.g. with the preset)
            raise CLIError(f"{flag} {value:g}: {e}") from None
    try:
        spec = args.source or default_source
        if args.source is None and spec == "random" and params.freeview.enabled:
            spec = "freeview"        # the preset asks for free viewing by default
        source = make_source(spec, params)
    except SourceError as e:
        raise CLIError(str(e)) from None
    if headless and source.interactive:
        raise CLIError("--source interactive needs the viewer; allowed here: calibration, "
                       "reading, random, freeview, script:FILE, recorded:FILE")
    return params, source


def _duration(text: str) -> float:
    v = _number(text)
    if not (math.isfinite(v) and 0 < v <= 7 * 24 * 3600):
        raise argparse.ArgumentTypeError(
            f"{text} is out of range; allowed: more than 0 up to 604800 s")
    return v


def _int_range(lo: int = 1, hi: int = 10**9) -> Callable[[str], int]:
    """argparse type: a whole number in [lo, hi]."""
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{v} is out of range; allowed: {lo} to {hi}")
        return v
    parse.__name__ = "int"
    return parse


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not WxH, e.g. 1280x720") from None
    if not (16 <= w <= 8192 and 16 <= h <= 8192):
        raise argparse.ArgumentTypeError(f"{text} is out of range; allowed: 16 to 8192 "
                                         "pixels each way")
    return w, h


# ---------------------------------------------------------------- commands
def _progress_bar(total_s: float, what: str) -> tuple[Callable[[float], None] | None,
                                                       Callable[[], None]]:
    """A tqdm bar on stderr when it is a terminal (none in pipes and logs)."""
    if not sys.stderr.isatty():
        return None, lambda: None
    from tqdm import tqdm
    bar = tqdm(total=round(total_s, 3), unit="s", desc=what, leave=False, file=sys.stderr,
               bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.0f}/{total:.0f} s "
                          "[{elapsed}<{remaining}]")

    def update(done_s: float) -> None:
        bar.update(round(done_s, 3) - bar.n)
    return update, bar.close


def cmd_simulate(args: argparse.Namespace) -> int:
    from .io.gaze import GazeWriteError
    from .pipelines.simulate import SimulateError, SimulateRequest, check_request, run_simulate
    params, source = model_from_args(args)
    req = SimulateRequest(args.duration, Path(args.out), params, source, seed=args.seed,
                          fmt=args.format, subject=args.subject, overwrite=args.overwrite)
    try:
        check_request(req)
        update, close = _progress_bar(args.duration, "simulate")
        try:
            paths = run_simulate(req, update)
        finally:
            close()
    except SimulateError as e:
        raise CLIError(str(e)) from None
    except GazeWriteError as e:
        raise CLIError(str(e) if str(e).startswith("--out") else f"--out {args.out}: {e}"
                       ) from None
    for p in paths:
        print(p)
    return 0


def _progress(desc: str) -> Callable[[int], Any]:
    """A progress bar on a terminal (tqdm on stderr), nothing otherwise."""
    def make(total: int) -> Any:
        from tqdm import tqdm
        return tqdm(total=total, unit="frame", desc=desc, leave=False,
                    disable=not sys.stderr.isatty())
    return make


def cmd_export(args: argparse.Namespace) -> int:
    from .pipelines.export import ExportRequest, parse_output, run_export
    out, kind = parse_output(args.out)
    params, source = model_from_args(args)
    req = ExportRequest(out=out, kind=kind, duration_s=args.duration, params=params,
                        source=source, seed=args.seed, fps=args.fps, size=tuple(args.size),
                        gaze=args.gaze, single_eye=args.single_eye, look_point=args.look_point,
                        overwrite=args.overwrite, progress=_progress("export"))
    for p in run_export(req).files:
        print(p)
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    from .app.viewer import run_view
    params, source = model_from_args(args, default_source="interactive", headless=False)
    return run_view(args, params, source)


def cmd_stimuli(args: argparse.Namespace) -> int:
    from .pipelines.stimuli import StimuliRequest, parse_out, run_stimuli
    out = parse_out(args.out)
    params, source = model_from_args(args)
    req = StimuliRequest(out=out, trials=args.trials, params=params, source=source,
                         source_spec=args.source or "random", conditions=args.conditions,
                         duration_s=args.duration, fps=args.fps, size=tuple(args.size),
                         side_by_side=args.side_by_side, workers=args.workers,
                         overwrite=args.overwrite, seed=args.seed,
                         progress=_progress("stimuli"))
    res = run_stimuli(req)
    for t, why in res.failures.items():
        print(f"eyeviewer stimuli: trial {t} failed: {why}", file=sys.stderr)
    print(res.manifest)
    print(f"{len(res.complete)} of {res.trials} trials complete ({res.skipped} already done, "
          f"{res.rendered} rendered, {len(res.failures)} failed)", file=sys.stderr)
    if res.failures:
        raise Failed(f"{len(res.failures)} of {res.trials} trials failed (see above); "
                     "a rerun redoes them")
    return 0


def cmd_fit(args: argparse.Namespace) -> int:
    from .fit import FitError
    from .pipelines.fit import FitOutputError, FitRequest, run_fit
    from .io.presets import PresetError
    geometry: dict[str, Any] = {}
    if args.screen_px:
        geometry["screen_px"] = args.screen_px
    if args.screen_m:
        geometry["screen_m"] = args.screen_m
    if args.distance_m is not None:
        geometry["distance_m"] = args.distance_m
    req = FitRequest(tuple(args.recordings), Path(args.out),
                     Path(args.report) if args.report else None, args.base, args.strict,
                     args.overwrite, geometry)
    try:
        result = run_fit(req)
    except (FitError, FitOutputError, PresetError) as e:
        raise CLIError(str(e), "eyeviewer fit") from None
    kept = len(result.estimates.kept)
    print(f"fitted {len(result.estimates.values)} parameters from {len(result.names)} "
          f"recording(s); {kept} kept at the base preset ({args.base}); wrote {args.out}"
          + (f" and {args.report}" if args.report else ""))
    return 0


def cmd_presets(args: argparse.Namespace) -> int:
    from .io.presets import bundled, preset_description
    for name, path in bundled().items():
        print(f"{name:<16} {preset_description(path)}")
    return 0


DESCRIPTION = """\
Synthetic eye movements from a procedural model (saccades on the main sequence,
fixational jitter, blinks, pupil unrest, eye-tracker noise), as gaze data or as
a rendered eye pair.  Without a command, the interactive viewer starts."""

EXAMPLES = """\
examples:
  eyeviewer                                   the interactive viewer
  eyeviewer simulate --duration 60 --out data/          BIDS gaze data, no GL needed
  eyeviewer export --duration 5 --out eye.mp4 --gaze    a video and its gaze data
  eyeviewer stimuli --trials 20 --out stimset/          a perceptual-study set
  eyeviewer presets                                     the bundled presets

`eyeviewer COMMAND --help` describes each command's options."""


def build_parser() -> argparse.ArgumentParser:
    from . import __version__
    parser = _Parser(prog="eyeviewer", description=DESCRIPTION, epilog=EXAMPLES)
    parser.add_argument("--version", action="version", version=f"eyeviewer {__version__}")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser, metavar="COMMAND",
                                title="commands")

    p = sub.add_parser(
        "simulate", help="synthetic gaze data (BIDS physio, CSV or EyeLink ASC), no GL",
        description=_wrap("Simulate tracked gaze and write it as BIDS eye-tracking physio files "
        "(default), one CSV, or an EyeLink-style ASC file, with the ground-truth events.  "
        "Existing files are not replaced unless --overwrite is given."),
        epilog="examples:\n"
        "  eyeviewer simulate --duration 60 --out data/\n"
        "  eyeviewer simulate --duration 600 --out data/ --preset human --subject 02\n"
        "  eyeviewer simulate --duration 10 --out data/ --format asc --rate 500")
    p.add_argument("--duration", type=_duration, required=True, metavar="S",
                   help="simulated seconds (more than 0, up to 604800)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (made if needed)")
    p.add_argument("--format", choices=("bids", "csv", "asc"), default="bids",
                   help="bids: .tsv.gz + JSON sidecars; csv: one CSV with a header; asc: "
                        "EyeLink-style ASCII (default: %(default)s)")
    p.add_argument("--subject", default="01", metavar="LABEL",
                   help="BIDS subject label, letters and digits (default: %(default)s)")
    p.add_argument("--overwrite", action="store_true", help="replace existing output files")
    add_model_options(p)
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser(
        "export", help="video (MP4) or PNG frames rendered off-screen",
        description=_wrap("Render the eye pair off-screen (EGL) into an MP4 video or a folder of "
        "PNG frames, at a fixed frame rate; --gaze also writes the matching gaze data."),
        epilog="examples:\n"
        "  eyeviewer export --duration 5 --out eye.mp4\n"
        "  eyeviewer export --duration 5 --out frames/ --size 640x360 --fps 60\n"
        "  eyeviewer export --duration 10 --out eye.mp4 --gaze --preset human")
    p.add_argument("--duration", type=_duration, required=True, metavar="S",
                   help="seconds of video (more than 0, up to 604800)")
    p.add_argument("--out", required=True, metavar="FILE.mp4|DIR/",
                   help="an .mp4 file, or a folder (ending in /) for PNG frames")
    p.add_argument("--fps", type=_int_range(1, 240), default=30, help="frames per second, 1 to 240")
    p.add_argument("--size", type=_size, default=(1280, 720), metavar="WxH",
                   help="frame size in pixels, 16 to 8192 each way (default: 1280x720)")
    p.add_argument("--gaze", action="store_true", help="also write the matching BIDS gaze data")
    p.add_argument("--single-eye", action="store_true", help="render one eye instead of a pair")
    p.add_argument("--look-point", action="store_true",
                   help="draw the look point as a dot (off by default: a clean video)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an existing video, frames or gaze files")
    add_model_options(p)
    p.set_defaults(func=cmd_export)

    p = sub.add_parser(
        "view", help="the interactive viewer (default command)",
        description=_wrap("The interactive viewer: drag the look point, change the model live, "
        "compare conditions.  Needs a display; without one, use simulate or export."),
        epilog="examples:\n"
        "  eyeviewer view\n"
        "  eyeviewer view --preset human --source reading\n"
        "  eyeviewer view --frames 60 --screenshot shot.png")
    p.add_argument("--frames", type=_int_range(), default=None, metavar="N",
                   help="render N frames, then exit (default: run until closed)")
    p.add_argument("--screenshot", metavar="PNG", help="save a screenshot of the window at the end")
    p.add_argument("--size", type=_size, default=(1280, 720), metavar="WxH",
                   help="window size in pixels (default: 1280x720)")
    p.add_argument("--compare", action="store_true", help="start in compare mode")
    add_model_options(p, default_source="interactive")
    p.set_defaults(func=cmd_view)

    p = sub.add_parser(
        "stimuli", help="a perceptual-study stimulus set (videos + manifest)",
        description=_wrap("Render a stimulus set for a perceptual study: for each trial one video "
        "per condition (or both side by side), the matching gaze data, and manifest.csv.  "
        "Trials already complete are kept, so a rerun resumes."),
        epilog="examples:\n"
        "  eyeviewer stimuli --trials 20 --out stimset/\n"
        "  eyeviewer stimuli --trials 10 --out stimset/ --conditions jitter,nojitter "
        "--side-by-side")
    p.add_argument("--trials", type=_int_range(1, 100_000), required=True, metavar="N",
                   help="number of trials, 1 to 100000")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--conditions", default="jitter,nojitter", metavar="LIST",
                   help="comma-separated conditions (default: %(default)s)")
    p.add_argument("--duration", type=_duration, default=5.0, metavar="S",
                   help="seconds per trial (default: %(default)s)")
    p.add_argument("--fps", type=_int_range(1, 240), default=30, help="frames per second, 1 to 240")
    p.add_argument("--size", type=_size, default=(640, 360), metavar="WxH",
                   help="frame size in pixels (default: 640x360)")
    p.add_argument("--side-by-side", action="store_true", help="both conditions in one video")
    p.add_argument("--workers", type=_int_range(1, 64), default=None, metavar="N",
                   help="parallel render processes, 1 to 64 (default: the number of CPUs)")
    p.add_argument("--overwrite", action="store_true", help="redo trials already complete")
    add_model_options(p)
    p.set_defaults(func=cmd_stimuli)

    p = sub.add_parser("fit", help="fit the model to recordings: a preset (+ HTML report)",
                       description=_wrap("Estimate the model's parameters from one person's (or "
                       "one "
                       "tracker's) recordings, fitted together, and write them as a preset "
                       "that --preset reads.  Unlabelled recordings are segmented by an "
                       "adaptive velocity threshold with PSO detection."),
                       epilog="example:\n  eyeviewer fit rec1.tsv rec2.tsv --out me.toml "
                       "--report me.html")
    p.add_argument("recordings", nargs="+", metavar="RECORDING",
                   help="BIDS physio (.tsv.gz), CSV/TSV with time, x, y [, label], EyeLink "
                   ".asc, or lookAtPoint_EL .npy")
    p.add_argument("--out", required=True, metavar="PRESET.toml", help="the fitted preset")
    p.add_argument("--report", metavar="REPORT.html", help="also write an HTML report")
    p.add_argument("--base", default="human", metavar="PRESET",
                   help="preset whose values undetermined parameters keep (default: %(default)s)")
    p.add_argument("--strict", action="store_true",
                   help="fail if any parameter cannot be determined from the data")
    p.add_argument("--overwrite", action="store_true", help="replace existing output files")
    p.add_argument("--screen-px", metavar="WxH",
                   help="pixel data: screen size in pixels, e.g. 1920x1080")
    p.add_argument("--screen-m", metavar="WxH",
                   help="pixel data: screen size in metres, e.g. 0.53x0.30")
    p.add_argument("--distance-m", type=_number, metavar="M",
                   help="pixel data: eye-to-screen distance in metres")
    p.set_defaults(func=cmd_fit)

    p = sub.add_parser("presets", help="list the bundled presets",
                       description="List the bundled presets (names for --preset) with their "
                       "descriptions.",
                       epilog="example:\n  eyeviewer simulate --duration 60 --out data/ "
                       "--preset human")
    p.set_defaults(func=cmd_presets)
    return parser


#: what an interrupted command leaves (the end of its one line)
INTERRUPTED = {
    "export": "no partial output was kept",
    "simulate": "no partial output was kept",
    "stimuli": "the complete trials are kept and listed in the manifest; a rerun resumes",
    "fit": "no partial output was kept",
}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command of ``argv``; the exit status.

    The only place that prints errors and chooses exit statuses: 0 done, 1 the
    job failed part way, 2 bad input (or an output refused, or no display/EGL),
    130 / 143 interrupted by SIGINT / SIGTERM; always one line, no traceback.
    """
    from . import interrupts  # first, before any heavy import (stdlib only)
    previous = interrupts.install()
    prog, command = "eyeviewer", None
    argv_given = argv
    interrupted: int | None = None
    try:
        argv = list(sys.argv[1:] if argv is None else argv)
        if not argv or argv[0].startswith("-") and argv[0] not in ("-h", "--help", "--version"):
            argv = ["view", *argv]
        if not argv[0].startswith("-"):      # (until the parser confirms it)
            command, prog = argv[0], f"eyeviewer {argv[0]}"
        parser = build_parser()
        args = parser.parse_args(argv)
        command = args.command
        prog = f"eyeviewer {command}"
        return int(args.func(args))
    except BaseException as e:
        signum = interrupts.interrupted_by(e)
        if signum is not None:      # whatever the interrupt surfaced as
            interrupts.ignore()     # a second Ctrl-C must not cut this line short
            note = INTERRUPTED.get(command or "", "")
            print(f"{prog}: interrupted ({signal.Signals(signum).name})"
                  + (f"; {note}" if note else ""), file=sys.stderr)
            interrupted = interrupts.EXIT_STATUS[signum]
            return interrupted
        if isinstance(e, CLIError):
            print(f"{e.prog}: error: {e}", file=sys.stderr)
            return e.exit_status
        if isinstance(e, EyeviewerError):
            print(f"{prog}: error: {e}", file=sys.stderr)
            return e.exit_status
        raise
    finally:
        interrupts.restore(previous)
        if argv_given is None:
            if interrupted is not None:
                # Cleaned up; exit with our status now.  (Python would kill
                # itself with SIGINT at exit if the KeyboardInterrupt had once
                # escaped code an extension ran while it was imported, even
                # though it was caught since.)
                for stream in (sys.stdout, sys.stderr):
                    try:
                        stream.flush()
                    except (OSError, ValueError):
                        pass
                os._exit(interrupted)
            # The process exits next: spare its shutdown the garbage collector's
            # passes over every loaded module's objects (with scipy loaded they
            # cost tenths of a second).
            import gc
            gc.freeze()


def run() -> Any:  # pragma: no cover
    sys.exit(main())


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
