"""Reading gaze recordings: the one reader of gaze files, for recorded sources and the fit.

:func:`read_gaze` reads times (s) and gaze (deg), and the label column if there is
one, from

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
  x_px, gaze_x_px, ...`` (see :data:`X_NAMES`); labels the first of
  :data:`LABEL_NAMES`.  Without a header the first three columns are time, x, y.
  ``n/a``, ``nan`` and empty cells are lost samples.
* Units.  Gaze is in degrees unless a column name says pixels (``px``, ``pix``)
  or ``units=px`` is given; pixels need ``screen_px`` (width x height), ``screen_m``
  (width x height in metres) and ``distance_m``; they are converted with
  :func:`eyeviewer.sim.geometry.pixels_to_deg` (origin top left, y down; the
  screen centre is straight ahead).  Time is in seconds, unless the column name
  ends in ``_ms``/``_us`` or ``time_unit`` says otherwise; with ``time_unit=auto``
  (default) an unnamed unit is guessed from the median sampling period:
  >= 100 -> microseconds, >= 0.25 -> milliseconds, else seconds (eye trackers
  sample at 4 Hz to 10 kHz, so the three ranges do not overlap).

Every error of :func:`read_gaze` is a :class:`~eyeviewer.sim.sources.SourceError`
with one line that names the file, the line and the value.

:func:`read_recording` reads a recording to fit the model to: the files above
(with their ``label`` column: ``fixation``, ``saccade``, ``pso``, ``blink``;
others are ignored; case-insensitive); EyeLink ASC (read with pymovements; gaze
in pixels, converted with the screen geometry from eyeviewer's own header line
or from the ``screen_m`` and ``distance_m`` options; the tracker's own events
are not used as labels: the fit segments the samples itself); and
lookAtPoint_EL's ``.npy`` files (Zemblys et al. 2018).  Its errors are
:class:`RecordingError`.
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

from ..errors import BadInput
from ..analysis.measure import CODES, OTHER, Labelled
from ..sim.geometry import pixels_to_deg
from ..sim.sources import SourceError

TIME_NAMES = ("timestamp", "time", "time_s", "t", "t_s", "time_ms", "t_ms", "timestamp_ms",
              "time_us", "timestamp_us")
X_NAMES = ("x_coordinate", "x_deg", "x", "gaze_x", "gaze_x_deg", "x_gaze", "gx", "x_px",
           "gaze_x_px", "x_pix", "x_pixel", "x_clean")
Y_NAMES = ("y_coordinate", "y_deg", "y", "gaze_y", "gaze_y_deg", "y_gaze", "gy", "y_px",
           "gaze_y_px", "y_pix", "y_pixel", "y_clean")
LABEL_NAMES = ("label", "labels", "event", "evt_label", "trial_type")

#: the keyword arguments of :func:`read_gaze` that say how to read a file
READ_OPTIONS = ("units", "time_unit", "screen_px", "screen_m", "distance_m")

#: bytes looked at to tell a text file from a binary one
_SNIFF = 65536


class RecordingError(BadInput, ValueError):
    """A recording cannot be read (one line naming the file and what is wrong)."""


@dataclass
class GazeTrace:
    """Gaze read from a file: times (s, from the first sample) and gaze (deg).

    ``labels`` holds the label column's cells (stripped, lower case), one per
    sample, or None when the file has no label column.
    """
    t_s: NDArray[np.float64]
    x_deg: NDArray[np.float64]
    y_deg: NDArray[np.float64]
    path: Path
    labels: NDArray[np.str_] | None = None


def _clip(text: str, n: int = 40) -> str:
    """At most ``n`` printable characters of a cell, for a one-line message."""
    text = "".join(c if c.isprintable() else "?" for c in text)
    return text if len(text) <= n else text[: n - 3] + "..."


# ------------------------------------------------------------------ reading
def _open_text(path: Path) -> list[str]:
    try:
        if path.name.endswith(".gz"):
            with gzip.open(path, "rb") as fh:
                data = fh.read()
        else:
            data = path.read_bytes()
    except FileNotFoundError:
        raise SourceError(f"recorded gaze file {path} does not exist") from None
    except (OSError, EOFError) as e:
        msg = getattr(e, "strerror", None) or str(e)
        raise SourceError(f"cannot read recorded gaze file {path}: {msg}") from None
    if b"\0" in data[:_SNIFF]:     # text never holds NUL; echoing binary garbles terminals
        raise SourceError(f"recorded gaze file {path} is binary, not text; expected CSV or "
                          "TSV (also .gz) with time, x, y columns")
    return data.decode("utf-8-sig", errors="replace").splitlines()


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
                raise SourceError(f"{path}:{linenos[i]}: {name} value {_clip(cells[i])!r} "
                                  "is not a number") from None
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
            geometry: dict[str, Any], time_scale: float,
            labels: NDArray[np.str_] | None) -> GazeTrace:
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
    return GazeTrace(t, np.asarray(x, float), np.asarray(y, float), path, labels)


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
    """Read a gaze recording (see the module docstring) into times (s) and gaze (deg).

    Raises :class:`SourceError` (one line: the file, the line, the value).
    """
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
        li = _pick(names, LABEL_NAMES)
        if xi is None or yi is None:
            raise SourceError(f"{path}: no gaze columns among {_clip(', '.join(names), 80)}; "
                              f"expected e.g. x_coordinate/y_coordinate or x/y")
    else:
        if ncol < 3:
            raise SourceError(f"{path}:{data[0][0]}: expected time, x, y columns, got {ncol}")
        ti, xi, yi, li = 0, 1, 2, None
    need = max(i for i in (ti, xi, yi) if i is not None)
    tcells, xcells, ycells, lcells, linenos = [], [], [], [], []
    for lineno, line in data:
        cells = _split(line, sep)
        if len(cells) <= need:
            raise SourceError(f"{path}:{lineno}: expected at least {need + 1} columns, got "
                              f"{len(cells)}")
        if ti is not None:
            tcells.append(cells[ti])
        xcells.append(cells[xi])
        ycells.append(cells[yi])
        if li is not None:
            lcells.append(cells[li].lower() if li < len(cells) else "")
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
        raise SourceError(f"{path}: no time column among {_clip(', '.join(names), 80)}; "
                          "expected one of "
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
    labels = np.array(lcells, dtype=np.str_) if li is not None else None
    return _finish(path, t, x, y, linenos, pixels, geometry, scale, labels)



# -------------------------------------------------------------- the fit's
def _read_asc(path: Path, geometry: dict[str, Any]) -> Labelled:
    import warnings
    try:
        import pymovements as pm
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            gaze = pm.gaze.from_asc(path)
    except Exception as e:  # pymovements raises many kinds on bad files
        raise RecordingError(f"{path}: not a readable EyeLink ASC file ({e})") from None
    smp = gaze.samples
    if smp.height < 2 or "pixel" not in smp.columns:
        raise RecordingError(f"{path}: no gaze samples in pixels found")
    t = np.asarray(smp["time"].to_numpy(), dtype=np.float64) / 1000.0
    xy = np.array([v if v is not None else [np.nan, np.nan]
                   for v in smp["pixel"].to_list()], dtype=np.float64).reshape(-1, 2)
    res = gaze.experiment.screen.resolution if gaze.experiment else None
    screen_px = geometry.get("screen_px") or res
    screen_m, dist = geometry.get("screen_m"), geometry.get("distance_m")
    if screen_m is None or dist is None:
        with open(path, encoding="utf-8", errors="replace") as fh:
            for line in fh:
                m = re.search(r"EYEVIEWER_SCREEN\s+(\d+)\s+(\d+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)",
                              line)
                if m:
                    screen_px = screen_px or (int(m[1]), int(m[2]))
                    screen_m = screen_m or (float(m[3]), float(m[4]))
                    dist = dist if dist is not None else float(m[5])
                    break
                if line.startswith(("START", "SSACC", "SFIX")):
                    break
    if screen_px is None or screen_m is None or dist is None:
        raise RecordingError(f"{path}: gaze is in pixels; give the screen geometry "
                             "(--screen-m WxH in metres and --distance-m)")
    if isinstance(screen_m, str):
        screen_m = tuple(float(v) for v in screen_m.lower().split("x"))
    if isinstance(screen_px, str):
        screen_px = tuple(int(v) for v in screen_px.lower().split("x"))
    x, y = pixels_to_deg(xy[:, 0], xy[:, 1], screen_px=tuple(screen_px),
                         screen_m=tuple(screen_m), distance_m=float(dist))
    if np.any(np.diff(t) <= 0):
        raise RecordingError(f"{path}: sample times do not increase")
    if not np.isfinite(x).any():
        raise RecordingError(f"{path}: holds no valid gaze samples")
    return Labelled(t - t[0], x, y, np.full(t.size, OTHER, dtype=np.int8))


def read_recording(path: str | Path, **geometry: Any) -> tuple[Labelled, bool]:
    """``(recording, labelled)``: labelled is False when the file holds no labels."""
    path = Path(path)
    if not path.exists():
        raise RecordingError(f"{path}: no such file")
    if path.suffix == ".npy":
        from ..analysis.datasets import load_lookatpoint
        try:
            return load_lookatpoint(path), True
        except (ValueError, KeyError, OSError, IndexError, TypeError) as e:
            raise RecordingError(f"{path}: not a lookAtPoint_EL .npy recording ({e})") from None
    if path.suffix.lower() == ".asc":
        return _read_asc(path, geometry), False
    try:
        tr = read_gaze(path, **geometry)
    except SourceError as e:
        raise RecordingError(str(e)) from None
    labelled = tr.labels is not None
    lab = (None if tr.labels is None
           else np.array([CODES.get(v, OTHER) for v in tr.labels], dtype=np.int8))
    if lab is not None and not (lab == CODES["fixation"]).any():
        raise RecordingError(f"{path}: the label column holds no fixation; allowed labels: "
                             "fixation, saccade, pso, blink")
    if lab is None:
        lab = np.full(tr.t_s.size, OTHER, dtype=np.int8)
    return Labelled(tr.t_s, tr.x_deg, tr.y_deg, lab), labelled
