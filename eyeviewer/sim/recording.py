"""Samples, ground-truth events and the :class:`Recording` of a batch run."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from .params import Params

NS = 1_000_000_000
LABELS = ("fixation", "saccade", "blink", "pso")

#: Export columns, in order (ARCHITECTURE.md, gaze data format).
COLUMNS = ("timestamp", "x_coordinate", "y_coordinate", "pupil_size", "x_clean", "y_clean",
           "x_target", "y_target", "lid_openness", "label")

COLUMN_INFO: dict[str, tuple[str, str]] = {
    "timestamp": ("s", "sample time from the start of the recording"),
    "x_coordinate": ("deg", "tracked horizontal gaze (+ right), with tracker noise; NaN when lost"),
    "y_coordinate": ("deg", "tracked vertical gaze (+ up), with tracker noise; NaN when lost"),
    "pupil_size": ("mm", "tracked pupil diameter; NaN when lost"),
    "x_clean": ("deg", "horizontal eye position without tracker noise"),
    "y_clean": ("deg", "vertical eye position without tracker noise"),
    "x_target": ("deg", "horizontal look point (the current target)"),
    "y_target": ("deg", "vertical look point (the current target)"),
    "lid_openness": ("1", "eyelid openness, 1 open to 0 shut"),
    "label": ("", "ground truth: fixation, saccade, blink or pso (post-saccadic oscillation)"),
}


class SampleBlock:
    """Tracker samples as columns of equal length (int64 ns times, float64 values)."""

    KEYS = ("t_ns", "x", "y", "pupil_tracked", "x_clean", "y_clean", "x_target", "y_target",
            "lid", "label")

    def __init__(self, cols: dict[str, NDArray[Any]]) -> None:
        self.cols = {k: cols[k] for k in self.KEYS}

    def __len__(self) -> int:
        return int(self.cols["t_ns"].size)

    def __getitem__(self, key: str) -> NDArray[Any]:
        return self.cols[key]

    @classmethod
    def empty(cls) -> "SampleBlock":
        cols: dict[str, NDArray[Any]] = {k: np.zeros(0) for k in cls.KEYS}
        cols["t_ns"] = np.zeros(0, dtype=np.int64)
        cols["label"] = np.zeros(0, dtype=np.int8)
        return cls(cols)

    @classmethod
    def concat(cls, blocks: list["SampleBlock"]) -> "SampleBlock":
        if not blocks:
            return cls.empty()
        if len(blocks) == 1:
            return blocks[0]
        return cls({k: np.concatenate([b.cols[k] for b in blocks]) for k in cls.KEYS})

    def to_columns(self) -> dict[str, NDArray[Any]]:
        """The export columns (see :data:`COLUMNS`) as 1-D arrays."""
        c = self.cols
        return {
            "timestamp": c["t_ns"] / NS,
            "x_coordinate": c["x"], "y_coordinate": c["y"], "pupil_size": c["pupil_tracked"],
            "x_clean": c["x_clean"], "y_clean": c["y_clean"],
            "x_target": c["x_target"], "y_target": c["y_target"],
            "lid_openness": c["lid"],
            "label": np.asarray(LABELS, dtype=object)[c["label"]].astype(str),
        }


def build_events(seg_t0: NDArray[np.int64], seg_t1: NDArray[np.int64], seg_kind: NDArray[np.int8],
                 blink_t0: NDArray[np.int64] | None, blink_t1: NDArray[np.int64] | None,
                 end_ns: int) -> list[tuple[float, float, str]]:
    """Ground-truth events up to ``end_ns``: ``(onset_s, duration_s, trial_type)``.

    Fixations and saccades are cut where a blink covers them, so that the events
    do not overlap and agree with the per-sample labels (a sample is a blink if
    it falls inside a blink, else the kind of the segment that holds it).
    """
    intervals: list[tuple[int, int, str]] = []
    blinks: list[tuple[int, int]] = []
    if blink_t0 is not None and blink_t1 is not None:
        blinks = [(int(a), min(int(b), end_ns)) for a, b in zip(blink_t0, blink_t1) if a <= end_ns]
    bstarts = np.array([b[0] for b in blinks], dtype=np.int64)
    for a, b, k in zip(seg_t0, seg_t1, seg_kind):
        a, b = int(a), min(int(b), end_ns)
        if a > end_ns or b <= a:
            continue
        name = LABELS[int(k)]
        j = max(int(np.searchsorted(bstarts, a, side="right")) - 1, 0)
        cur = a
        while j < len(blinks) and blinks[j][0] < b:
            ba, bb = blinks[j]
            if bb > cur:
                if ba > cur:
                    intervals.append((cur, ba, name))
                cur = max(cur, bb)
            j += 1
        if cur < b:
            intervals.append((cur, b, name))
    intervals += [(a, b, "blink") for a, b in blinks if b > a]
    intervals.sort()
    return [(a / NS, (b - a) / NS, name) for a, b, name in intervals]


@dataclass
class Recording:
    """A simulated recording: samples, ground-truth events, and how it was made."""
    samples: SampleBlock
    events: list[tuple[float, float, str]]
    params: "Params"
    seed: int
    source: str
    duration_s: float

    def __len__(self) -> int:
        return len(self.samples)

    def to_columns(self) -> dict[str, NDArray[Any]]:
        """The export columns (``timestamp`` s, gaze deg, ``pupil_size`` mm, ...)."""
        return self.samples.to_columns()

    @property
    def t_s(self) -> NDArray[np.float64]:
        return self.samples["t_ns"] / NS
