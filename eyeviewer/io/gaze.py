"""Gaze data export: BIDS 1.11 eye-tracking physio files, or one CSV.

BIDS layout (ARCHITECTURE.md, gaze data format), all files directly in ``out``::

    sub-<id>_task-<source>_recording-eye1_physio.tsv.gz        samples, no header
    sub-<id>_task-<source>_recording-eye1_physio.json          sidecar
    sub-<id>_task-<source>_recording-eye1_physioevents.tsv.gz  onset, duration, trial_type
    sub-<id>_task-<source>_recording-eye1_physioevents.json

Missing values are written ``n/a`` (BIDS); floats are written with enough
digits to round-trip (timestamps to the nanosecond).  Files are written to a
staging folder and moved in only when all are complete.
"""

from __future__ import annotations

import gzip
import io
import json
import re
from pathlib import Path
from typing import IO, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import OutputRefused
from ..sim.recording import COLUMN_INFO, COLUMNS, LABELS, Recording
from .atomic import OutputError, atomic_file, atomic_files


class GazeWriteError(OutputRefused, OSError):
    """Gaze output cannot be written; the message says where and why."""


#: decimals per column (deg to 1e-6, i.e. 0.0036 arcsec; time to 1 ns)
_DECIMALS = {"timestamp": 9, "x_coordinate": 6, "y_coordinate": 6, "pupil_size": 5,
             "x_clean": 6, "y_clean": 6, "x_target": 6, "y_target": 6, "lid_openness": 5}


def _write_table(fh: IO[str], columns: dict[str, NDArray[Any]], names: tuple[str, ...],
                 sep: str, na: str, chunk: int = 100_000) -> None:
    """Rows of ``names`` joined by ``sep``; non-finite values written as ``na``.

    One printf-style format per row (about 3 us a row, several times faster than
    formatting column by column); NaN cells are then replaced by ``na``.
    """
    fmt = sep.join(f"%.{_DECIMALS[k]}f" if k in _DECIMALS else "%s" for k in names)
    n = len(next(iter(columns.values())))
    for start in range(0, n, chunk):
        cols = [columns[k][start:start + chunk].tolist() for k in names]
        text = "\n".join([fmt % row for row in zip(*cols)])
        if "nan" in text:   # only float cells can hold nan (labels are fixation/saccade/blink)
            text = (sep + text + "\n").replace(f"{sep}nan{sep}", f"{sep}{na}{sep}")
            text = text.replace(f"{sep}nan{sep}", f"{sep}{na}{sep}")[len(sep):-1]
        fh.write(text)
        fh.write("\n")


def _gzip_text(path: Path):  # deterministic gzip (no name, mtime 0)
    raw = open(path, "wb")
    gz = gzip.GzipFile(filename="", mode="wb", fileobj=raw, mtime=0, compresslevel=6)
    return raw, io.TextIOWrapper(gz, encoding="utf-8", newline="\n")


def bids_stem(subject: str, task: str) -> str:
    """``sub-<subject>_task-<task>_recording-eye1`` (labels made alphanumeric)."""
    def label(s: str) -> str:
        return re.sub(r"[^A-Za-z0-9]", "", s) or "x"
    return f"sub-{label(subject)}_task-{label(task)}_recording-eye1"


def physio_sidecar(rec: Recording) -> dict[str, Any]:
    """The ``_physio.json`` sidecar: BIDS fields plus the seed and every parameter."""
    side: dict[str, Any] = {
        "SamplingFrequency": rec.params.sampling.rate_hz,
        "StartTime": 0.0,
        "Columns": list(COLUMNS),
        "PhysioType": "eyetrack",
        "RecordedEye": "cyclopean",
        "SampleCoordinateSystem": "eye-in-head",
        "SampleCoordinateUnits": "deg",
        "EnvironmentCoordinates": "center",
        "Manufacturer": "eyeviewer (synthetic data)",
        "ManufacturersModelName": "eyeviewer procedural eye-movement model",
        "SoftwareVersions": _version(),
        "EyeviewerSeed": rec.seed,
        "EyeviewerSource": rec.source,
        "EyeviewerDuration": rec.duration_s,
        "EyeviewerParameters": rec.params.to_dict(),
        "EyeviewerNotes": ("Sampling periods are N(1000/F, period_sd_ms) ms clipped below at "
                           "clock.h_s, so SamplingFrequency is the nominal rate."),
    }
    for name in COLUMNS:
        unit, desc = COLUMN_INFO[name]
        entry: dict[str, Any] = {"Description": desc}
        if unit:
            entry["Units"] = unit
        if name == "label":
            entry["Levels"] = {k: f"ground-truth {k}" for k in LABELS}
        side[name] = entry
    return side


def events_sidecar() -> dict[str, Any]:
    return {
        "Columns": ["onset", "duration", "trial_type"],
        "Description": "Ground-truth oculomotor events of the simulation; fixations and "
                       "saccades are cut where a blink covers them, so events do not overlap.",
        "onset": {"Description": "event start, seconds from the start of the recording",
                  "Units": "s"},
        "duration": {"Description": "event duration", "Units": "s"},
        "trial_type": {"Description": "event kind",
                       "Levels": {k: f"ground-truth {k}" for k in LABELS}},
    }


