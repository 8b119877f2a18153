"""The plan of a stimulus set: which files each trial makes, and whether it is complete.

Layout of the output folder::

    manifest.csv                  one row per complete trial and condition
    manifest.json                 the settings of the set (checked on resume)
    trial-001_jitter.mp4          one video per trial and condition, or, with
    trial-001_nojitter.mp4        side_by_side, one video per trial:
    trial-001.mp4                 both conditions, sides as in the manifest
    gaze/<condition>/sub-trial001_task-<source>_recording-eye1_physio.tsv.gz  (+ .json,
                                  physioevents): the matching BIDS gaze data
    .trials/trial-001.json        written last: the trial is complete
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import re
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

from ...sim.params import Params
from .conditions import Condition, StimuliError, parse_conditions
from .design import positions, trial_seed

if TYPE_CHECKING:
    from . import StimuliRequest

_TRIAL_NAME = re.compile(r"trial-(\d+)(?:_[^/]*)?\.(?:mp4|json)$")


@dataclasses.dataclass(frozen=True)
class Plan:
    out: Path
    trials: int
    conditions: list[Condition]
    params: dict[str, Params]            # by condition label
    source: Any
    duration_s: float
    fps: int
    size: tuple[int, int]
    side_by_side: bool
    seed: int
    renderer_factory: Callable[..., Any] | None
    config: dict[str, Any]
    digits: int

    def name(self, trial: int) -> str:
        return f"trial-{trial:0{self.digits}d}"

    def video(self, trial: int, cond: Condition | None) -> Path:
        if cond is None:
            return self.out / f"{self.name(trial)}.mp4"
        return self.out / f"{self.name(trial)}_{cond.label}.mp4"

    def gaze_dir(self, cond: Condition) -> Path:
        return self.out / "gaze" / cond.label

    def subject(self, trial: int) -> str:
        return f"trial{trial:0{self.digits}d}"

    def gaze_files(self, trial: int, cond: Condition) -> list[Path]:
        from ...io.bids import bids_stem, gaze_names
        stem = bids_stem(self.subject(trial), self.source.name)
        return [self.gaze_dir(cond) / n for n in gaze_names("bids", stem)]

    def marker(self, trial: int) -> Path:
        return self.out / ".trials" / f"{self.name(trial)}.json"

    def positions(self, trial: int) -> list[int]:
        return positions(self.seed, trial, len(self.conditions))

    def files(self, trial: int) -> list[Path]:
        fs: list[Path] = []
        if self.side_by_side:
            fs.append(self.video(trial, None))
        for c in self.conditions:
            if not self.side_by_side:
                fs.append(self.video(trial, c))
            fs += self.gaze_files(trial, c)
        return fs

    def folders(self) -> list[Path]:
        """The folders the trials write into (made before any worker runs)."""
        return [self.out / ".trials", *(self.gaze_dir(c) for c in self.conditions)]

    def trial_config(self, trial: int) -> dict[str, Any]:
        return {"set": self.config_hash, "trial": trial, "seed": trial_seed(self.seed, trial),
                "positions": self.positions(trial)}

    @property
    def config_hash(self) -> str:
        blob = json.dumps(self.config, sort_keys=True).encode()
        return hashlib.sha256(blob).hexdigest()[:16]

    def complete(self, trial: int) -> bool:
        """The trial's marker is this set's and every one of its files is there."""
        try:
            done = json.loads(self.marker(trial).read_text())
        except (OSError, ValueError):
            return False
        return done == self.trial_config(trial) and all(f.exists() for f in self.files(trial))


def make_plan(req: "StimuliRequest") -> Plan:
    """The plan of ``req``; StimuliError for a request that cannot be made."""
    params = req.params
    conditions = parse_conditions(req.conditions, params)
    if req.side_by_side and len(conditions) != 2:
        raise StimuliError(f"--side-by-side needs exactly 2 conditions, got {len(conditions)} "
                           f"({', '.join(c.name for c in conditions)})")
    w, h = (int(v) for v in req.size)
    if w % 2 or h % 2 or (req.side_by_side and w % 4):
        need = ("a width divisible by 4 (two even halves)" if req.side_by_side
                else "an even width")
        raise StimuliError(f"--size {w}x{h}: H.264 (yuv420p) needs {need} and an even height")
    cparams = {c.label: params.replace(**c.changes) for c in conditions}
    config = {
        "conditions": {c.name: c.changes for c in conditions},
        "duration_s": float(req.duration_s), "fps": int(req.fps), "size": [w, h],
        "side_by_side": bool(req.side_by_side), "seed": int(req.seed),
        "source": getattr(req.source, "name", type(req.source).__name__),
        "source_spec": req.source_spec,
        "params": params.to_dict(),
    }
    return Plan(out=Path(req.out), trials=int(req.trials), conditions=conditions,
                params=cparams, source=req.source, duration_s=float(req.duration_s),
                fps=int(req.fps), size=(w, h), side_by_side=bool(req.side_by_side),
                seed=int(req.seed), renderer_factory=req.renderer_factory, config=config,
                digits=max(3, len(str(int(req.trials)))))


def trials_on_disk(out: Path) -> dict[int, set[int]]:
    """Trial numbers that have a video or a marker in ``out`` -> the digit counts
    their names were written with."""
    found: dict[int, set[int]] = {}
    for folder in (out, out / ".trials"):
        try:
            names = [p.name for p in folder.iterdir()]
        except OSError:
            continue
        for name in names:
            m = _TRIAL_NAME.match(name)
            if m:
                found.setdefault(int(m.group(1)), set()).add(len(m.group(1)))
    return found


def check_trials_on_disk(plan: Plan) -> None:
    """Refuse a request that would leave trials on disk out of the manifest: a set
    of 6 trials asked for ``--trials 2``, or named with another digit count."""
    found = trials_on_disk(plan.out)
    beyond = sorted(t for t in found if t > plan.trials)
    if beyond:
        listed = ", ".join(map(str, beyond[:5])) + (" ..." if len(beyond) > 5 else "")
        raise StimuliError(f"--out {plan.out}: holds trials up to {beyond[-1]}; --trials "
                           f"{plan.trials} would leave trial(s) {listed} out of its manifest; "
                           f"give --trials {beyond[-1]} or more to keep them, or another "
                           f"folder")
    widths = set().union(*found.values()) if found else set()
    if widths - {plan.digits}:
        raise StimuliError(f"--out {plan.out}: its trials are numbered with "
                           f"{min(widths - {plan.digits})} digits, --trials {plan.trials} "
                           f"needs {plan.digits}; use another folder")


__all__ = ["Plan", "make_plan", "trials_on_disk", "check_trials_on_disk"]
