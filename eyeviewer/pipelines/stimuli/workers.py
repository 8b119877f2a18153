"""Worker processes that render the trials of a stimulus set, and the pool that runs them.

Each worker is a ``spawn`` ed process with its own EGL context, fed one trial
at a time through its own pipe; it answers with progress counts and, per
trial, ``None`` or a one-line error.  The main process waits on the pipes and
the processes' sentinels together (no polling), so a worker that dies (a crash
in the GL driver) fails only its trial and is replaced.

Interrupts: workers ignore SIGINT (Ctrl-C reaches the whole process group; the
main process decides) and turn SIGTERM into :class:`~eyeviewer.interrupts.Terminated`,
so a trial cut short stops its encoder and removes its temporary files.  On
KeyboardInterrupt or Terminated the main process sends SIGTERM to every worker,
waits at most :data:`STOP_WAIT_S`, kills what is left (and removes what those
left behind), then lets the interrupt through.  Workers start with both
signals blocked (inherited from the main process) until their handlers are
set, so none is lost or half-handled while a worker starts.
"""

from __future__ import annotations

import copy
import multiprocessing as mp
import os
import shutil
import signal
import sys
import time
import traceback
from collections import deque
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from pathlib import Path
from typing import Any, Callable

from ...interrupts import Terminated, deferred, raise_terminated, received, unblock

#: seconds the main process waits for workers to stop after SIGTERM before it kills them
STOP_WAIT_S = 0.5
#: frames a worker counts before it reports them
PROGRESS_EVERY = 10


# ------------------------------------------------------------- in the worker
_RENDERERS: dict[Any, Any] = {}


def _renderer(factory: Callable[..., Any] | None, size: tuple[int, int],
              distance_m: float) -> Any:
    key = (size, distance_m)
    if key not in _RENDERERS:
        if factory is None:
            from ...render import OffscreenRenderer
            factory = OffscreenRenderer
        _RENDERERS[key] = factory(size, eyes=2, plane_distance_m=distance_m)
    return _RENDERERS[key]


class _Progress:
    """Counts frames and sends them to the main process in small batches."""

    def __init__(self, conn: Connection) -> None:
        self._conn = conn
        self.n = 0

    def update(self, k: int = 1) -> None:
        self.n += k
        if self.n >= PROGRESS_EVERY:
            self.flush()

    def flush(self) -> None:
        if self.n:
            self._conn.send(("progress", self.n))   # BrokenPipeError: the main process is gone
        self.n = 0


