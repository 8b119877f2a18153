"""The ``export`` pipeline: a simulated run rendered off-screen to H.264 MP4 or PNGs.

Frames are sampled from the streaming :class:`~eyeviewer.sim.Simulator` at the
video's frame times ``k / fps``, rendered off-screen (EGL) and written by the
sinks of :mod:`eyeviewer.io.video` (atomic: the final name appears only when
the file, or every PNG, is complete).  With ``gaze`` the matching BIDS physio
files are written beside the output, named after it (``eye.mp4`` ->
``eye_physio.tsv.gz`` + ``eye_physio.json`` + ``eye_physioevents.tsv.gz`` +
``eye_physioevents.json``; a frames folder ``frames/`` -> ``frames_physio...``
beside the folder).

Outputs are never replaced or mixed silently: an existing MP4 or gaze file, or
a frames folder that holds anything, is refused (:class:`OutputError`) unless
the request says ``overwrite``; then a frames folder loses its old frames when
the new ones are complete.  Every check runs before the first frame is drawn.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Iterator, Literal, MutableMapping, Protocol

from ..errors import BadInput, Unavailable
from ..io.atomic import OutputError, check_writable_dir, out_name
from ..io.video import VIDEO_SUFFIXES

if TYPE_CHECKING:
    from ..sim import LookPointSource, Params

Kind = Literal["mp4", "png"]

#: set for an export unless the user's environment sets them (they must be set
#: before the process's first GL context).  ``LP_NUM_THREADS=0``: Mesa's software
#: rasterizer (llvmpipe) draws in the calling thread instead of its own pool, which
#: costs less CPU for the same export time (bench/bench_render.py); no effect on
#: other GL drivers.
EXPORT_ENV = {"LP_NUM_THREADS": "0"}


class ExportError(BadInput):
    """Bad export request (reported as one line, exit status 2)."""


class Progress(Protocol):
    def update(self, n: int = 1) -> Any: ...

    def close(self) -> Any: ...


#: ``factory(total)`` -> a progress counter (tqdm's interface: update, close)
ProgressFactory = Callable[[int], Progress]


def apply_export_env(environ: MutableMapping[str, str]) -> None:
    """Set :data:`EXPORT_ENV` in ``environ`` (``os.environ``) where it is unset."""
    for key, value in EXPORT_ENV.items():
        environ.setdefault(key, value)


def parse_output(text: str) -> tuple[Path, Kind]:
    """The path and kind of an ``--out`` value: ``FILE.mp4`` or a folder ``DIR/`` (or
    an existing folder) for PNG frames; ExportError otherwise."""
    p = out_name(text, ExportError, "give FILE.mp4, or DIR/ for PNG frames")
    if text.endswith(("/", os.sep)) or p.is_dir():
        return p, "png"
    if p.suffix.lower() in VIDEO_SUFFIXES:
        return p, "mp4"
    raise ExportError(f"--out {text}: unknown output type {p.suffix or '(none)'!r}; allowed: "
                      "FILE.mp4 or a folder DIR/ for PNG frames")


def frame_count(duration_s: float, fps: int) -> int:
    """Frames at times ``k / fps`` for ``k = 0 .. n-1`` covering ``duration_s``."""
    from ..io.video import frame_count as count
    return count(duration_s, fps)


@dataclass(frozen=True)
class ExportRequest:
    """What ``eyeviewer export`` does, as typed values (``cli`` builds it).

    ``renderer_factory(size, eyes=, plane_distance_m=)`` makes the renderer
    (default :class:`eyeviewer.render.OffscreenRenderer`): tests pass a GL-free
    one with the same ``render``/``release``/``size``/``last_changed``.
    """

    out: Path
    kind: Kind
    duration_s: float
    params: "Params"
    source: "LookPointSource"
    seed: int = 1
    fps: int = 30
    size: tuple[int, int] = (1280, 720)
    gaze: bool = False
    single_eye: bool = False
    look_point: bool = False
    overwrite: bool = False
    progress: ProgressFactory | None = None
    renderer_factory: Callable[..., Any] | None = None

    @property
    def n_frames(self) -> int:
        return frame_count(self.duration_s, self.fps)

    @property
    def gaze_folder(self) -> Path:
        """Where the gaze files go: beside the video, or beside the frames folder."""
        return self.out.parent

    @property
    def gaze_stem(self) -> str:
        """The gaze files' name stem: the video's (``eye.mp4`` -> ``eye``), or the
        frames folder's name."""
        if self.kind == "mp4":
            return self.out.stem
        return self.out.absolute().name or "frames"

    def gaze_files(self) -> list[Path]:
        from ..io.bids import gaze_names
        return [self.gaze_folder / n for n in gaze_names("bids", self.gaze_stem)]


