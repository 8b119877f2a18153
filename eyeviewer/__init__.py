"""eyeviewer: procedural synthetic eye movements driving a GPU-rendered eye pair."""

from __future__ import annotations

from typing import Any

__version__ = "0.1.0"
__all__ = ["Params", "Recording", "Simulator", "simulate", "__version__"]


def __getattr__(name: str) -> Any:
    # the model loads on first use, so that `import eyeviewer.cli` (and a signal
    # arriving during start-up) costs no numpy/scipy import
    if name in ("Params", "Recording", "Simulator", "simulate"):
        from . import sim
        return getattr(sim, name)
    raise AttributeError(f"module 'eyeviewer' has no attribute {name!r}")
