"""Reading gaze recordings to fit the model to: times, gaze (deg) and labels if any.

Formats: eyeviewer's BIDS physio files and other CSV/TSV files with a time column
and x, y (degrees, or pixels with a screen geometry; see
:func:`eyeviewer.sim.recorded.read_gaze`, which reads them), with an optional
``label`` column (``fixation``, ``saccade``, ``pso``, ``blink``; others are
ignored; case-insensitive); and lookAtPoint_EL's ``.npy`` files (Zemblys et al.
2018).  Missing samples are empty, ``n/a`` or NaN.
"""

from __future__ import annotations

import gzip
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.measure import CODES, OTHER, Labelled
from ..sim.recorded import read_gaze
from ..sim.sources import SourceError

LABEL_NAMES = ("label", "labels", "event", "evt_label", "trial_type")


class RecordingError(ValueError):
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