@dataclass(frozen=True)
class ExportResult:
    files: list[Path]       #: the video (or the frames folder), then any gaze files


def check_request(req: ExportRequest) -> None:
    """Refuse a request whose outputs cannot be written or would replace others
    (ExportError, OutputError); nothing is written."""
    w, h = req.size
    if req.kind == "mp4" and (w % 2 or h % 2):
        raise ExportError(f"--size {w}x{h}: H.264 (yuv420p) needs an even width and height")
    if req.kind == "png":
        check_writable_dir(req.out)
        if req.out.is_dir() and any(req.out.iterdir()) and not req.overwrite:
            raise OutputError(f"{req.out} is not empty; give --overwrite to replace its "
                              "frames, or an empty or new folder")
    else:
        check_writable_dir(req.out.parent if str(req.out.parent) else Path("."))
        if req.out.is_dir():
            raise OutputError(f"{req.out} is a folder; give a file name")
        if req.out.exists() and not req.overwrite:
            raise OutputError(f"{req.out} exists; give --overwrite to replace it")
    if req.gaze:
        check_writable_dir(req.gaze_folder)
        taken = [p for p in req.gaze_files() if p.exists()]
        if taken and not req.overwrite:
            raise OutputError(f"{taken[0]} exists (the gaze data of --gaze); give "
                              "--overwrite to replace it")


def run_export(req: ExportRequest) -> ExportResult:
    """Render and write the export; raises the errors of :mod:`eyeviewer.errors`
    (bad request, output refused, no EGL, encoder failed) and lets KeyboardInterrupt
    and :class:`~eyeviewer.interrupts.Terminated` through once nothing partial is
    left (the encoder stopped, the temporary files removed)."""
    from ..io.video import EncoderError, export_frames, gaze_recording, iter_states, rendered_frames
    from ..sim import Simulator
    check_request(req)
    w, h = req.size
    n = req.n_frames
    sim = Simulator(req.params, seed=req.seed, source=req.source)
    blocks: list[Any] = []

    apply_export_env(os.environ)
    factory = req.renderer_factory
    try:
        if factory is None:
            from ..render import OffscreenRenderer
            factory = OffscreenRenderer
        renderer = factory((w, h), eyes=1 if req.single_eye else 2,
                           plane_distance_m=req.params.geometry.plane_distance_m)
    except Exception as e:  # no EGL / GL 3.3
        raise Unavailable(f"cannot create an off-screen OpenGL context (EGL): "
                          f"{str(e).splitlines()[0] if str(e) else type(e).__name__}") from None

    def states() -> Iterator[Any]:
        for state in iter_states(sim, n, req.fps):
            block = sim.pop_samples()          # popped every frame: memory stays flat
            if req.gaze:
                blocks.append(block)
            yield state

    frames = rendered_frames(renderer, states(), req.kind, show_look_point=req.look_point)
    bar = req.progress(n) if req.progress is not None else None
    try:
        export_frames(frames, req.out, req.kind, (w, h), req.fps, n, progress=bar,
                      replace_frames=req.overwrite)
    except EncoderError as e:
        raise EncoderError(f"--out {req.out}: the video encoder failed: {e}") from None
    except OutputError as e:
        raise OutputError(f"--out {req.out}: {e}") from None
    except OSError as e:
        raise OutputError(f"--out {req.out}: cannot write: {e.strerror or e}") from None
    finally:
        if bar is not None:
            bar.close()
        renderer.release()

    written = [req.out]
    if req.gaze:
        from ..io.gaze import GazeWriteError, write_gaze
        rec = gaze_recording(sim, blocks, req.duration_s)
        try:
            written += list(write_gaze(rec, req.gaze_folder, fmt="bids", stem=req.gaze_stem))
        except GazeWriteError as e:
            raise GazeWriteError(f"--gaze: cannot write the gaze data in {req.gaze_folder}: "
                                 f"{e}") from None
    return ExportResult(written)


__all__ = ["ExportRequest", "ExportResult", "ExportError", "run_export", "check_request",
           "parse_output", "frame_count", "apply_export_env", "EXPORT_ENV"]
