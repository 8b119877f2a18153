"""Interval schedules on their own streams: blinks, and the tracker's data losses."""

from __future__ import annotations

from typing import Callable

import numpy as np

from .distributions import duration_draw, lognormal_median, truncated_normal_mean
from .params import Params
from .timeline import Segments


class _Schedule:
    """Intervals generated forward from their own stream; ``rows`` holds them."""

    COLUMNS: tuple[str, ...] = ("t0", "t1")

    def __init__(self, params: Params, rng: np.random.Generator,
                 grid: Callable[..., int]) -> None:
        self.params = params
        self._rng = rng
        self._grid = grid
        self.rows = Segments({k: np.int64 for k in self.COLUMNS})
        self._cursor = 0


class BlinkSchedule(_Schedule):
    """Blinks: onsets at exponential gaps, durations from the blink model, fast closing.

    Rows ``(t0, tc, t1)``: onset, end of closing, end (int64 ns on the h grid).
    """

    COLUMNS = ("t0", "tc", "t1")

    def extend(self, t_ns: int) -> None:
        b = self.params.blink
        while self._cursor <= t_ns:
            if b.rate_per_min <= 0:
                self._cursor = t_ns + 1
                return
            rng = self._rng
            lo, hi = b.duration_min_ms, b.duration_max_ms
            if b.duration_family == "truncnormal":
                mean_ms = truncated_normal_mean(b.duration_mean_ms, b.duration_sd_ms, lo, hi)
            else:
                mean_ms = min(max(b.duration_mean_ms, lo), hi)
            gap_mean = max(60.0 / b.rate_per_min - mean_ms * 1e-3, 0.05)
            # intervals are capped at 1e7 s (116 days) to stay far inside int64 ns
            onset = self._cursor + self._grid(min(rng.exponential(gap_mean), 1e7), False)
            dur = duration_draw(rng, b.duration_family, b.duration_mean_ms, b.duration_sd_ms,
                                lo, hi) * 1e-3
            total = self._grid(dur)
            close = min(self._grid(b.closing_fraction * dur), total - 1)
            self.rows.append(t0=onset, tc=onset + max(close, 1), t1=onset + total)
            self._cursor = onset + total


class LossSchedule(_Schedule):
    """Random data loss besides blinks: Poisson onsets, lognormal durations (SD 1 log unit)."""

    def extend(self, t_ns: int) -> None:
        tr = self.params.tracker
        while self._cursor <= t_ns:
            if tr.dropout_rate_per_min <= 0:
                self._cursor = t_ns + 1
                return
            onset = self._cursor + self._grid(
                min(self._rng.exponential(60.0 / tr.dropout_rate_per_min), 1e7), False)
            dur = min(lognormal_median(self._rng, tr.dropout_median_ms, 1.0), 60_000.0) * 1e-3
            self.rows.append(t0=onset, t1=onset + self._grid(dur))
            self._cursor = int(self.rows.last("t1"))


def covered(t: np.ndarray, t0: np.ndarray, t1: np.ndarray) -> np.ndarray:
    """Boolean mask of the (sorted) times ``t`` inside any interval [t0, t1)."""
    mask = np.zeros(t.shape, dtype=bool)
    if t.size == 0 or t0.size == 0:
        return mask
    first = int(np.searchsorted(t1, t[0], side="right"))
    last = int(np.searchsorted(t0, t[-1], side="right"))
    if last > first:
        ka = np.searchsorted(t, t0[first:last], side="left")
        kb = np.searchsorted(t, t1[first:last], side="left")
        d = np.zeros(t.size + 1, dtype=np.int64)
        np.add.at(d, ka, 1)
        np.add.at(d, kb, -1)
        mask = np.cumsum(d[:-1]) > 0
    return mask
