"""Readers for reference recordings used to validate the model."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .measure import BLINK, FIX, OTHER, PSO, SAC, Labelled

#: lookAtPoint_EL's ``evt`` codes to ours (4, pursuit, and 0, undefined, are OTHER)
_LOOKATPOINT = {0: OTHER, 1: FIX, 2: SAC, 3: PSO, 4: OTHER, 5: BLINK}
#: the recordings that are fully hand-labelled (S3 was coded only approximately)
LOOKATPOINT_SUBJECTS = (1, 2, 4, 5, 6)


def load_lookatpoint(path: str | Path) -> Labelled:
    """One lookAtPoint_EL recording (Zemblys et al. 2018; MIT): +y flipped to up."""
    d = np.load(Path(path))
    need = ("t", "x", "y", "status", "evt")
    if d.dtype.names is None or any(n not in d.dtype.names for n in need):
        raise ValueError("fields " + ", ".join(need) + " are needed")
    lut = np.full(256, OTHER, dtype=np.int8)
    for k, v in _LOOKATPOINT.items():
        lut[k] = v
    x = d["x"].astype(np.float64)
    y = -d["y"].astype(np.float64)
    lost = ~d["status"].astype(bool) | ~np.isfinite(x) | ~np.isfinite(y)
    x[lost] = np.nan
    y[lost] = np.nan
    return Labelled(d["t"].astype(np.float64), x, y,
                    lut[np.clip(d["evt"].astype(np.int64), 0, 255)])


def lookatpoint_set(folder: str | Path) -> list[Labelled]:
    """The fully labelled lookAtPoint_EL recordings in ``folder`` (S1, S2, S4, S5, S6)."""
    folder = Path(folder)
    return [load_lookatpoint(folder / f"lookAtPoint_EL_S{s}.npy") for s in LOOKATPOINT_SUBJECTS]
