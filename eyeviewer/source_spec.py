"""``--source`` specs: the CLI's (and the viewer's) spelling of a look point source.

``interactive | calibration | reading | random | freeview | script:FILE |
recorded:FILE[,key=value...]`` (:data:`SOURCE_NAMES`).  This module reads the
files a spec names (through :mod:`eyeviewer.io`) and gives the simulation's
sources their data, so :mod:`eyeviewer.sim` itself parses no CLI syntax and
reads no files.  Every error is a :class:`~eyeviewer.sim.sources.SourceError`
with one line; a misspelt name gets a close-match suggestion.
"""

from __future__ import annotations

import difflib
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:     # importing eyeviewer.sim costs start-up time: done when a source is built
    from .sim.params import Params
    from .sim.recorded import RecordedSource
    from .sim.sources import LookPointSource, ScriptSource

SOURCE_NAMES = ("interactive", "calibration", "reading", "random", "freeview", "script:FILE",
                "recorded:FILE")

#: the names before any ``:FILE``
KINDS = tuple(n.partition(":")[0] for n in SOURCE_NAMES)

#: ``recorded:FILE,key=value`` option -> (keyword, kind, help)
RECORDED_OPTIONS: dict[str, tuple[str, str, str]] = {
    "method": ("method", "str", "idt (default) or ivt"),
    "dispersion": ("dispersion_deg", "float", "I-DT dispersion threshold, deg (default 1.0)"),
    "min_duration": ("min_duration_s", "float", "I-DT shortest fixation, s (default 0.1)"),
    "velocity": ("velocity_deg_s", "float", "I-VT velocity threshold, deg/s (default 30)"),
    "min_fixation": ("min_fixation_s", "float", "I-VT shortest fixation, s (default 0.06)"),
    "window": ("window_s", "float", "I-VT velocity window, s (default 0.02)"),
    "merge_gap": ("merge_gap_s", "float",
                  "join close fixations across gaps up to this, s (default 0.6: blinks)"),
    "merge_distance": ("merge_distance_deg", "float",
                       "join fixations closer than this, deg (default: the dispersion "
                       "threshold, 1.0 for ivt)"),
    "units": ("units", "str", "gaze units: auto (default), deg or px"),
    "time_unit": ("time_unit", "str", "auto (default), s, ms or us"),
    "screen_px": ("screen_px", "size", "screen resolution WxH in pixels (pixel data)"),
    "screen_m": ("screen_m", "size", "screen size WxH in metres (pixel data)"),
    "distance_m": ("distance_m", "float", "eye-screen distance in metres (pixel data)"),
    "loop": ("loop", "bool", "start over after the last fixation (default false: hold it)"),
    "targeting": ("targeting", "bool", "add the model's targeting error to the recorded "
                  "landing points (default false: they already hold the person's)"),
}


def did_you_mean(word: str, choices: Any, suffix: str = "") -> str:
    """`` (did you mean 'x'?)`` for the closest of ``choices``, or ``""``."""
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    return f" (did you mean {close[0] + suffix!r}?)" if close else ""


def make_source(spec: str, params: Params | None = None) -> LookPointSource:
    """Build a source from its CLI spelling (see :data:`SOURCE_NAMES`).

    ``freeview`` takes its settings from ``params.freeview``.
    """
    from .sim.sources import (CalibrationSource, FreeViewSource, InteractiveSource,
                              RandomSource, ReadingSource, SourceError)
    kind, colon, arg = spec.partition(":")
    if kind in ("script", "recorded"):
        if not arg:
            raise SourceError(f"--source {spec!r} needs a file; allowed: {kind}:FILE")
        if kind == "script":
            return script_source(arg)
        file, options = parse_recorded_spec(arg)
        return recorded_source(file, **options)
    if kind in KINDS and not colon:
        if kind == "freeview":
            return FreeViewSource(params.freeview if params is not None else None)
        if kind == "interactive":
            return InteractiveSource()
        if kind == "calibration":
            return CalibrationSource()
        if kind == "random":
            return RandomSource()
        return ReadingSource()
    if kind in KINDS:
        raise SourceError(f"--source {spec!r}: {kind} takes no ':' argument; allowed: "
                          + ", ".join(SOURCE_NAMES))
    raise SourceError(f"--source {spec!r} is not allowed{did_you_mean(kind, KINDS)}; "
                      "allowed: " + ", ".join(SOURCE_NAMES))


def script_source(path: str | Path, loop: bool = False) -> ScriptSource:
    """A :class:`ScriptSource` of the targets in a script CSV (``x_deg,y_deg[,duration_s]``)."""
    from .io.scripts import read_script
    from .sim.sources import ScriptSource
    return ScriptSource(read_script(path), loop=loop)


def parse_recorded_spec(spec: str) -> tuple[str, dict[str, Any]]:
    """``FILE[,key=value...]`` -> (file, keyword arguments of :func:`recorded_source`).

    A file whose name holds commas is taken whole when it exists.
    """
    from .sim.sources import SourceError
    if Path(spec).exists() or "," not in spec:
        return spec, {}
    file, *parts = spec.split(",")
    kwargs: dict[str, Any] = {}
    for part in parts:
        key, eq, value = part.partition("=")
        key = key.strip()
        if not eq or key not in RECORDED_OPTIONS:
            raise SourceError(f"recorded source option {part!r} is not allowed"
                              f"{did_you_mean(key, RECORDED_OPTIONS, '=')}; allowed: "
                              + ", ".join(f"{k}=" for k in RECORDED_OPTIONS))
        kw, kind, _ = RECORDED_OPTIONS[key]
        value = value.strip()
        if kind == "float":
            try:
                kwargs[kw] = float(value)
            except ValueError:
                raise SourceError(f"recorded source option {key}={value!r} is not a number") \
                    from None
        elif kind == "bool":
            if value.lower() not in ("true", "false", "1", "0", "yes", "no"):
                raise SourceError(f"recorded source option {key}={value!r}: use true or false")
            kwargs[kw] = value.lower() in ("true", "1", "yes")
        else:
            kwargs[kw] = value
    return file, kwargs


def recorded_source(path: str | Path, method: str = "idt", **options: Any) -> RecordedSource:
    """A :class:`~eyeviewer.sim.recorded.RecordedSource` of the gaze in ``path``.

    ``options``: how to read the file (``units``, ``time_unit``, ``screen_px``,
    ``screen_m``, ``distance_m``: :func:`eyeviewer.io.recordings.read_gaze`) and
    the source's own keywords (thresholds, merging, ``loop``, ``targeting``).
    """
    from .io.recordings import READ_OPTIONS, read_gaze
    from .sim.detect import METHODS
    from .sim.recorded import RecordedSource
    from .sim.sources import SourceError
    if method not in METHODS:    # before reading: a bad spec is refused whatever the file
        raise SourceError(f"recorded source method {method!r} is not allowed; "
                          "allowed: " + ", ".join(METHODS))
    read = {k: options.pop(k) for k in READ_OPTIONS if k in options}
    trace = read_gaze(path, **read)
    return RecordedSource(trace.t_s, trace.x_deg, trace.y_deg, method, origin=str(trace.path),
                          **options)
