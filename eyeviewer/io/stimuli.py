"""``eyeviewer stimuli``: a perceptual-study stimulus set (videos, gaze data, manifest).

For every trial and every condition the same look point sequence and the same
seed drive the simulator; conditions differ only in the parameters that the
condition changes (:data:`CONDITIONS`).  Each random stream of the simulator is
its own generator, so switching jitter off leaves the timeline, the look
points, the blinks and the tracker noise exactly as they were: the gaze files
of ``jitter`` and ``nojitter`` have identical ``x_target`` columns and differ
in ``x_clean`` only by the jitter.

Layout of ``--out DIR``::

    manifest.csv                  one row per trial and condition (see below)
    manifest.json                 the settings of the set (checked on resume)
    trial-001_jitter.mp4          one video per trial and condition, or, with
    trial-001_nojitter.mp4        --side-by-side, one video per trial:
    trial-001.mp4                 both conditions, sides as in the manifest
    gaze/<condition>/sub-trial001_task-<source>_recording-eye1_physio.tsv.gz  (+ .json,
                                  physioevents): the matching BIDS gaze data
    .trials/trial-001.json        written last: the trial is complete

``manifest.csv`` columns: ``trial, condition, file, gaze, seed, position`` and
one column per parameter that differs between the conditions (dotted names,
e.g. ``jitter.enabled``).  ``position`` is ``left``/``right`` with two
conditions (``1`` ... ``k``, left to right, with k > 2): where the condition is
shown when the videos are presented side by side (and where it *is* in a
``--side-by-side`` video).  Positions are counterbalanced: in each block of k
consecutive trials every condition takes every position once (a Latin-square
rotation, its order within the block shuffled from ``--seed``), so a set of
``k m`` trials is exactly balanced and any set is balanced to within one trial.

The trial seed is derived from ``--seed`` and the trial number
(``numpy.random.SeedSequence([seed, trial])``), and written to the manifest:
``eyeviewer export --seed S`` (with the condition's options) reproduces a trial.

Trials run in parallel worker processes (``spawn``, one EGL context each),
with one progress bar over all frames.  A trial that fails is reported by
number (exit status 1) and leaves no partial files; the others are kept.  A
rerun skips the trials already complete unless ``--overwrite``; a rerun with
other settings into the same folder is refused.
"""

from __future__ import annotations

import copy
import csv
import dataclasses
import hashlib
import io
import json
import multiprocessing as mp
import os
import re
import sys
import traceback
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..sim.params import ParamError, Params, field_info
from .atomic import OutputError, atomic_file, check_writable_dir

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

RENDERER = "eyeviewer.render:OffscreenRenderer"


class StimuliError(ValueError):
    """Bad stimulus-set request (one line; the CLI exits with status 2)."""


@dataclasses.dataclass(frozen=True)
class Condition:
    name: str
    changes: dict[str, Any]

    @property
    def label(self) -> str:
        """The name as used in file names (letters, digits, ``.``, ``-``)."""
        return re.sub(r"[^A-Za-z0-9.\-]+", "-", self.name).strip("-") or "condition"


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
                               + ", ".join(info["choices"]))
        return text
    try:
        return float(text)
    except ValueError:
        raise StimuliError(f"--conditions {dotted}={text}: {text!r} is not a number") from None


