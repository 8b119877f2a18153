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


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, status 2
        raise CLIError(message, self.prog)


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
#: (tests/io/test_cli_simulate.py checks it).
DEFAULT_SEED = 1


def add_model_options(p: argparse.ArgumentParser) -> None:
    """The shared model options of every command (ARCHITECTURE.md)."""
    from .sim.sources import SOURCE_NAMES
    g = p.add_argument_group("model")
    g.add_argument("--seed", type=_int_range(0, 2 ** 63 - 1), default=DEFAULT_SEED,
                   help=f"seed of every random stream (default {DEFAULT_SEED})")
    g.add_argument("--preset", metavar="FILE.toml", help="parameters from a preset file")
    g.add_argument("--source", default=None, metavar="SPEC",
                   help="look points: " + " | ".join(SOURCE_NAMES))
    g.add_argument("--alpha", type=_number,
                   help=f"jitter spectral exponent ({_allowed('jitter.alpha')})")
    g.add_argument("--f0", type=_number,
                   help=f"jitter unity-gain frequency ({_allowed('jitter.f0_hz')})")
    g.add_argument("--sigma", type=_number,
                   help=f"jitter white-noise SD ({_allowed('jitter.sigma_deg')})")
    g.add_argument("--tracker-sigma", type=_number,
                   help=f"tracker noise SD ({_allowed('tracker.sigma_deg')})")
    g.add_argument("--rate", type=_number,
                   help=f"sampling rate ({_allowed('sampling.rate_hz')})")
    g.add_argument("--jitter", action=argparse.BooleanOptionalAction, default=None,
                   help="fixational jitter on/off")
    g.add_argument("--tracker-noise", action=argparse.BooleanOptionalAction, default=None,
                   help="eye-tracker noise on/off")
    g.add_argument("--blinks", action=argparse.BooleanOptionalAction, default=None,
                   help="blinks on/off")


def model_from_args(args: argparse.Namespace, default_source: str = "random",
                    headless: bool = True) -> tuple[Params, LookPointSource]:
    """Params and source from the shared options; CLIError on bad input.

    ``headless`` commands (everything but the viewer) refuse the interactive source.
    """
    from .sim.params import ParamError, Params, field_info, in_range
    from .sim.sources import SourceError, make_source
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
#: the most samples one `simulate` run holds in memory (about 390 bytes each)
MAX_SAMPLES = 50_000_000


def cmd_simulate(args: argparse.Namespace) -> int:
    from .io.atomic import OutputError, check_writable_dir
    from .io.gaze import GazeWriteError, write_gaze
    from .sim import simulate
    params, source = model_from_args(args)
    n = args.duration * params.sampling.rate_hz
    if n > MAX_SAMPLES:
        raise CLIError(f"--duration {args.duration:g} s at {params.sampling.rate_hz:g} Hz is "
                       f"{n / 1e6:.1f} M samples; allowed: up to {MAX_SAMPLES / 1e6:.0f} M in one "
                       f"run (about 20 GB of memory); split the run with different --seed values")
    try:
        check_writable_dir(Path(args.out))
    except OutputError as e:
        raise CLIError(f"--out {args.out}: {e}") from None
    rec = simulate(args.duration, seed=args.seed, params=params, source=source)
    try:
        paths = write_gaze(rec, Path(args.out), fmt=args.format, subject=args.subject)
    except GazeWriteError as e:
        raise CLIError(f"--out {args.out}: {e}") from None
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


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="eyeviewer", description=__doc__.splitlines()[0] if __doc__ else None)
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)

    p = sub.add_parser("simulate", help="synthetic gaze data (BIDS physio or CSV), no GL")
    p.add_argument("--duration", type=_duration, required=True, metavar="S", help="seconds")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--format", choices=("bids", "csv", "asc"), default="bids",
                   help="bids (default), csv, or asc (EyeLink-style ASCII)")
    p.add_argument("--subject", default="01", help="BIDS subject label (default 01)")
    add_model_options(p)
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("export", help="video (MP4) or PNG frames rendered off-screen")
    p.add_argument("--duration", type=_duration, required=True, metavar="S", help="seconds")
    p.add_argument("--out", required=True, metavar="FILE.mp4|DIR/")
    p.add_argument("--fps", type=_int_range(1, 240), default=30)
    p.add_argument("--size", type=_size, default=(1280, 720), metavar="WxH")
    p.add_argument("--gaze", action="store_true", help="also write the matching BIDS gaze data")
    p.add_argument("--single-eye", action="store_true", help="render one eye instead of a pair")
    p.add_argument("--look-point", action="store_true",
                   help="draw the look point as a dot (off by default: a clean video)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an existing video, frames or gaze files")
    add_model_options(p)
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("view", help="the interactive viewer (default command)")
    p.add_argument("--frames", type=_int_range(), default=None, metavar="N",
                   help="render N frames, then exit")
    p.add_argument("--screenshot", metavar="PNG", help="save a screenshot of the window at the end")
    p.add_argument("--size", type=_size, default=(1280, 720), metavar="WxH")
    p.add_argument("--compare", action="store_true", help="start in compare mode")
    add_model_options(p)
    p.set_defaults(func=cmd_view)

    p = sub.add_parser("stimuli", help="a perceptual-study stimulus set (videos + manifest)")
    p.add_argument("--trials", type=_int_range(1, 100_000), required=True)
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--conditions", default="jitter,nojitter",
                   help="comma-separated conditions (default jitter,nojitter)")
    p.add_argument("--duration", type=_duration, default=5.0, metavar="S")
    p.add_argument("--fps", type=_int_range(1, 240), default=30)
    p.add_argument("--size", type=_size, default=(640, 360), metavar="WxH")
    p.add_argument("--side-by-side", action="store_true", help="both conditions in one video")
    p.add_argument("--workers", type=_int_range(1, 64), default=None)
    p.add_argument("--overwrite", action="store_true", help="redo trials already complete")
    add_model_options(p)
    p.set_defaults(func=cmd_stimuli)

    p = sub.add_parser("fit", help="fit the model to recordings: a preset (+ HTML report)",
                       description="Estimate the model's parameters from one person's (or one "
                       "tracker's) recordings, fitted together, and write them as a preset "
                       "that --preset reads.  Unlabelled recordings are segmented by an "
                       "adaptive velocity threshold with PSO detection.",
                       epilog="example: eyeviewer fit rec1.tsv rec2.tsv --out me.toml "
                       "--report me.html")
    p.add_argument("recordings", nargs="+", metavar="RECORDING",
                   help="BIDS physio (.tsv.gz), CSV/TSV with time, x, y [, label], EyeLink "
                   ".asc, or lookAtPoint_EL .npy")
    p.add_argument("--out", required=True, metavar="PRESET.toml", help="the fitted preset")
    p.add_argument("--report", metavar="REPORT.html", help="also write an HTML report")
    p.add_argument("--base", default="human", metavar="PRESET",
                   help="preset whose values undetermined parameters keep (default human)")
    p.add_argument("--strict", action="store_true",
                   help="fail if any parameter cannot be determined from the data")
    p.add_argument("--overwrite", action="store_true", help="replace existing output files")
    p.add_argument("--screen-px", metavar="WxH", help="pixel data: screen size in pixels")
    p.add_argument("--screen-m", metavar="WxH", help="pixel data: screen size in metres")
    p.add_argument("--distance-m", type=_number, metavar="M", help="pixel data: eye distance")
    p.set_defaults(func=cmd_fit)

    p = sub.add_parser("presets", help="list the bundled presets")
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
        if not argv or argv[0].startswith("-") and argv[0] not in ("-h", "--help"):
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
