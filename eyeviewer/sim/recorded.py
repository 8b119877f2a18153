"""Recorded gaze as a look point source: the pipeline of the chapter's Fig. 16.1.

recorded gaze -> fixations (I-DT or I-VT, :mod:`eyeviewer.sim.detect`) -> look
points with their fixation durations -> the simulator adds saccades, jitter,
blinks and tracker noise.

Files read
----------
* eyeviewer's own BIDS physio files (``*_physio.tsv.gz`` beside their
  ``*_physio.json`` sidecar): the sidecar's ``Columns`` name the columns; the
  tracked gaze ``x_coordinate``/``y_coordinate`` is used (``x``/``y`` or
  ``x_clean``/``y_clean`` if those are missing); time is ``timestamp`` (the
  sidecar's ``Units`` of that column, default s) or ``StartTime`` + sample
  index / ``SamplingFrequency``.  Gaze units follow the sidecar (``deg``;
  ``pixel`` needs a screen geometry, taken from ``ScreenSize``,
  ``ScreenResolution``, ``ScreenDistance`` or from the options).
* CSV or TSV (also ``.gz``), comma, tab or semicolon separated; lines starting
  with ``#`` and blank lines are skipped.  A first line that is not numeric is a
  header: the time column is the first of ``timestamp, time, time_s, t, t_s,
  time_ms, t_ms, time_us``; x and y the first of ``x_coordinate, x_deg, x, gaze_x,
  x_px, gaze_x_px, ...`` (see :data:`X_NAMES`).  Without a header the first three
  columns are time, x, y.  ``n/a``, ``nan`` and empty cells are lost samples.
* Units.  Gaze is in degrees unless a column name says pixels (``px``, ``pix``)
  or ``units=px`` is given; pixels need ``screen_px`` (width x height), ``screen_m``
  (width x height in metres) and ``distance_m``; they are converted with
  :func:`eyeviewer.sim.geometry.pixels_to_deg` (origin top left, y down; the
  screen centre is straight ahead).  Time is in seconds, unless the column name
  ends in ``_ms``/``_us`` or ``time_unit`` says otherwise; with ``time_unit=auto``
  (default) an unnamed unit is guessed from the median sampling period:
  >= 100 -> microseconds, >= 0.25 -> milliseconds, else seconds (eye trackers
  sample at 4 Hz to 10 kHz, so the three ranges do not overlap).

Options (keyword arguments, or in a ``--source`` spec after the file name,
comma-separated: ``recorded:gaze.csv,method=ivt,velocity=40``): see
:data:`OPTIONS`.  Every error is a :class:`SourceError` with one line that
names the file, the line and the value.
"""

from __future__ import annotations

import gzip
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .detect import Detection, DetectionError, detect, merge_fixations
from .geometry import pixels_to_deg
from .sources import LookPoint, SequenceSource, SourceError

TIME_NAMES = ("timestamp", "time", "time_s", "t", "t_s", "time_ms", "t_ms", "timestamp_ms",
              "time_us", "timestamp_us")
X_NAMES = ("x_coordinate", "x_deg", "x", "gaze_x", "gaze_x_deg", "x_gaze", "gx", "x_px",
           "gaze_x_px", "x_pix", "x_pixel", "x_clean")
Y_NAMES = ("y_coordinate", "y_deg", "y", "gaze_y", "gaze_y_deg", "y_gaze", "gy", "y_px",
           "gaze_y_px", "y_pix", "y_pixel", "y_clean")