def parse_conditions(text: str, base: Params) -> list[Condition]:
    """``"jitter,nojitter"`` -> conditions; each is checked against ``base``."""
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
                                   "(use group.field, e.g. jitter.alpha)") from None
            changes = {dotted: _parse_value(dotted, value.strip())}
        else:
            raise StimuliError(f"--conditions {name!r} is not allowed; allowed: "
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


def trial_seed(seed: int, trial: int) -> int:
    """The seed of trial ``trial`` (1-based) of a set made with ``--seed seed``."""
    return int(np.random.SeedSequence([int(seed) % 2**63, int(trial)]).generate_state(1)[0])


def rotation(seed: int, trial: int, k: int) -> int:
    """Latin-square rotation of trial ``trial``: balanced in blocks of ``k`` trials."""
    block, i = divmod(trial - 1, k)
    perm = np.random.default_rng([int(seed) % 2**63, 7919, block]).permutation(k)
    return int(perm[i])


def position_label(pos: int, k: int) -> str:
    if k == 2:
        return ("left", "right")[pos]
    return str(pos + 1)


def differing_params(base: Params, conditions: list[Condition]) -> list[str]:
    """Dotted names of the parameters whose value differs between the conditions."""
    flats = [base.replace(**c.changes).flat() for c in conditions]
    keys = [k for k in flats[0] if len({repr(f[k]) for f in flats}) > 1]
    return keys


# ------------------------------------------------------------------- planning
@dataclasses.dataclass
class _Plan:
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
    renderer: str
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
        from .gaze import bids_stem
        stem = bids_stem(self.subject(trial), self.source.name)
        d = self.gaze_dir(cond)
        return [d / f"{stem}_physio.tsv.gz", d / f"{stem}_physio.json",
                d / f"{stem}_physioevents.tsv.gz", d / f"{stem}_physioevents.json"]

    def marker(self, trial: int) -> Path:
        return self.out / ".trials" / f"{self.name(trial)}.json"

    def positions(self, trial: int) -> list[int]:
        k = len(self.conditions)
        r = rotation(self.seed, trial, k)
        return [(i + r) % k for i in range(k)]

    def files(self, trial: int) -> list[Path]:
        fs: list[Path] = []
        if self.side_by_side:
            fs.append(self.video(trial, None))
        for c in self.conditions:
            if not self.side_by_side:
                fs.append(self.video(trial, c))
            fs += self.gaze_files(trial, c)
        return fs

    def trial_config(self, trial: int) -> dict[str, Any]:
        return {"set": self.config_hash, "trial": trial, "seed": trial_seed(self.seed, trial),
                "positions": self.positions(trial)}

    @property
    def config_hash(self) -> str:
        blob = json.dumps(self.config, sort_keys=True).encode()
        return hashlib.sha256(blob).hexdigest()[:16]

    def complete(self, trial: int) -> bool:
        m = self.marker(trial)
        try:
            done = json.loads(m.read_text())
        except (OSError, ValueError):
            return False
        return done == self.trial_config(trial) and all(f.exists() for f in self.files(trial))


def _make_plan(args: Any, params: Params, source: Any) -> _Plan:
    conditions = parse_conditions(getattr(args, "conditions", "jitter,nojitter"), params)
    side_by_side = bool(getattr(args, "side_by_side", False))
    if side_by_side and len(conditions) != 2:
        raise StimuliError(f"--side-by-side needs exactly 2 conditions, got {len(conditions)} "
                           f"({', '.join(c.name for c in conditions)})")
    w, h = (int(v) for v in args.size)
    if w % 2 or h % 2 or (side_by_side and w % 4):
        need = "a width divisible by 4 (two even halves)" if side_by_side else "an even width"
        raise StimuliError(f"--size {w}x{h}: H.264 (yuv420p) needs {need} and an even height")
    duration = float(args.duration)
    fps = int(args.fps)
    out = Path(args.out)
    seed = int(args.seed)
    cparams = {c.label: params.replace(**c.changes) for c in conditions}
    config = {
        "conditions": {c.name: c.changes for c in conditions},
        "duration_s": duration, "fps": fps, "size": [w, h], "side_by_side": side_by_side,
        "seed": seed, "source": getattr(source, "name", type(source).__name__),
        "source_spec": getattr(args, "source", None) or "random",
        "params": params.to_dict(),
    }
    return _Plan(out=out, trials=int(args.trials), conditions=conditions, params=cparams,
                 source=source, duration_s=duration, fps=fps, size=(w, h),
                 side_by_side=side_by_side, seed=seed,
                 renderer=str(getattr(args, "renderer", None) or RENDERER), config=config,
                 digits=max(3, len(str(int(args.trials)))))


# -------------------------------------------------------------------- workers
_WORKER: dict[str, Any] = {}


def _worker_init(progress_q: Any) -> None:
    _WORKER["progress"] = progress_q
    _WORKER["renderers"] = {}


def _renderer(path: str, size: tuple[int, int], distance_m: float) -> Any:
    cache = _WORKER.setdefault("renderers", {})
    key = (path, size, distance_m)
    if key not in cache:
        mod, _, cls = path.partition(":")
        import importlib
        factory = getattr(importlib.import_module(mod), cls)
        cache[key] = factory(size, eyes=2, plane_distance_m=distance_m)
    return cache[key]


class _Progress:
    """Counts frames and sends them to the main process in small batches."""

    def __init__(self) -> None:
        self.n = 0

    def update(self, k: int = 1) -> None:
        self.n += k
        if self.n >= 10:
            self.flush()

    def flush(self) -> None:
        q = _WORKER.get("progress")
        if q is not None and self.n:
            q.put(self.n)
        self.n = 0


def _run_trial(job: dict[str, Any]) -> tuple[int, str | None]:
    """Render and write one trial; returns ``(trial, None)`` or ``(trial, error line)``."""
    trial = job["trial"]
    prog = _Progress()
    try:
        _render_trial(job, prog)
        return trial, None
    except Exception as e:   # reported per trial; the other trials go on
        msg = f"{type(e).__name__}: {e}".splitlines()[0] if str(e) else type(e).__name__
        if os.environ.get("EYEVIEWER_DEBUG"):
            traceback.print_exc()
        return trial, msg
    finally:
        prog.flush()


def _render_trial(job: dict[str, Any], prog: _Progress) -> None:
    from ..sim import Simulator
    from .gaze import write_gaze
    from .video import export_frames, frame_count, gaze_recording, iter_states
    fps, duration = job["fps"], job["duration_s"]
    n = frame_count(duration, fps)
    w, h = job["size"]
    conds: list[dict[str, Any]] = job["conditions"]
    sims = [Simulator(c["params"], seed=job["seed"], source=copy.deepcopy(job["source"]))
            for c in conds]
    blocks: list[list[Any]] = [[] for _ in conds]
    dist = conds[0]["params"].geometry.plane_distance_m

    def run(i: int, renderer: Any) -> Any:
        for state in iter_states(sims[i], n, fps):
            blocks[i].append(sims[i].pop_samples())
            yield renderer.render(state, show_look_point=False)   # no target marker in stimuli

    if job["side_by_side"]:
        half = (w // 2, h)
        r = _renderer(job["renderer"], half, dist)
        order = sorted(range(len(conds)), key=lambda i: conds[i]["position"])
        gens = [run(i, r) for i in order]

        def frames() -> Any:
            for parts in zip(*gens):
                yield np.concatenate(parts, axis=1)
        export_frames(frames(), Path(job["video"]), "mp4", (w, h), fps, n, progress=prog)
    else:
        r = _renderer(job["renderer"], (w, h), dist)
        for i, c in enumerate(conds):
            export_frames(run(i, r), Path(c["video"]), "mp4", (w, h), fps, n, progress=prog)
    for i, c in enumerate(conds):
        rec = gaze_recording(sims[i], blocks[i], duration)
        write_gaze(rec, Path(c["gaze_dir"]), fmt="bids", subject=job["subject"])
    with atomic_file(Path(job["marker"])) as tmp:
        tmp.write_text(json.dumps(job["marker_content"]) + "\n")


def _job(plan: _Plan, trial: int) -> dict[str, Any]:
    pos = plan.positions(trial)
    return {
        "trial": trial, "seed": trial_seed(plan.seed, trial), "fps": plan.fps,
        "duration_s": plan.duration_s, "size": plan.size, "side_by_side": plan.side_by_side,
        "source": plan.source, "renderer": plan.renderer, "subject": plan.subject(trial),
        "video": str(plan.video(trial, None)), "marker": str(plan.marker(trial)),
        "marker_content": plan.trial_config(trial),
        "conditions": [{"label": c.label, "params": plan.params[c.label], "position": pos[i],
                        "video": str(plan.video(trial, c)), "gaze_dir": str(plan.gaze_dir(c))}
                       for i, c in enumerate(plan.conditions)],
    }


# ------------------------------------------------------------------- manifest
def manifest_rows(plan: _Plan, trials: list[int]) -> tuple[list[str], list[list[Any]]]:
    flats = [plan.params[c.label].flat() for c in plan.conditions]
    if len(flats) > 1:
        keys = [k for k in flats[0] if len({repr(f[k]) for f in flats}) > 1]
    else:
        keys = list(plan.conditions[0].changes)
    header = ["trial", "condition", "file", "gaze", "seed", "position", *keys]
    k = len(plan.conditions)
    rows: list[list[Any]] = []
    for t in trials:
        pos = plan.positions(t)
        for i, c in enumerate(plan.conditions):
            video = plan.video(t, None if plan.side_by_side else c)
            flat = plan.params[c.label].flat()
            rows.append([t, c.name, video.relative_to(plan.out).as_posix(),
                         plan.gaze_files(t, c)[0].relative_to(plan.out).as_posix(),
                         trial_seed(plan.seed, t), position_label(pos[i], k),
                         *[_csv_value(flat[key]) for key in keys]])
    return header, rows


def _csv_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if v is None:
        return ""
    return f"{v:g}" if isinstance(v, float) else str(v)


def _write_manifest(plan: _Plan, trials: list[int]) -> Path:
    header, rows = manifest_rows(plan, trials)
    buf = io.StringIO()
    wr = csv.writer(buf, lineterminator="\n")
    wr.writerow(header)
    wr.writerows(rows)
    path = plan.out / "manifest.csv"
    with atomic_file(path) as tmp:
        tmp.write_text(buf.getvalue())
    return path


def _check_settings(plan: _Plan, overwrite: bool) -> None:
    path = plan.out / "manifest.json"
    if overwrite or not path.exists():
        return
    try:
        old = json.loads(path.read_text())
    except (OSError, ValueError):
        return
    old_cfg = old.get("settings", {}) if isinstance(old, dict) else {}
    diff = sorted(k for k in set(old_cfg) | set(plan.config)
                  if old_cfg.get(k) != json.loads(json.dumps(plan.config.get(k))))
    if diff:
        raise StimuliError(f"--out {plan.out}: holds a stimulus set made with other settings "
                           f"(differs in: {', '.join(diff)}); use --overwrite or another folder")


def _write_settings(plan: _Plan) -> None:
    from .. import __version__
    doc = {"eyeviewer": __version__, "settings": plan.config,
           "condition_params": {c.name: plan.params[c.label].to_dict()
                                for c in plan.conditions}}
    with atomic_file(plan.out / "manifest.json") as tmp:
        tmp.write_text(json.dumps(doc, indent=2) + "\n")


# ------------------------------------------------------------------------ run
def _fail(message: str) -> int:
    print(f"eyeviewer stimuli: error: {message}", file=sys.stderr)
    return 2


def run_stimuli(args: Any, params: Params, source: Any) -> int:
    """The ``stimuli`` command; returns the exit status.

    0: every trial complete; 1: some trials failed (each reported on stderr,
    the others complete); 2: bad input (one line on stderr).
    """
    try:
        plan = _make_plan(args, params, source)
        check_writable_dir(plan.out)
        _check_settings(plan, bool(getattr(args, "overwrite", False)))
    except (StimuliError, OutputError) as e:
        return _fail(str(e))
    overwrite = bool(getattr(args, "overwrite", False))
    all_trials = list(range(1, plan.trials + 1))
    todo = [t for t in all_trials if overwrite or not plan.complete(t)]
    skipped = len(all_trials) - len(todo)
    try:   # folders made here, before any worker runs (no races between workers)
        for d in [plan.out / ".trials", *(plan.gaze_dir(c) for c in plan.conditions)]:
            d.mkdir(parents=True, exist_ok=True)
        _write_settings(plan)
    except OSError as e:
        return _fail(f"--out {plan.out}: cannot write: {e.strerror or e}")

    failures: dict[int, str] = {}
    if todo:
        failures = _run_parallel(plan, todo, getattr(args, "workers", None))
    done = [t for t in all_trials if t not in failures and plan.complete(t)]
    for t in all_trials:
        if t not in failures and t not in done:
            failures[t] = "outputs missing after rendering"
    try:
        manifest = _write_manifest(plan, done)
    except OSError as e:
        return _fail(f"--out {plan.out}: cannot write manifest.csv: {e.strerror or e}")
    for t in sorted(failures):
        print(f"eyeviewer stimuli: trial {t} failed: {failures[t]}", file=sys.stderr)
    print(manifest)
    print(f"{len(done)} of {plan.trials} trials complete ({skipped} already done, "
          f"{len(todo) - len(failures)} rendered, {len(failures)} failed)", file=sys.stderr)
    return 1 if failures else 0


def _run_parallel(plan: _Plan, todo: list[int], workers: int | None) -> dict[int, str]:
    from tqdm import tqdm
    from .video import frame_count
    n_workers = workers or max(1, min(len(todo), (os.cpu_count() or 2) // 2, 8))
    n_workers = max(1, min(n_workers, len(todo)))
    per_trial = frame_count(plan.duration_s, plan.fps) * (1 if plan.side_by_side
                                                          else len(plan.conditions))
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    failures: dict[int, str] = {}
    bar = tqdm(total=per_trial * len(todo), unit="frame", desc="stimuli",
               disable=not sys.stderr.isatty(), leave=False)
    try:
        with ProcessPoolExecutor(max_workers=n_workers, mp_context=ctx,
                                 initializer=_worker_init, initargs=(q,)) as pool:
            futures = {pool.submit(_run_trial, _job(plan, t)): t for t in todo}
            pending = set(futures)
            while pending:
                _drain_progress(q, bar)
                finished = [f for f in pending if f.done()]
                if not finished:
                    try:
                        bar.update(q.get(timeout=0.1))
                    except Exception:  # queue.Empty
                        pass
                    continue
                for f in finished:
                    pending.discard(f)
                    t = futures[f]
                    try:
                        trial, err = f.result()
                    except BrokenProcessPool:
                        trial, err = t, "the worker process died (crash in the GL driver?)"
                    except Exception as e:
                        trial, err = t, f"{type(e).__name__}: {e}"
                    if err is not None:
                        failures[trial] = err
        _drain_progress(q, bar)
    finally:
        bar.close()
        q.close()
    return failures


def _drain_progress(q: Any, bar: Any) -> None:
    while True:
        try:
            bar.update(q.get_nowait())
        except Exception:
            return


# -------------------------------------------------------- a renderer for tests
class SchematicRenderer:
    """A GL-free stand-in for :class:`~eyeviewer.render.OffscreenRenderer` (tests,
    machines without EGL): a grey frame with a dark disc where the eye looks (the
    frame spans 40 deg each way), its radius following the pupil and its
    brightness the lid openness.  Same interface: ``render(state) -> (H, W, 3) uint8``."""

    def __init__(self, size: tuple[int, int], *, eyes: int = 2,
                 plane_distance_m: float = 0.6) -> None:
        self.size = (int(size[0]), int(size[1]))
        w, h = self.size
        self._yy, self._xx = np.mgrid[0:h, 0:w]

    def render(self, state: Any, **_: Any) -> NDArray[np.uint8]:
        w, h = self.size
        img = np.full((h, w, 3), 160, np.uint8)
        cx = w / 2 + state.x_deg / 40.0 * w
        cy = h / 2 - state.y_deg / 40.0 * h
        r = max(1.0, state.pupil_mm / 8.0 * min(w, h) / 4)
        disc = (self._xx - cx) ** 2 + (self._yy - cy) ** 2 <= r * r
        img[disc] = int(40 + 120 * (1 - state.lid_openness))
        return img

    def release(self) -> None:
        pass


__all__ = ["CONDITIONS", "Condition", "StimuliError", "parse_conditions", "trial_seed",
           "rotation", "differing_params", "manifest_rows", "run_stimuli",
           "SchematicRenderer"]
