"""The ``simulate`` pipeline: the model run in blocks, gaze files written as it goes.

The simulator is advanced one block at a time and each block's samples are
handed to the writer, so memory does not grow with the duration.  The samples
are the same as one batch :func:`eyeviewer.sim.simulate` call (every stream is
consumed in time order), and the files the same bytes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Callable

import numpy as np

from ..io.atomic import OutputError, check_writable_dir
from ..io.bids import FORMATS, BidsLabelError, check_label
from ..io.gaze import GazeMeta, GazeStream, GazeWriteError, existing_outputs, gaze_file_names

if TYPE_CHECKING:
    from ..sim.params import Params
    from ..sim.simulator import Simulator
    from ..sim.sources import LookPointSource

NS = 1_000_000_000
#: samples per simulated block (the writer regroups them; this only sets the step)
BLOCK_SAMPLES = 1 << 16


class SimulateError(ValueError):
    """A request that cannot be carried out (one-line message naming the option)."""


@dataclass(frozen=True)
class SimulateRequest:
    """What ``eyeviewer simulate`` was asked for."""
    duration_s: float
    out: Path
    params: "Params"
    source: "LookPointSource"
    seed: int = 1
    fmt: str = "bids"
    subject: str = "01"
    overwrite: bool = False


def output_names(req: SimulateRequest) -> list[str]:
    """The files ``req`` writes into ``req.out`` (SimulateError for a bad --subject)."""
    try:
        check_label("subject", req.subject)
        return gaze_file_names(req.fmt, req.source.name, req.subject)
    except BidsLabelError as e:
        raise SimulateError(f"--subject {req.subject!r}: {e}") from None


def check_request(req: SimulateRequest) -> list[str]:
    """Refuse a request before any work: bad values, an unusable or taken output."""
    if not (math.isfinite(req.duration_s) and req.duration_s > 0):
        raise SimulateError(f"--duration {req.duration_s!r}: allowed: a positive number of s")
    if req.fmt not in FORMATS:
        raise SimulateError(f"--format {req.fmt!r}: allowed: {', '.join(FORMATS)}")
    names = output_names(req)
    try:
        check_writable_dir(req.out)
    except OutputError as e:
        raise SimulateError(f"--out {req.out}: {e}") from None
    need = expected_bytes(req)
    free = _free_bytes(req.out)
    if free is not None and need > free:
        raise SimulateError(f"--out {req.out}: the files need about {need / 1e9:.1f} GB and "
                            f"{free / 1e9:.1f} GB are free; shorten --duration or lower --rate")
    if not req.overwrite:
        taken = existing_outputs(req.out, names)
        if taken:
            more = f" (and {len(taken) - 1} more)" if len(taken) > 1 else ""
            raise SimulateError(f"--out {req.out}: {taken[0].name} exists{more}; give "
                                "--overwrite to replace it")
    return names


#: about how many bytes one sample takes in each format (a slight overestimate),
#: so that a run the disk cannot hold is refused before it starts
_BYTES_PER_SAMPLE = {"bids": 27, "csv": 96, "asc": 40}


def expected_bytes(req: SimulateRequest) -> int:
    """About how many bytes the files of ``req`` take (to refuse a run that cannot fit)."""
    return int(req.duration_s * req.params.sampling.rate_hz * _BYTES_PER_SAMPLE[req.fmt])


def _free_bytes(folder: Path) -> int | None:
    import shutil
    p = folder.absolute()
    while not p.exists():
        p = p.parent
    try:
        return shutil.disk_usage(p).free
    except OSError:
        return None


def _new_events(sim: "Simulator", since_ns: int, until_ns: int
                ) -> list[tuple[float, float, str]]:
    """Events that end in (since_ns, until_ns), i.e. complete at ``until_ns``.

    Only the segments and blinks that can reach past ``since_ns`` are looked at,
    so the cost per block does not grow with the duration.
    """
    from ..sim.recording import build_events
    seg = sim.timeline
    t1 = seg["t1"]
    k = int(np.searchsorted(t1, since_ns, side="right"))
    b0 = b1 = None
    if sim.params.blink.enabled:
        rows = sim.blinks
        first = int(seg["t0"][k]) if k < t1.size else since_ns
        m = int(np.searchsorted(rows["t1"], first, side="right"))
        b0, b1 = rows["t0"][m:], rows["t1"][m:]
    evs = build_events(seg["t0"][k:], t1[k:], seg["kind"][k:], b0, b1, until_ns)
    return [e for e in evs if since_ns < int(round((e[0] + e[1]) * NS)) < until_ns]


def run_simulate(req: SimulateRequest,
                 progress: Callable[[float], None] | None = None) -> list[Path]:
    """Simulate and write; return the paths written.

    ``progress`` is called with the simulated seconds done after each block.
    Raises :class:`SimulateError` for a request that cannot be carried out and
    :class:`eyeviewer.io.gaze.GazeWriteError` if writing fails (nothing is left
    half-written in either case, nor on KeyboardInterrupt).
    """
    check_request(req)
    from ..sim.simulator import Simulator
    sim = Simulator(req.params, seed=req.seed, source=req.source)
    end_ns = int(round(req.duration_s * NS))
    step_ns = max(int(BLOCK_SAMPLES / req.params.sampling.rate_hz * NS), 1)
    meta = GazeMeta(req.params, req.seed, sim.source.name, req.duration_s)
    asc = req.fmt == "asc"
    try:
        with GazeStream(req.out, req.fmt, meta, req.subject) as gs:
            t = 0
            settled = 0
            while True:
                t = min(t + step_ns, end_ns)
                sim.advance_to_ns(t)
                gs.write(sim.pop_samples())
                if asc and t < end_ns:
                    evs = _new_events(sim, settled, t)
                    if evs:
                        settled = int(round((evs[-1][0] + evs[-1][1]) * NS))
                        gs.settle(evs, settled)
                if progress is not None:
                    progress(t / NS)
                if t >= end_ns:
                    break
            return gs.finish(sim.events(req.duration_s))
    except OutputError as e:
        raise GazeWriteError(f"--out {req.out}: {e}") from None
    except OSError as e:
        if isinstance(e, GazeWriteError):
            raise
        raise GazeWriteError(f"--out {req.out}: cannot write: {e.strerror or e}") from None


__all__ = ["SimulateRequest", "SimulateError", "run_simulate", "check_request", "output_names"]
