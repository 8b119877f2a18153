"""The eye-movement model (numpy and scipy only; no GL or GUI imports).

Names are loaded from their modules on first use (module ``__getattr__``), so
that importing a light module such as :mod:`eyeviewer.sim.params` does not
import the simulator and scipy.signal with it.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

#: public name -> submodule that defines it
_WHERE = {
    **{n: "params" for n in ("BlinkParams", "ClockParams", "FixationParams", "GeometryParams",
                             "JitterParams", "LidParams", "ParamError", "Params", "PupilParams",
                             "SaccadeParams", "SamplingParams", "TrackerParams")},
    **{n: "recording" for n in ("COLUMNS", "LABELS", "Recording", "SampleBlock")},
    **{n: "simulator" for n in ("EyeState", "Simulator", "simulate")},
    **{n: "sources" for n in ("CalibrationSource", "InteractiveSource", "LookPoint",
                              "LookPointSource", "RandomSource", "ReadingSource", "ScriptSource",
                              "SourceError")},
}

__all__ = [
    "BlinkParams", "ClockParams", "FixationParams", "GeometryParams", "JitterParams",
    "LidParams", "ParamError", "Params", "PupilParams", "SaccadeParams", "SamplingParams",
    "TrackerParams", "COLUMNS", "LABELS", "Recording", "SampleBlock", "EyeState", "Simulator",
    "simulate", "CalibrationSource", "InteractiveSource", "LookPoint", "LookPointSource",
    "RandomSource", "ReadingSource", "ScriptSource", "SourceError",
]

if TYPE_CHECKING:
    from .params import (BlinkParams, ClockParams, FixationParams, GeometryParams,
                         JitterParams, LidParams, ParamError, Params, PupilParams,
                         SaccadeParams, SamplingParams, TrackerParams)
    from .recording import COLUMNS, LABELS, Recording, SampleBlock
    from .simulator import EyeState, Simulator, simulate
    from .sources import (CalibrationSource, InteractiveSource, LookPoint, LookPointSource,
                          RandomSource, ReadingSource, ScriptSource, SourceError)


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'eyeviewer.sim' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
