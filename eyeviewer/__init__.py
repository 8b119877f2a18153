"""eyeviewer: procedural synthetic eye movements driving a GPU-rendered eye pair.

The model's names are loaded on first use (module ``__getattr__``), so that
``import eyeviewer`` and the command line start without importing scipy.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"
__all__ = ["Params", "Recording", "Simulator", "simulate", "__version__"]

if TYPE_CHECKING:
    from .sim import Params, Recording, Simulator, simulate


def __getattr__(name: str) -> Any:
    if name in ("Params", "Recording", "Simulator", "simulate"):
        from . import sim
        return getattr(sim, name)
    raise AttributeError(f"module 'eyeviewer' has no attribute {name!r}")
