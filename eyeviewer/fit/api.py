"""``eyeviewer.fit``: the model's parameters from recordings, with intervals and a report."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..errors import BadInput
from ..analysis.measure import Labelled
from ..sim.params import Params
from .estimate import Estimates, estimate
from .segment import Detection, segment

#: the least valid data a fit needs (s)
MIN_VALID_S = 10.0


class FitError(BadInput, ValueError):
    """The recordings cannot be fitted (one line saying why)."""


@dataclass
class FitResult:
    """A fitted model: its :class:`Params`, every estimate, and what it was fitted to."""
    params: Params
    estimates: Estimates
    recordings: list[Labelled]
    names: list[str]
    detection: list[Detection | None] = field(default_factory=list)
    base_name: str = "human"

    def save(self, path: str | Path) -> Path:
        """Write the fitted preset (TOML, read by ``--preset``)."""
        from ..io.presets import save_preset
        desc = (f"Fitted by eyeviewer fit to {len(self.names)} recording(s): "
                + ", ".join(Path(n).name for n in self.names[:5])
                + (" ..." if len(self.names) > 5 else ""))
        return save_preset(self.params, path, desc)

    def report(self, path: str | Path, seed: int = 1) -> Path:
        """Write the self-contained HTML report (real against resynthesised)."""
        from .report import write_report
        return write_report(self, Path(path), seed)

    def summary_lines(self) -> list[str]:
        out = []
        for k, e in sorted(self.estimates.values.items()):
            iv = e.interval()
            if isinstance(e.value, float):
                s = f"{k} = {e.value:.4g}"
                if iv is not None and np.isfinite(e.se or np.nan):
                    s += f"  (95 % {iv[0]:.4g} to {iv[1]:.4g})"
            else:
                s = f"{k} = {e.value!r}"
            out.append(f"{s}   [{e.how}; n = {e.n}]")
        for k, why in sorted(self.estimates.kept.items()):
            out.append(f"{k}: kept at the base ({why})")
        return out


def fit(recordings: Sequence[Any], base: Params | str | None = "human", *,
        strict: bool = False, seed: int = 0, **geometry: Any) -> FitResult:
    """Fit the model to one person's (or tracker's) recordings, together.

    Parameters
    ----------
    recordings : paths (BIDS physio, CSV/TSV, lookAtPoint_EL .npy) or
        :class:`~eyeviewer.analysis.measure.Labelled` objects.  Unlabelled ones
        are segmented (:func:`eyeviewer.fit.segment.segment`).
    base : the preset whose values parameters the data cannot determine keep
        (a Params or a preset name/file; default the bundled ``human``).
    strict : raise :class:`FitError` if any parameter had to be kept at the base.
    geometry : screen geometry for pixel data (``screen_px``, ``screen_m``, ``distance_m``).
    """
    from ..io.presets import PresetError, load_preset
    from ..io.recordings import RecordingError, read_recording
    if not recordings:
        raise FitError("no recordings given")
    base_name = base if isinstance(base, str) else "given parameters"
    if base is None:
        base = Params()
        base_name = "defaults"
    elif isinstance(base, str):
        try:
            base = load_preset(base)
        except PresetError as e:
            raise FitError(str(e)) from None
    recs: list[Labelled] = []
    names: list[str] = []
    dets: list[Any] = []
    for r in recordings:
        if isinstance(r, Labelled):
            rec, labelled, name = r, bool((r.label >= 0).any()), "recording"
        else:
            try:
                rec, labelled = read_recording(r, **geometry)
            except RecordingError as e:
                raise FitError(str(e)) from None
            name = str(r)
        recs.append(rec)
        names.append(name)
        dets.append(None if labelled else "segment")
    rates = {round(r.rate_hz) for r in recs}
    if len(rates) > 1:
        raise FitError(f"recordings sampled at different rates ({sorted(rates)} Hz); fit one "
                       "tracker's recordings together")
    valid = sum(float(np.isfinite(r.x).sum()) / r.rate_hz for r in recs)
    if valid < MIN_VALID_S:
        raise FitError(f"{valid:.1f} s of valid gaze is too short to fit (need at least "
                       f"{MIN_VALID_S:g} s)")
    for i, d in enumerate(dets):
        if d is not None:
            recs[i], dets[i] = segment(recs[i])
    try:
        params, est = estimate(recs, base, seed)
    except (ValueError, ZeroDivisionError, FloatingPointError, np.linalg.LinAlgError) as e:
        # degenerate data an estimator cannot handle: one line, not a traceback
        raise FitError(f"cannot fit these recordings ({type(e).__name__}: {e})") from None
    if strict and est.kept:
        k, why = sorted(est.kept.items())[0]
        raise FitError(f"--strict: {len(est.kept)} parameter(s) kept at the base, e.g. {k} "
                       f"({why})")
    return FitResult(params, est, recs, names, dets, base_name)
