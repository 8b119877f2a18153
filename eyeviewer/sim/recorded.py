"""Recorded gaze as a look point source: the pipeline of the chapter's Fig. 16.1.

recorded gaze -> fixations (I-DT or I-VT, :mod:`eyeviewer.sim.detect`) -> look
points with their fixation durations -> the simulator adds saccades, jitter,
blinks and tracker noise.

The source takes the gaze as arrays (times in s, gaze in deg); reading files is
:func:`eyeviewer.io.recordings.read_gaze`'s job, and the ``--source
recorded:FILE,key=value`` spelling is parsed by :mod:`eyeviewer.source_spec`.
Every error is a :class:`SourceError` with one line.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from .detect import Detection, DetectionError, detect, merge_fixations
from .sources import LookPoint, SequenceSource, SourceError


class RecordedSource(SequenceSource):
    """Look points = fixations detected in recorded gaze, with their durations.

    Parameters
    ----------
    t_s, x_deg, y_deg : the recording: sample times (s, increasing) and gaze (deg;
        NaN where lost), 1-D arrays of one length.
    method : "idt" (dispersion threshold, default) or "ivt" (velocity threshold).
    dispersion_deg, min_duration_s : I-DT thresholds (deg, s).
    velocity_deg_s, min_fixation_s, window_s : I-VT thresholds (deg/s, s, s).
    merge_gap_s, merge_distance_deg : consecutive fixations closer than
        ``merge_distance_deg`` (default: the dispersion threshold for I-DT, 1 deg for
        I-VT) across a gap of at most ``merge_gap_s`` (default 0.6 s, the longest
        blink) are one fixation: blinks and I-DT's cuts of long fixations do not
        make new look points.
    loop : after the last fixation start over (default: hold the last one).
    targeting : add the model's targeting error to the recorded points (default
        false: they are where the person's eyes landed, their error included).
    origin : what the gaze came from (a file name), for messages.

    Attributes
    ----------
    detection : the :class:`~eyeviewer.sim.detect.Detection` (after merging).
    thresholds : the detector's thresholds, by keyword.
    """

    name = "recorded"

    def __init__(self, t_s: ArrayLike, x_deg: ArrayLike, y_deg: ArrayLike,
                 method: str = "idt", *, dispersion_deg: float = 1.0,
                 min_duration_s: float = 0.1, velocity_deg_s: float = 30.0,
                 min_fixation_s: float = 0.06, window_s: float = 0.02,
                 merge_gap_s: float = 0.6, merge_distance_deg: float | None = None,
                 loop: bool = False, targeting: bool = False,
                 origin: str = "the recorded gaze") -> None:
        self.origin = str(origin)
        self.method = str(method)
        thresholds: dict[str, float]
        if self.method == "idt":
            thresholds = {"dispersion_deg": dispersion_deg, "min_duration_s": min_duration_s}
            default_merge = float(dispersion_deg)
        elif self.method == "ivt":
            thresholds = {"velocity_deg_s": velocity_deg_s, "min_fixation_s": min_fixation_s,
                          "window_s": window_s}
            default_merge = 1.0
        else:
            raise SourceError(f"recorded source method {self.method!r} is not allowed; "
                              "allowed: idt, ivt")
        self.thresholds = thresholds
        try:
            det = detect(np.asarray(t_s, dtype=np.float64), np.asarray(x_deg, dtype=np.float64),
                         np.asarray(y_deg, dtype=np.float64), self.method, **thresholds)
        except DetectionError as e:
            raise SourceError(f"recorded source {self.origin}: {e}") from None
        gap = float(merge_gap_s)
        dist = default_merge if merge_distance_deg is None else float(merge_distance_deg)
        if not (math.isfinite(gap) and gap >= 0 and math.isfinite(dist) and dist >= 0):
            raise SourceError(f"merge_gap = {gap!r} s and merge_distance = {dist!r} deg must "
                              "be non-negative numbers")
        det.fixations = merge_fixations(det.fixations, max_gap_s=gap, max_distance_deg=dist)
        self.detection: Detection = det
        if not det.fixations:
            raise SourceError(f"no fixations found in {self.origin} with {self.method} "
                              + ", ".join(f"{k} = {v:g}" for k, v in thresholds.items()))
        points = [LookPoint(f.x_deg, f.y_deg, f.duration_s) for f in det.fixations]
        super().__init__(points, loop=bool(loop))
        self.exact = not bool(targeting)


__all__ = ["RecordedSource"]
