"""eyeviewer: procedural synthetic eye movements driving a GPU-rendered eye pair."""

from .sim import Params, Recording, Simulator, simulate

__version__ = "0.1.0"
__all__ = ["Params", "Recording", "Simulator", "simulate", "__version__"]