#: spec option -> (keyword, kind, help)
OPTIONS: dict[str, tuple[str, str, str]] = {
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


@dataclass
class GazeTrace:
    """Gaze read from a file: times (s, from the first sample) and gaze (deg)."""
    t_s: NDArray[np.float64]
    x_deg: NDArray[np.float64]
    y_deg: NDArray[np.float64]
    path: Path


# ------------------------------------------------------------------ reading
def _open_text(path: Path) -> list[str]:
    try:
        if path.name.endswith(".gz"):
            with gzip.open(path, "rt", encoding="utf-8", errors="replace") as fh:
                return fh.read().splitlines()
        return path.read_text(encoding="utf-8", errors="replace").splitlines()
    except FileNotFoundError:
        raise SourceError(f"recorded gaze file {path} does not exist") from None
    except (OSError, EOFError) as e:
        msg = getattr(e, "strerror", None) or str(e)
        raise SourceError(f"cannot read recorded gaze file {path}: {msg}") from None


def _is_number(cell: str) -> bool:
    c = cell.strip().lower()
    if c in ("", "n/a", "na", "nan", "."):
        return True
    try:
        float(c)
        return True
    except ValueError:
        return False


def _to_float(cells: list[str], path: Path, linenos: list[int], name: str
              ) -> NDArray[np.float64]:
    arr = np.array([c.strip().lower() for c in cells], dtype=object)
    missing = np.isin(arr, ["", "n/a", "na", "nan", "."])
    arr[missing] = "nan"
    try:
        return arr.astype(np.float64)
    except ValueError:
        for i, c in enumerate(arr):
            try:
                float(c)
            except ValueError:
                raise SourceError(f"{path}:{linenos[i]}: {name} value {cells[i]!r} is not a "
                                  "number") from None
        raise  # pragma: no cover


def _split(line: str, sep: str) -> list[str]:
    return [c.strip().strip('"') for c in line.split(sep)]


def _pick(names: list[str], wanted: tuple[str, ...]) -> int | None:
    low = [n.strip().lower() for n in names]
    for w in wanted:
        if w in low:
            return low.index(w)
    return None


def _size(value: Any, name: str) -> tuple[float, float]:
    if isinstance(value, str):
        parts = re.split(r"[x,]", value.lower())
        try:
            w, h = (float(p) for p in parts)
        except ValueError:
            raise SourceError(f"{name} = {value!r} is not WxH, e.g. 1920x1080") from None
    else:
        try:
            w, h = (float(v) for v in value)
        except (TypeError, ValueError):
            raise SourceError(f"{name} = {value!r} is not a (width, height) pair") from None
    if not (math.isfinite(w) and math.isfinite(h) and w > 0 and h > 0):
        raise SourceError(f"{name} = {value!r} must be two positive numbers")
    return w, h


def _time_scale(unit: str, t: NDArray[np.float64], path: Path, column: str) -> float:
    """Seconds per unit of the time column."""
    scale = {"s": 1.0, "ms": 1e-3, "us": 1e-6}
    if unit in scale:
        return scale[unit]
    if unit != "auto":
        raise SourceError(f"time_unit = {unit!r} is not allowed; allowed: auto, s, ms, us")
    if column.endswith("_ms"):
        return 1e-3
    if column.endswith("_us"):
        return 1e-6
    if t.size < 2:
        return 1.0
    period = float(np.median(np.diff(t)))
    return 1e-6 if period >= 100 else 1e-3 if period >= 0.25 else 1.0


def _finish(path: Path, t: NDArray[np.float64], x: NDArray[np.float64],
            y: NDArray[np.float64], linenos: list[int], pixels: bool,
            geometry: dict[str, Any], time_scale: float) -> GazeTrace:
    if t.size < 2:
        raise SourceError(f"recorded gaze file {path} holds {t.size} sample(s); need at least 2")
    bad = ~np.isfinite(t)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise SourceError(f"{path}:{linenos[i]}: time value is missing; every sample needs "
                          "a time")
    t = (t - t[0]) * time_scale
    d = np.diff(t)
    if (d <= 0).any():
        i = int(np.flatnonzero(d <= 0)[0]) + 1
        raise SourceError(f"{path}:{linenos[i]}: time {t[i] / time_scale + 0:g} does not "
                          f"increase (the sample before is at {t[i - 1] / time_scale:g})")
    if pixels:
        need = [k for k in ("screen_px", "screen_m", "distance_m") if geometry.get(k) is None]
        if need:
            raise SourceError(f"{path}: gaze is in pixels; give the screen geometry "
                              f"({', '.join(need)}), e.g. recorded:{path.name},"
                              "screen_px=1920x1080,screen_m=0.53x0.30,distance_m=0.6")
        x, y = pixels_to_deg(x, y, screen_px=geometry["screen_px"],
                             screen_m=geometry["screen_m"], distance_m=geometry["distance_m"])
    big = np.abs(np.nan_to_num(x)) >= 90
    big |= np.abs(np.nan_to_num(y)) >= 90
    if big.any():
        i = int(np.flatnonzero(big)[0])
        hint = "" if pixels else "; pixel data needs units=px and the screen geometry"
        raise SourceError(f"{path}:{linenos[i]}: gaze ({x[i]:g}, {y[i]:g}) deg is outside "
                          f"-90 to 90 deg{hint}")
    if not (np.isfinite(x) & np.isfinite(y)).any():
        raise SourceError(f"recorded gaze file {path} holds no valid gaze samples")
    return GazeTrace(t, np.asarray(x, float), np.asarray(y, float), path)


def _sidecar(path: Path) -> Path | None:
    name = path.name
    for ext in (".tsv.gz", ".tsv", ".csv.gz", ".csv"):
        if name.endswith(ext):
            side = path.with_name(name[: -len(ext)] + ".json")
            return side if side.exists() else None
    return None


def read_gaze(path: str | Path, *, units: str = "auto", time_unit: str = "auto",
              screen_px: Any = None, screen_m: Any = None, distance_m: float | None = None
              ) -> GazeTrace:
    """Read a gaze recording (see the module docstring) into times (s) and gaze (deg)."""
    path = Path(path)
    if units not in ("auto", "deg", "px"):
        raise SourceError(f"units = {units!r} is not allowed; allowed: auto, deg, px")
    geometry: dict[str, Any] = {
        "screen_px": None if screen_px is None else _size(screen_px, "screen_px"),
        "screen_m": None if screen_m is None else _size(screen_m, "screen_m"),
        "distance_m": distance_m}
    if distance_m is not None and not (math.isfinite(distance_m) and distance_m > 0):
        raise SourceError(f"distance_m = {distance_m!r} must be a positive number of metres")
    side_path = _sidecar(path)
    side: dict[str, Any] | None = None
    if side_path is not None:
        try:
            side = json.loads(side_path.read_text())
        except (OSError, ValueError) as e:
            raise SourceError(f"cannot read the sidecar {side_path}: {e}") from None
        if not isinstance(side, dict) or not isinstance(side.get("Columns"), list):
            side = None   # not a physio sidecar: read the file as plain CSV/TSV
    lines = _open_text(path)
    rows: list[tuple[int, str]] = [(i, ln) for i, ln in enumerate(lines, start=1)
                                   if ln.strip() and not ln.lstrip().startswith("#")]
    if not rows:
        raise SourceError(f"recorded gaze file {path} is empty")
    first = rows[0][1]
    sep = "\t" if "\t" in first else ";" if ";" in first and "," not in first else ","
    if side is not None:
        names = [str(c) for c in side["Columns"]]
        data = rows
        if not all(_is_number(c) for c in _split(first, sep)[:1]):
            data = rows[1:]      # a header line despite BIDS: skip it
    else:
        cells = _split(first, sep)
        if all(_is_number(c) for c in cells):
            names = []
            data = rows
        else:
            names = cells
            data = rows[1:]
    if not data:
        raise SourceError(f"recorded gaze file {path} holds a header but no samples")
    ncol = len(names) if names else len(_split(data[0][1], sep))
    if names:
        ti = _pick(names, TIME_NAMES)
        xi = _pick(names, X_NAMES)
        yi = _pick(names, Y_NAMES)
        if xi is None or yi is None:
            raise SourceError(f"{path}: no gaze columns among {', '.join(names)}; "
                              f"expected e.g. x_coordinate/y_coordinate or x/y")
    else:
        if ncol < 3:
            raise SourceError(f"{path}:{data[0][0]}: expected time, x, y columns, got {ncol}")
        ti, xi, yi = 0, 1, 2
    need = max(i for i in (ti, xi, yi) if i is not None)
    tcells, xcells, ycells, linenos = [], [], [], []
    for lineno, line in data:
        cells = _split(line, sep)
        if len(cells) <= need:
            raise SourceError(f"{path}:{lineno}: expected at least {need + 1} columns, got "
                              f"{len(cells)}")
        if ti is not None:
            tcells.append(cells[ti])
        xcells.append(cells[xi])
        ycells.append(cells[yi])
        linenos.append(lineno)
    xname = names[xi] if names else "x"
    yname = names[yi] if names else "y"
    x = _to_float(xcells, path, linenos, xname)
    y = _to_float(ycells, path, linenos, yname)
    # time
    if ti is not None:
        tname = names[ti] if names else "time"
        t = _to_float(tcells, path, linenos, tname)
        tu = time_unit
        if side is not None and tu == "auto":
            u = str((side.get(names[ti]) or {}).get("Units", "s")).lower()
            tu = {"s": "s", "ms": "ms", "us": "us", "µs": "us"}.get(u, "auto")
        scale = _time_scale(tu, t, path, tname.lower())
    elif side is not None and side.get("SamplingFrequency"):
        fs = float(side["SamplingFrequency"])
        t = float(side.get("StartTime", 0.0)) + np.arange(len(linenos)) / fs
        scale = 1.0
    else:
        raise SourceError(f"{path}: no time column among {', '.join(names)}; expected one of "
                          + ", ".join(TIME_NAMES[:5]))
    # units
    if units == "auto":
        pixels = any(re.search(r"px|pix", n.lower()) for n in (xname, yname))
        if side is not None:
            u = str((side.get(xname) or {}).get("Units", side.get("SampleCoordinateUnits",
                                                                   "deg"))).lower()
            pixels = pixels or u in ("pixel", "pixels", "px")
            if side.get("ScreenResolution") and geometry["screen_px"] is None:
                geometry["screen_px"] = _size(side["ScreenResolution"], "ScreenResolution")
            if side.get("ScreenSize") and geometry["screen_m"] is None:
                geometry["screen_m"] = _size(side["ScreenSize"], "ScreenSize")
            if side.get("ScreenDistance") and geometry["distance_m"] is None:
                geometry["distance_m"] = float(side["ScreenDistance"])
    else:
        pixels = units == "px"
    return _finish(path, t, x, y, linenos, pixels, geometry, scale)


# ------------------------------------------------------------------- source
def _parse_spec(spec: str) -> tuple[str, dict[str, Any]]:
    """``FILE[,key=value...]`` -> (file, keyword arguments)."""
    if Path(spec).exists() or "," not in spec:
        return spec, {}
    file, *parts = spec.split(",")
    kwargs: dict[str, Any] = {}
    for part in parts:
        key, eq, value = part.partition("=")
        key = key.strip()
        if not eq or key not in OPTIONS:
            raise SourceError(f"recorded source option {part!r} is not allowed; allowed: "
                              + ", ".join(f"{k}=" for k in OPTIONS))
        kw, kind, _ = OPTIONS[key]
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


class RecordedSource(SequenceSource):
    """Look points = fixations detected in a gaze recording, with their durations.

    Parameters
    ----------
    path : the recording (see the module docstring); as a ``--source`` spec it may
        carry options after commas, ``gaze.csv,method=ivt,velocity=40``.
    method : "idt" (dispersion threshold, default) or "ivt" (velocity threshold).
    dispersion_deg, min_duration_s : I-DT thresholds (deg, s).
    velocity_deg_s, min_fixation_s, window_s : I-VT thresholds (deg/s, s, s).
    merge_gap_s, merge_distance_deg : consecutive fixations closer than
        ``merge_distance_deg`` (default: the dispersion threshold for I-DT, 1 deg for
        I-VT) across a gap of at most ``merge_gap_s`` (default 0.6 s, the longest
        blink) are one fixation: blinks and I-DT's cuts of long fixations do not
        make new look points.
    units, time_unit, screen_px, screen_m, distance_m : how to read the file.
    loop : after the last fixation start over (default: hold the last one).
    targeting : add the model's targeting error to the recorded points (default
        false: they are where the person's eyes landed, their error included).

    Attributes
    ----------
    detection : the :class:`~eyeviewer.sim.detect.Detection` (after merging).
    trace : the gaze read (:class:`GazeTrace`).
    """

    name = "recorded"

    def __init__(self, path: str | Path, method: str = "idt", *, dispersion_deg: float = 1.0,
                 min_duration_s: float = 0.1, velocity_deg_s: float = 30.0,
                 min_fixation_s: float = 0.06, window_s: float = 0.02,
                 merge_gap_s: float = 0.6, merge_distance_deg: float | None = None,
                 units: str = "auto", time_unit: str = "auto", screen_px: Any = None,
                 screen_m: Any = None, distance_m: float | None = None,
                 loop: bool = False, targeting: bool = False) -> None:
        opts: dict[str, Any] = {}
        if isinstance(path, str):
            path, opts = _parse_spec(path)
        kw: dict[str, Any] = dict(method=method, dispersion_deg=dispersion_deg,
                                  min_duration_s=min_duration_s, velocity_deg_s=velocity_deg_s,
                                  min_fixation_s=min_fixation_s, window_s=window_s,
                                  merge_gap_s=merge_gap_s, merge_distance_deg=merge_distance_deg,
                                  units=units, time_unit=time_unit, screen_px=screen_px,
                                  screen_m=screen_m, distance_m=distance_m, loop=loop,
                                  targeting=targeting)
        kw.update(opts)
        self.path = Path(path)
        self.method = str(kw["method"])
        if self.method == "idt":
            thresholds = {"dispersion_deg": kw["dispersion_deg"],
                          "min_duration_s": kw["min_duration_s"]}
            default_merge = float(kw["dispersion_deg"])
        elif self.method == "ivt":
            thresholds = {"velocity_deg_s": kw["velocity_deg_s"],
                          "min_fixation_s": kw["min_fixation_s"], "window_s": kw["window_s"]}
            default_merge = 1.0
        else:
            raise SourceError(f"recorded source method {self.method!r} is not allowed; "
                              "allowed: idt, ivt")
        self.thresholds = thresholds
        self.trace = read_gaze(self.path, units=kw["units"], time_unit=kw["time_unit"],
                               screen_px=kw["screen_px"], screen_m=kw["screen_m"],
                               distance_m=kw["distance_m"])
        try:
            det = detect(self.trace.t_s, self.trace.x_deg, self.trace.y_deg, self.method,
                         **thresholds)
        except DetectionError as e:
            raise SourceError(f"recorded source {self.path}: {e}") from None
        gap = float(kw["merge_gap_s"])
        dist = default_merge if kw["merge_distance_deg"] is None else float(kw["merge_distance_deg"])
        if not (math.isfinite(gap) and gap >= 0 and math.isfinite(dist) and dist >= 0):
            raise SourceError(f"merge_gap = {gap!r} s and merge_distance = {dist!r} deg must "
                              "be non-negative numbers")
        det.fixations = merge_fixations(det.fixations, max_gap_s=gap, max_distance_deg=dist)
        self.detection: Detection = det
        if not det.fixations:
            raise SourceError(f"no fixations found in {self.path} with {self.method} "
                              + ", ".join(f"{k} = {v:g}" for k, v in thresholds.items()))
        points = [LookPoint(f.x_deg, f.y_deg, f.duration_s) for f in det.fixations]
        super().__init__(points, loop=bool(kw["loop"]))
        self.exact = not bool(kw["targeting"])


__all__ = ["RecordedSource", "GazeTrace", "read_gaze", "OPTIONS", "TIME_NAMES", "X_NAMES",
           "Y_NAMES"]
