"""Stimulus conditions: named parameter changes, or ``group.field=value``."""

from __future__ import annotations

import dataclasses
import difflib
import re
from typing import Any

from ...errors import BadInput
from ...sim.params import ParamError, Params, field_info

#: Named conditions -> parameter changes (dotted names).  Any ``group.field=value``
#: is a condition too, e.g. ``--conditions jitter.alpha=0.6,jitter.alpha=1.2``.
CONDITIONS: dict[str, dict[str, Any]] = {
    "jitter": {"jitter.enabled": True},
    "nojitter": {"jitter.enabled": False},
    "blinks": {"blink.enabled": True},
    "noblinks": {"blink.enabled": False},
    "pupil": {"pupil.unrest": True},
    "nopupil": {"pupil.unrest": False},
    "lids": {"lid.gaze_coupling": True},
    "nolids": {"lid.gaze_coupling": False},
    "tracker": {"tracker.enabled": True},          # gaze data only: videos show the clean eye
    "notracker": {"tracker.enabled": False},
    "chapter-saccades": {"saccade.d_ms_per_deg": 2.2, "saccade.d0_ms": 21.0},
    "human-saccades": {"saccade.d_ms_per_deg": 3.19, "saccade.d0_ms": 29.6},
}


class StimuliError(BadInput, ValueError):
    """Bad stimulus-set request (one line; the CLI exits with status 2)."""


@dataclasses.dataclass(frozen=True)
class Condition:
    name: str
    changes: dict[str, Any]

    @property
    def label(self) -> str:
        """The name as used in file names (letters, digits, ``.``, ``-``)."""
        return re.sub(r"[^A-Za-z0-9.\-]+", "-", self.name).strip("-") or "condition"


def _suggest(word: str, choices: list[str]) -> str:
    """`` (did you mean X?)`` for the closest of ``choices``, or ``""``."""
    close = difflib.get_close_matches(word, choices, n=1, cutoff=0.6)
    return f" (did you mean {close[0]}?)" if close else ""


def _parameter_names(base: Params) -> list[str]:
    return list(base.flat())


def _parse_value(dotted: str, text: str) -> Any:
    info = field_info(dotted)
    if info.get("flag"):
        low = text.lower()
        if low not in ("true", "false", "on", "off", "1", "0"):
            raise StimuliError(f"--conditions {dotted}={text}: use true or false")
        return low in ("true", "on", "1")
    if "choices" in info:
        if text not in info["choices"]:
            raise StimuliError(f"--conditions {dotted}={text}: allowed: "
                               + ", ".join(info["choices"]) + _suggest(text, list(info["choices"])))
        return text
    try:
        return float(text)
    except ValueError:
        raise StimuliError(f"--conditions {dotted}={text}: {text!r} is not a number") from None


def parse_conditions(text: str, base: Params) -> list[Condition]:
    """``"jitter,nojitter"`` -> conditions; each is checked against ``base``.

    An unknown name or parameter is refused with the closest known one suggested.
    """
    names = [n.strip() for n in str(text).split(",") if n.strip()]
    if not names:
        raise StimuliError("--conditions is empty; give e.g. jitter,nojitter")
    out: list[Condition] = []
    for name in names:
        if name in CONDITIONS:
            changes = dict(CONDITIONS[name])
        elif "=" in name:
            dotted, _, value = name.partition("=")
            dotted = dotted.strip()
            try:
                field_info(dotted)
            except (KeyError, ValueError):
                raise StimuliError(f"--conditions {name}: unknown parameter {dotted!r} "
                                   "(use group.field, e.g. jitter.alpha)"
                                   + _suggest(dotted, _parameter_names(base))) from None
            changes = {dotted: _parse_value(dotted, value.strip())}
        else:
            raise StimuliError(f"--conditions {name!r} is not allowed"
                               + _suggest(name, list(CONDITIONS)) + "; allowed: "
                               + ", ".join(CONDITIONS) + ", or group.field=value")
        try:
            base.replace(**changes)
        except ParamError as e:
            raise StimuliError(f"--conditions {name}: {e}") from None
        out.append(Condition(name, changes))
    labels = [c.label for c in out]
    if len(set(labels)) != len(labels):
        raise StimuliError(f"--conditions {text}: each condition may appear once")
    return out


__all__ = ["CONDITIONS", "Condition", "StimuliError", "parse_conditions"]
