"""The eye-movement model (numpy and scipy only; no GL or GUI imports)."""

from .params import (BlinkParams, ClockParams, FixationParams, GeometryParams, JitterParams,
                     LidParams, ParamError, Params, PupilParams, SaccadeParams, SamplingParams,
                     TrackerParams)
from .recording import COLUMNS, LABELS, Recording, SampleBlock
from .simulator import EyeState, Simulator, simulate
from .sources import (CalibrationSource, InteractiveSource, LookPoint, LookPointSource,
                      RandomSource, ReadingSource, ScriptSource, SourceError)

__all__ = [
    "BlinkParams", "ClockParams", "FixationParams", "GeometryParams", "JitterParams",
    "LidParams", "ParamError", "Params", "PupilParams", "SaccadeParams", "SamplingParams",
    "TrackerParams", "COLUMNS", "LABELS", "Recording", "SampleBlock", "EyeState", "Simulator",
    "simulate", "CalibrationSource", "InteractiveSource", "LookPoint", "LookPointSource",
    "RandomSource", "ReadingSource", "ScriptSource", "SourceError",
]
