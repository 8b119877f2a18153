"""The ``stimuli`` pipeline: a perceptual-study stimulus set (videos, gaze data, manifest).

For every trial and every condition the same look point sequence and the same
seed drive the simulator; conditions differ only in the parameters that the
condition changes (:data:`~.conditions.CONDITIONS`).  Each random stream of the
simulator is its own generator, so switching jitter off leaves the timeline,
the look points, the blinks and the tracker noise exactly as they were: the
gaze files of ``jitter`` and ``nojitter`` have identical ``x_target`` columns
and differ in ``x_clean`` only by the jitter.

Modules: :mod:`.conditions` (parsing), :mod:`.design` (seeds, counterbalancing),
:mod:`.plan` (files of each trial, completeness), :mod:`.workers` (the worker
processes), :mod:`.manifest` (``manifest.csv``/``manifest.json``).

A trial that fails is reported by number and leaves no partial files; the
others are kept.  A rerun skips the trials already complete (``overwrite``:
redoes them); a rerun with other settings into the same folder is refused, and
so is one with fewer trials than the folder holds (their files would stay
beside a manifest that does not list them).  Interrupted (SIGINT, SIGTERM),
the set keeps its complete trials and a manifest that lists exactly them, so
that a rerun resumes.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

from ...io.atomic import OutputError, check_writable_dir, out_name
from .conditions import CONDITIONS, Condition, StimuliError, parse_conditions
from .design import differing_params, position_label, rotation, trial_seed
from .manifest import check_settings, manifest_rows, write_manifest, write_settings
from .plan import Plan, check_trials_on_disk, make_plan

if TYPE_CHECKING:
    from ...sim import LookPointSource, Params
    from ..export import ProgressFactory

#: seconds between rewrites of manifest.csv while trials complete (and at the end)
MANIFEST_EVERY_S = 1.0


@dataclass(frozen=True)
class StimuliRequest:
    """What ``eyeviewer stimuli`` does, as typed values (``cli`` builds it).

    ``renderer_factory(size, eyes=, plane_distance_m=)`` makes each worker's
    renderer (default :class:`eyeviewer.render.OffscreenRenderer`); it must be
    picklable by reference (a module-level class or function): tests pass a
    GL-free one.  ``source_spec`` is the ``--source`` text, recorded in
    ``manifest.json``.
    """

    out: Path
    trials: int
    params: "Params"
    source: "LookPointSource"
    source_spec: str = "random"
    conditions: str = "jitter,nojitter"
    duration_s: float = 5.0
    fps: int = 30
    size: tuple[int, int] = (640, 360)
    side_by_side: bool = False
    workers: int | None = None
    overwrite: bool = False
    seed: int = 1
    progress: "ProgressFactory | None" = None
    renderer_factory: Callable[..., Any] | None = None


@dataclass
class StimuliResult:
    manifest: Path
    trials: int                  #: trials in the set
    complete: list[int]          #: listed in the manifest
    skipped: int                 #: complete before this run
    rendered: int                #: made by this run
    failures: dict[int, str] = field(default_factory=dict)   #: trial -> one-line error


def _default_workers(n_trials: int) -> int:
    return max(1, min(n_trials, (os.cpu_count() or 2) // 2, 8))


def parse_out(text: str) -> Path:
    """The folder of an ``--out`` value; StimuliError for an empty or impossible name."""
    return out_name(text, StimuliError, "give a folder for the stimulus set")


def prepare(req: StimuliRequest) -> Plan:
    """Check ``req`` against the folder (nothing is written); the plan, or
    StimuliError / OutputError saying what is wrong."""
    parse_out(os.fspath(req.out))
    plan = make_plan(req)
    try:
        check_writable_dir(plan.out)
    except OutputError as e:
        raise OutputError(f"--out {plan.out}: {e}") from None
    check_settings(plan, req.overwrite)
    check_trials_on_disk(plan)
    return plan


def run_stimuli(req: StimuliRequest) -> StimuliResult:
    """Make (or resume) the stimulus set of ``req``.

    Raises StimuliError / OutputError for a request that cannot be made (before
    anything is written).  Failed trials are in the result (the others are
    complete).  KeyboardInterrupt and Terminated go through once the workers
    are stopped and the manifest lists exactly the complete trials.
    """
    from .workers import run_trials
    plan = prepare(req)
    all_trials = list(range(1, plan.trials + 1))
    todo = [t for t in all_trials if req.overwrite or not plan.complete(t)]
    skipped = len(all_trials) - len(todo)
    try:   # folders made here, before any worker runs (no races between workers)
        for d in plan.folders():
            d.mkdir(parents=True, exist_ok=True)
        write_settings(plan)
    except OSError as e:
        raise OutputError(f"--out {plan.out}: cannot write: {e.strerror or e}") from None

    from ...io.video import frame_count
    per_trial = frame_count(plan.duration_s, plan.fps) * (1 if plan.side_by_side
                                                          else len(plan.conditions))
    bar = req.progress(per_trial * len(todo)) if req.progress is not None and todo else None
    last = [time.monotonic()]

    def done_now() -> list[int]:
        return [t for t in all_trials if plan.complete(t)]

    def on_done(trial: int, err: str | None) -> None:
        if err is None and time.monotonic() - last[0] >= MANIFEST_EVERY_S:
            write_manifest(plan, done_now())
            last[0] = time.monotonic()

    failures: dict[int, str] = {}
    try:
        if todo:
            failures = run_trials(plan, todo, req.workers or _default_workers(len(todo)),
                                  on_progress=bar.update if bar is not None else None,
                                  on_done=on_done)
    except BaseException:
        from ...interrupts import deferred
        with deferred():          # interrupted: the manifest still lists exactly what is done
            write_manifest(plan, done_now())
        raise
    finally:
        if bar is not None:
            bar.close()
    done = done_now()
    for t in all_trials:
        if t not in failures and t not in done:
            failures[t] = "outputs missing after rendering"
    try:
        manifest = write_manifest(plan, done)
    except OSError as e:
        raise OutputError(f"--out {plan.out}: cannot write manifest.csv: "
                          f"{e.strerror or e}") from None
    return StimuliResult(manifest, plan.trials, done, skipped, len(todo) - len(failures),
                         dict(sorted(failures.items())))


__all__ = ["StimuliRequest", "StimuliResult", "run_stimuli", "prepare", "parse_out", "CONDITIONS",
           "Condition", "StimuliError", "parse_conditions", "trial_seed", "rotation",
           "position_label", "differing_params", "manifest_rows", "Plan"]
