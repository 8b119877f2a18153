"""BIDS file naming for gaze data, in one place (BIDS 1.11 eye-tracking physio).

A recording's files share one *stem*: ``sub-<label>[_ses-<label>]_task-<label>
[_run-<index>]_recording-eye1`` (or, for gaze written beside a video, the video's
own stem).  Each format adds its suffixes::

    bids  <stem>_physio.tsv.gz  <stem>_physio.json  <stem>_physioevents.tsv.gz
          <stem>_physioevents.json
    csv   <stem>_gaze.csv  <stem>_events.csv
    asc   <stem>.asc

BIDS labels are alphanumeric (``[A-Za-z0-9]+``); a label given by a person is
refused otherwise (:func:`check_label`), while the task label, which eyeviewer
makes from the look-point source's name, is cleaned (:func:`task_label`).
"""

from __future__ import annotations

import re

FORMATS = ("bids", "csv", "asc")
RECORDING = "eye1"
_LABEL = re.compile(r"[A-Za-z0-9]+")


class BidsLabelError(ValueError):
    """A BIDS entity label that is not alphanumeric (one-line message)."""


def check_label(entity: str, value: str) -> str:
    """``value`` if it is a valid BIDS label for ``entity``, else :class:`BidsLabelError`."""
    if not _LABEL.fullmatch(value):
        raise BidsLabelError(f"{entity} label {value!r} is not allowed: BIDS labels are "
                             "letters and digits only (A-Z, a-z, 0-9), e.g. 01 or pilot3")
    return value


def task_label(source: str) -> str:
    """A task label made from a source name (``script:eye.csv`` -> ``scripteyecsv``)."""
    return re.sub(r"[^A-Za-z0-9]", "", source) or "x"


def bids_stem(subject: str, task: str, session: str | None = None,
              run: int | None = None) -> str:
    """``sub-<subject>[_ses-<session>]_task-<task>[_run-<run>]_recording-eye1``.

    ``subject`` and ``session`` must be labels (:func:`check_label`); ``task`` is
    cleaned with :func:`task_label`.
    """
    parts = [f"sub-{check_label('subject', subject)}"]
    if session is not None:
        parts.append(f"ses-{check_label('session', session)}")
    parts.append(f"task-{task_label(task)}")
    if run is not None:
        if run < 0:
            raise BidsLabelError(f"run index {run} is not allowed: a whole number >= 0")
        parts.append(f"run-{run:02d}")
    parts.append(f"recording-{RECORDING}")
    return "_".join(parts)


def gaze_names(fmt: str, stem: str) -> list[str]:
    """The file names ``fmt`` writes for ``stem``, samples first."""
    if fmt == "bids":
        return [f"{stem}_physio.tsv.gz", f"{stem}_physio.json",
                f"{stem}_physioevents.tsv.gz", f"{stem}_physioevents.json"]
    if fmt == "csv":
        return [f"{stem}_gaze.csv", f"{stem}_events.csv"]
    if fmt == "asc":
        return [f"{stem}.asc"]
    raise ValueError(f"format {fmt!r} is not allowed; allowed: {', '.join(FORMATS)}")


def sidecar_of(physio: str) -> str:
    """The JSON sidecar name of a ``.tsv.gz`` or ``.tsv`` file name."""
    for ext in (".tsv.gz", ".tsv"):
        if physio.endswith(ext):
            return physio[:-len(ext)] + ".json"
    raise ValueError(f"{physio!r} is not a .tsv or .tsv.gz file name")


__all__ = ["FORMATS", "BidsLabelError", "check_label", "task_label", "bids_stem", "gaze_names",
           "sidecar_of"]