def render_trial(job: dict[str, Any], factory: Callable[..., Any] | None,
                 progress: Any) -> None:
    """Render and write one trial (videos, gaze data, then its marker)."""
    import json

    import numpy as np

    from ...io.atomic import atomic_file
    from ...io.gaze import write_gaze
    from ...io.video import export_frames, frame_count, gaze_recording, iter_states
    from ...sim import Simulator
    Path(job["marker"]).unlink(missing_ok=True)    # (re)rendered: not complete until the end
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
        r = _renderer(factory, (w // 2, h), dist)
        order = sorted(range(len(conds)), key=lambda i: conds[i]["position"])
        gens = [run(i, r) for i in order]

        def frames() -> Any:
            for parts in zip(*gens):
                yield np.concatenate(parts, axis=1)
        export_frames(frames(), Path(job["video"]), "mp4", (w, h), fps, n, progress=progress)
    else:
        r = _renderer(factory, (w, h), dist)
        for i, c in enumerate(conds):
            export_frames(run(i, r), Path(c["video"]), "mp4", (w, h), fps, n,
                          progress=progress)
    for i, c in enumerate(conds):
        rec = gaze_recording(sims[i], blocks[i], duration)
        write_gaze(rec, Path(c["gaze_dir"]), fmt="bids", subject=job["subject"])
    with atomic_file(Path(job["marker"])) as tmp:
        tmp.write_text(json.dumps(job["marker_content"]) + "\n")


def _error_line(e: BaseException) -> str:
    return f"{type(e).__name__}: {e}".splitlines()[0] if str(e) else type(e).__name__


def worker_main(conn: Connection, factory: Callable[..., Any] | None) -> None:
    """The worker process: trials from ``conn`` until ``None``, EOF or SIGTERM."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, raise_terminated)
    try:
        # blocked since birth (see the module's docstring); a SIGTERM pending since
        # then is raised here, so inside the try
        unblock()
        while True:
            job = conn.recv()
            if job is None:
                break
            progress = _Progress(conn)
            try:
                render_trial(job, factory, progress)
                err = None
            except Exception as e:   # reported per trial; the other trials go on
                if received() is not None:
                    raise Terminated() from None     # SIGTERM surfaced as another error
                if os.environ.get("EYEVIEWER_DEBUG"):
                    traceback.print_exc()
                err = _error_line(e)
            progress.flush()
            conn.send(("done", job["trial"], err))
    except (Terminated, EOFError, BrokenPipeError):
        pass                  # stopped by the main process, or it is gone
    # Everything is written and closed, the encoders are waited for: exit now.
    # (Python's own shutdown, collecting numpy, GL and the EGL context, takes
    # longer than a stop may.)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


# ------------------------------------------------------- in the main process
def trial_job(plan: Any, trial: int) -> dict[str, Any]:
    """What a worker needs to render ``trial`` of ``plan`` (picklable)."""
    from .design import trial_seed
    pos = plan.positions(trial)
    return {
        "trial": trial, "seed": trial_seed(plan.seed, trial), "fps": plan.fps,
        "duration_s": plan.duration_s, "size": plan.size, "side_by_side": plan.side_by_side,
        "source": plan.source, "subject": plan.subject(trial),
        "video": str(plan.video(trial, None)), "marker": str(plan.marker(trial)),
        "marker_content": plan.trial_config(trial),
        "conditions": [{"label": c.label, "params": plan.params[c.label], "position": pos[i],
                        "video": str(plan.video(trial, c)), "gaze_dir": str(plan.gaze_dir(c))}
                       for i, c in enumerate(plan.conditions)],
    }


@dataclass
class _Worker:
    process: Any
    conn: Connection
    trial: int | None = None


def _start(ctx: Any, factory: Callable[..., Any] | None) -> _Worker:
    ours, theirs = ctx.Pipe(duplex=True)
    p = ctx.Process(target=worker_main, args=(theirs, factory), name="eyeviewer-stimuli",
                    daemon=True)
    with deferred(block_children=True):   # the worker inherits the signals blocked
        p.start()
    theirs.close()
    return _Worker(p, ours)


def run_trials(plan: Any, todo: list[int], n_workers: int,
               on_progress: Callable[[int], Any] | None = None,
               on_done: Callable[[int, str | None], Any] | None = None) -> dict[int, str]:
    """Render the trials ``todo`` of ``plan`` in ``n_workers`` processes.

    ``on_progress(frames)`` and ``on_done(trial, error or None)`` are called in
    this process as the workers report.  Returns the failed trials' error lines.
    """
    ctx = mp.get_context("spawn")
    jobs = deque(todo)
    failures: dict[int, str] = {}
    workers: list[_Worker] = []

    def give(w: _Worker) -> None:
        if jobs:
            w.trial = jobs.popleft()
            try:
                w.conn.send(trial_job(plan, w.trial))
            except OSError:      # it died: its sentinel says so next
                pass
        else:
            w.trial = None
            try:
                w.conn.send(None)
            except OSError:
                pass

    try:
        for _ in range(max(1, min(n_workers, len(todo)))):
            workers.append(_start(ctx, plan.renderer_factory))
            give(workers[-1])
        while any(w.trial is not None for w in workers):
            busy = [w for w in workers if w.trial is not None]
            ready = wait([w.conn for w in busy] + [w.process.sentinel for w in busy])
            for w in busy:
                died = False
                if w.conn in ready:
                    try:
                        msg = w.conn.recv()
                    except (EOFError, OSError):
                        died = True
                    else:
                        if msg[0] == "progress":
                            if on_progress is not None:
                                on_progress(msg[1])
                        else:
                            _, trial, err = msg
                            if err is not None:
                                failures[trial] = err
                            if on_done is not None:
                                on_done(trial, err)
                            give(w)
                elif w.process.sentinel in ready:
                    died = True
                if died:
                    w.process.join()
                    trial = w.trial
                    assert trial is not None
                    failures[trial] = (f"the worker process died (exit status "
                                       f"{w.process.exitcode}; a crash in the GL driver?)")
                    if on_done is not None:
                        on_done(trial, failures[trial])
                    w.conn.close()
                    workers.remove(w)
                    if jobs:
                        workers.append(_start(ctx, plan.renderer_factory))
                        give(workers[-1])
        for w in workers:
            w.process.join(STOP_WAIT_S)
    finally:
        with deferred():      # a second Ctrl-C must not leave workers behind
            _stop(workers, plan)
    return failures


def _stop(workers: list[_Worker], plan: Any) -> None:
    """SIGTERM the workers still running, wait for them, kill the rest."""
    alive = [w for w in workers if w.process.is_alive()]
    for w in alive:
        w.process.terminate()
    deadline = time.monotonic() + STOP_WAIT_S
    while alive:
        left = deadline - time.monotonic()
        if left <= 0:
            break
        wait([w.process.sentinel for w in alive], timeout=left)
        alive = [w for w in alive if w.process.is_alive()]
    for w in alive:
        w.process.kill()
    for w in workers:
        w.process.join()
        w.conn.close()
    if alive:                  # killed mid-trial: their temporary files are still there
        _remove_partial(plan)


def _remove_partial(plan: Any) -> None:
    """Remove the temporary files of trials cut short (every worker is gone by now)."""
    for folder in [plan.out, *plan.folders()]:
        try:
            entries = list(Path(folder).iterdir())
        except OSError:
            continue
        for p in entries:
            if p.name.startswith(".") and ".part" in p.name:
                if p.is_dir():
                    shutil.rmtree(p, ignore_errors=True)
                else:
                    p.unlink(missing_ok=True)


__all__ = ["run_trials", "render_trial", "trial_job", "worker_main", "STOP_WAIT_S"]