def _version() -> str:
    from .. import __version__
    return f"eyeviewer {__version__}"


def write_bids(rec: Recording, out: Path, subject: str = "01",
               stem: str | None = None) -> list[Path]:
    """Write the four BIDS physio files of ``rec`` into ``out``; return their paths
    (``stem``: as in :func:`write_gaze`)."""
    cols = rec.to_columns()
    ev = rec.events
    names = gaze_file_names("bids", stem or bids_stem(subject, rec.source))
    with atomic_files(out) as stage:
        raw, fh = _gzip_text(stage / names[0])
        with raw, fh:
            _write_table(fh, cols, COLUMNS, "\t", "n/a")
        (stage / names[1]).write_text(json.dumps(physio_sidecar(rec), indent=2) + "\n")
        raw, fh = _gzip_text(stage / names[2])
        with raw, fh:
            for onset, dur, kind in ev:
                fh.write(f"{onset:.9f}\t{dur:.9f}\t{kind}\n")
        (stage / names[3]).write_text(json.dumps(events_sidecar(), indent=2) + "\n")
    return [out / n for n in names]


def write_csv(rec: Recording, out: Path, subject: str = "01",
              stem: str | None = None) -> list[Path]:
    """Write one CSV with a header and the export columns; events to a second CSV."""
    path, epath = (out / n for n in gaze_file_names("csv", stem or bids_stem(subject,
                                                                            rec.source)))
    with atomic_files(out) as stage:
        with open(stage / path.name, "w", newline="\n") as fh:
            fh.write(",".join(COLUMNS) + "\n")
            _write_table(fh, rec.to_columns(), COLUMNS, ",", "")
        with open(stage / epath.name, "w", newline="\n") as fh:
            fh.write("onset,duration,trial_type\n")
            for onset, dur, kind in rec.events:
                fh.write(f"{onset:.9f},{dur:.9f},{kind}\n")
    return [path, epath]


def gaze_file_names(fmt: str, stem: str) -> list[str]:
    """The names of the files :func:`write_gaze` writes for ``fmt`` ("bids", "csv")
    with file name stem ``stem``, in the order it returns them."""
    if fmt == "bids":
        return [f"{stem}_physio.tsv.gz", f"{stem}_physio.json",
                f"{stem}_physioevents.tsv.gz", f"{stem}_physioevents.json"]
    if fmt == "csv":
        return [f"{stem}_gaze.csv", f"{stem}_events.csv"]
    raise ValueError(f"format {fmt!r} has no stem naming; allowed: bids, csv")


def write_gaze(rec: Recording, out: Path, fmt: str = "bids", subject: str = "01",
               stem: str | None = None) -> list[Path]:
    """Write ``rec`` as ``fmt`` ("bids", "csv" or "asc") into folder ``out``.

    ``stem``: the files' names start with it instead of the BIDS
    ``sub-<subject>_task-<source>_recording-eye1`` (``eyeviewer export --gaze``
    names them after the video: ``eye.mp4`` -> ``eye_physio.tsv.gz`` ...; "bids"
    and "csv" only).  Raises :class:`GazeWriteError` (one-line message) if
    ``out`` cannot be written.
    """
    out = Path(out)
    if stem is not None and fmt not in ("bids", "csv"):
        raise ValueError(f"stem= is for the bids and csv formats, not {fmt!r}")
    try:
        if fmt == "bids":
            return write_bids(rec, out, subject, stem=stem)
        if fmt == "csv":
            return write_csv(rec, out, subject, stem=stem)
        if fmt == "asc":
            from .asc import write_asc
            return write_asc(rec, out, subject)
    except OutputError as e:
        raise GazeWriteError(str(e)) from None
    except OSError as e:
        raise GazeWriteError(f"cannot write {out}: {e.strerror or e}") from None
    raise GazeWriteError(f"format {fmt!r} is not allowed; allowed: bids, csv, asc")


def read_bids_physio(path: str | Path) -> tuple[dict[str, NDArray[Any]], dict[str, Any]]:
    """Read an eyeviewer/BIDS ``_physio.tsv.gz`` (and its sidecar) into columns."""
    path = Path(path)
    side_path = Path(str(path).replace(".tsv.gz", ".json"))
    side = json.loads(side_path.read_text())
    names = side["Columns"]
    with gzip.open(path, "rt") as fh:
        rows = [line.rstrip("\n").split("\t") for line in fh if line.strip()]
    cols: dict[str, NDArray[Any]] = {}
    for j, name in enumerate(names):
        vals = [r[j] for r in rows]
        if name == "label":
            cols[name] = np.asarray(vals)
        else:
            cols[name] = np.array([np.nan if v == "n/a" else float(v) for v in vals])
    return cols, side


__all__ = ["GazeWriteError", "write_gaze", "gaze_file_names", "write_bids", "write_csv", "read_bids_physio",
           "bids_stem", "physio_sidecar", "atomic_file"]
