"""Reading gaze recordings to fit the model to: times, gaze (deg) and labels if any.

Formats: eyeviewer's BIDS physio files and other CSV/TSV files with a time column
and x, y (degrees, or pixels with a screen geometry; see
:func:`eyeviewer.sim.recorded.read_gaze`, which reads them), with an optional
``label`` column (``fixation``, ``saccade``, ``pso``, ``blink``; others are
ignored; case-insensitive); EyeLink ASC (read with pymovements; gaze in pixels,
converted with the screen geometry from eyeviewer's own header line or from the
``screen_m`` and ``distance_m`` options; the tracker's own events are not used as
labels: the fit segments the samples itself); and lookAtPoint_EL's ``.npy`` files
(Zemblys et al. 2018).  Missing samples are empty, ``n/a`` or NaN.
"""

from __future__ import annotations

import gzip
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import BadInput
from ..analysis.measure import CODES, OTHER, Labelled
from ..sim.recorded import read_gaze
from ..sim.sources import SourceError

LABEL_NAMES = ("label", "labels", "event", "evt_label", "trial_type")


class RecordingError(BadInput, ValueError):
    """A recording cannot be read (one line naming the file and what is wrong)."""


def _label_column(path: Path, n: int) -> np.ndarray | None:
    """The label column of a CSV/TSV (also .gz) as codes, or None if it has none."""
    opener = gzip.open if path.suffix == ".gz" else open
    try:
        with opener(path, "rt", encoding="utf-8-sig") as fh:   # type: ignore[operator]
            lines = [ln.rstrip("\r\n") for ln in fh if ln.strip() and not ln.startswith("#")]
    except (OSError, UnicodeDecodeError):
        return None
    names: list[str] | None = None
    side = Path(str(path).replace(".tsv.gz", ".json").replace(".tsv", ".json"))
    if side != path and side.exists():
        import json
        try:
            names = [str(c) for c in json.loads(side.read_text()).get("Columns", [])]
        except (OSError, ValueError):
            names = None
    sep = max(("\t", ",", ";"), key=lambda s: lines[0].count(s)) if lines else "\t"
    first = lines[0].split(sep) if lines else []
    header = any(c.strip().lower() in LABEL_NAMES for c in first)
    if names is None and header:
        names = [c.strip() for c in first]
    if not names:
        return None
    low = [c.lower() for c in names]
    j = next((low.index(k) for k in LABEL_NAMES if k in low), None)
    if j is None:
        return None
    rows = lines[1:] if header else lines
    vals = [r.split(sep)[j].strip().lower() if len(r.split(sep)) > j else "" for r in rows]
    if len(vals) != n:
        return None
    return np.array([CODES.get(v, OTHER) for v in vals], dtype=np.int8)


def _read_asc(path: Path, geometry: dict[str, Any]) -> Labelled:
    import re
    import warnings

    from ..sim.geometry import pixels_to_deg
    try:
        import pymovements as pm
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            gaze = pm.gaze.from_asc(path)
    except Exception as e:  # noqa: BLE001 - pymovements raises many kinds on bad files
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
    x, y = pixels_to_deg(xy[:, 0], xy[:, 1], screen_px=tuple(screen_px),  # type: ignore[arg-type]
                         screen_m=tuple(screen_m), distance_m=float(dist))  # type: ignore[arg-type]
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
    lab = _label_column(path, tr.t_s.size)
    labelled = lab is not None
    if lab is not None and not (lab == CODES["fixation"]).any():
        raise RecordingError(f"{path}: the label column holds no fixation; allowed labels: "
                             "fixation, saccade, pso, blink")
    if lab is None:
        lab = np.full(tr.t_s.size, OTHER, dtype=np.int8)
    return Labelled(tr.t_s, tr.x_deg, tr.y_deg, lab), labelled
