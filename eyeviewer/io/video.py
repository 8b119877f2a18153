"""Video output: frame sinks (ffmpeg H.264 MP4, PNG folder) and frame conversion.

The ``export`` job itself (renderer, environment, outputs) is
:mod:`eyeviewer.pipelines.export`.  Frames are sampled from the streaming
:class:`~eyeviewer.sim.Simulator` at the video's frame times ``k / fps``,
rendered with EGL (:class:`OffscreenRenderer`), and handed to a writer thread
through a small bounded queue, so rendering and encoding overlap and memory stays
flat however long the video.  Output is atomic: the final name appears only when
the file (or every PNG) is complete.
"""

from __future__ import annotations

import queue
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, cast

import numpy as np
from numpy.typing import NDArray

from ..errors import Failed
from ..interrupts import deferred
from .atomic import atomic_file, atomic_files

VIDEO_SUFFIXES = (".mp4",)
#: libx264 settings (yuv420p for players everywhere); "medium" is x264's own default
H264_OPTIONS = {"crf": "20", "preset": "medium"}
#: encoder threads (0: libx264 decides, about 1.5 per CPU)
H264_THREADS = 0
#: the names :class:`PngSink` gives frames (as a glob pattern)
FRAME_PATTERN = "frame_*.png"


def frame_count(duration_s: float, fps: int) -> int:
    """Frames at times ``k / fps`` for ``k = 0 .. n-1`` covering ``duration_s``."""
    return max(1, int(round(duration_s * fps)))


#: seconds an aborted export waits for its writer thread
ABORT_WAIT_S = 0.3


class _Writer:
    """A thread that consumes frames from a bounded queue and writes them."""

    _STOP = object()

    def __init__(self, sink: Callable[[NDArray[np.uint8]], None], depth: int = 4) -> None:
        """``depth``: frames the queue holds (the renderer may run that far ahead)."""
        self._sink = sink
        self._q: queue.Queue[Any] = queue.Queue(maxsize=depth)
        self.error: BaseException | None = None
        self._abort = threading.Event()
        self._t = threading.Thread(target=self._run, name="eyeviewer-writer", daemon=True)
        self._t.start()

    def _run(self) -> None:
        while True:
            item = self._q.get()
            if item is self._STOP:
                return
            if self._abort.is_set() or self.error is not None:
                continue
            try:
                self._sink(item)
            except BaseException as e:  # reported in the main thread
                self.error = e

    def put(self, frame: NDArray[np.uint8]) -> None:
        if self.error is not None:
            raise self.error
        self._q.put(frame)

    def close(self, abort: bool = False) -> None:
        """Wait for the queued frames to be written (``abort``: drop them, and wait
        at most :data:`ABORT_WAIT_S` for the thread)."""
        if not abort:
            self._q.put(self._STOP)
            self._t.join()
            if self.error is not None:
                raise self.error
            return
        self._abort.set()
        while True:               # drop queued frames so the thread sees STOP quickly
            try:
                self._q.put_nowait(self._STOP)
                break
            except queue.Full:
                try:
                    self._q.get_nowait()
                except queue.Empty:
                    pass
        # a thread stuck in its sink (the encoder is already stopped) is a daemon:
        # it must not hold up an interrupted command
        self._t.join(ABORT_WAIT_S)

    @property
    def alive(self) -> bool:
        return self._t.is_alive()


class EncoderError(Failed):
    """The video encoder (the ffmpeg process) failed; the message says how."""


class Mp4Sink:
    """H.264 yuv420p MP4 written by an ffmpeg process (imageio-ffmpeg's binary, with
    libx264) that reads raw yuv420p frames from a pipe.

    The encoder runs outside this process: it never waits for Python's GIL, and
    the writer thread only converts and writes into the pipe (the write releases
    the GIL), so rendering and encoding use the CPUs together (an encoder in
    this process, through PyAV, kept them less busy: README).  Call with ``(H, W, 3)`` RGB
    frames, ``(H * 3 // 2, W)`` yuv420p planes laid out as PyAV's ``to_ndarray``
    gives them, or :class:`Patch` es (a run of them starts with a whole frame);
    RGB is converted by :class:`Yuv420Frames` (FFmpeg's swscale, bilinear).
    """

    def __init__(self, path: Path, size: tuple[int, int], fps: int) -> None:
        import subprocess
        import tempfile

        import imageio_ffmpeg
        w, h = size
        self._size = size
        self._yuv = Yuv420Frames(size)
        self._log = tempfile.TemporaryFile()      # ffmpeg's messages, for errors
        options = [a for key, value in H264_OPTIONS.items() for a in (f"-{key}", value)]
        try:
            # ("file:": a path with a colon is not taken for a protocol)
            cmd = [imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-loglevel", "error",
                   "-y", "-f", "rawvideo", "-pix_fmt", "yuv420p", "-s", f"{w}x{h}",
                   "-r", str(fps), "-i", "pipe:0", "-an", "-c:v", "libx264", *options,
                   "-threads", str(H264_THREADS), "-pix_fmt", "yuv420p", "-f", "mp4",
                   f"file:{path}"]
            with deferred():   # a signal now would lose the handle the cleanup needs
                self._p = subprocess.Popen(cmd, stdin=subprocess.PIPE,
                                           stdout=subprocess.DEVNULL, stderr=self._log)
        except (OSError, RuntimeError) as e:      # no ffmpeg binary, or not runnable
            self._log.close()
            raise EncoderError(f"cannot start ffmpeg: {e}") from None

    def _failure(self) -> EncoderError:
        """ffmpeg's first message (the cause; the rest follows from it), without
        its ``[component @ 0x...]`` prefixes."""
        import re
        self._log.seek(0)
        lines = self._log.read().decode(errors="replace").strip().splitlines()
        if not lines:
            return EncoderError(f"ffmpeg exited with status {self._p.poll()}")
        return EncoderError(re.sub(r"^(\[[^\]]*\]\s*)+", "", lines[0]).strip() or lines[0])

    def __call__(self, image: "NDArray[np.uint8] | Patch") -> None:
        if isinstance(image, Patch):
            planes = self._yuv.apply(image, copy=False)
        elif image.ndim == 3:
            planes = self._yuv.whole(image, copy=False)
        else:
            planes = np.ascontiguousarray(image)
        try:
            assert self._p.stdin is not None
            self._p.stdin.write(planes.data.cast("B"))
        except (BrokenPipeError, ValueError):
            self._p.wait()
            raise self._failure() from None

    def close(self) -> None:
        try:
            assert self._p.stdin is not None
            self._p.stdin.close()
        except BrokenPipeError:
            pass
        if self._p.wait() != 0:
            raise self._failure()
        self._log.close()

    def abort(self) -> None:
        """Stop the encoder now (killed and waited for: no process outlives this)."""
        try:
            self._p.kill()
        except OSError:
            pass
        self._p.wait()

    def release(self) -> None:
        """Close the pipe and the log after :meth:`abort` (once no thread writes)."""
        try:
            if self._p.stdin is not None:
                self._p.stdin.close()
        except (OSError, ValueError):
            pass
        self._log.close()


class PngSink:
    """Zero-padded PNG frames ``frame_000000.png`` ... into a folder."""

    def __init__(self, folder: Path, n_frames: int) -> None:
        self._dir = folder
        self._width = max(6, len(str(n_frames - 1)))
        self._k = 0

    def __call__(self, rgb: NDArray[np.uint8]) -> None:
        from PIL import Image
        name = self._dir / f"frame_{self._k:0{self._width}d}.png"
        Image.fromarray(rgb).save(name, compress_level=3)
        self._k += 1

    def close(self) -> None:
        pass

    def abort(self) -> None:
        pass

    def release(self) -> None:
        pass


@dataclass(frozen=True)
class Patch:
    """A frame given as a change to the one before it: ``rgb`` is the new frame's
    ``[y0:y1, x0:x1]`` region (``box``): the region to paste (``inner``: the
    changed rectangle, widened by :data:`Yuv420Frames.SPREAD`) with
    :data:`Yuv420Frames.MARGIN` pixels around it (both ``(x0, y0, x1, y1)``,
    image pixels, even).  The first frame of a run is a patch covering it all."""

    rgb: NDArray[np.uint8]
    box: tuple[int, int, int, int]
    inner: tuple[int, int, int, int]

    @property
    def nbytes(self) -> int:
        return int(self.rgb.nbytes)


class Yuv420Frames:
    """RGB frames -> yuv420p planes (the encoder's input), converting only what changed.

    Consecutive exported frames differ only where the eyes and the look point are
    (:attr:`eyeviewer.render.OffscreenRenderer.last_changed`), so only that
    rectangle, aligned to even pixels and widened by :data:`MARGIN` pixels for the
    chroma filter, is converted (FFmpeg's swscale through PyAV, bilinear, as
    :meth:`whole` converts whole frames) and pasted into the last frame's planes.
    The planes are the same as a whole-frame conversion's, bit for bit
    (tests/render/test_render_export.py).  :meth:`patch` cuts the region out of a
    frame (cheap: a copy, done where the frame is made); :meth:`apply` converts
    and pastes it (in the encoder's thread).
    """

    #: pixels (even) pasted beyond the changed rectangle: the chroma samples a
    #: change reaches (swscale's vertical chroma filter: one chroma row either side)
    SPREAD = 2
    #: pixels converted beyond the pasted rectangle and then dropped, so that the
    #: pasted samples see all their neighbours (2 suffice; 8 for margin)
    MARGIN = 8

    def __init__(self, size: tuple[int, int]) -> None:
        w, h = size
        if w % 2 or h % 2:
            raise ValueError(f"yuv420p needs an even width and height, not {w}x{h}")
        self._size = (w, h)
        self._buf: NDArray[np.uint8] | None = None

    def patch(self, rgb: NDArray[np.uint8], changed: tuple[int, int, int, int] | None
              ) -> Patch:
        """The :class:`Patch` that turns the last frame into ``rgb``, given that they
        differ only inside ``changed`` ``(x, y, w, h)`` (image pixels, top row
        first; None: anywhere; the first frame after this object's creation must
        be whole: ``changed`` None or the full size)."""
        w, h = self._size
        if changed is None:
            changed = (0, 0, w, h)
        x, y, cw, ch = changed
        if cw <= 0 or ch <= 0:
            return Patch(rgb[0:0, 0:0].copy(), (0, 0, 0, 0), (0, 0, 0, 0))
        # even corners, outward, and SPREAD more: a changed pixel also changes
        # the chroma samples whose filter reaches it (swscale's vertical chroma
        # filter spans 4 luma rows), and those must be pasted too
        g = self.SPREAD
        x0, y0 = max(0, x - x % 2 - g), max(0, y - y % 2 - g)
        x1 = min(w, x + cw + (x + cw) % 2 + g)
        y1 = min(h, y + ch + (y + ch) % 2 + g)
        m = self.MARGIN
        box = (max(0, x0 - m), max(0, y0 - m), min(w, x1 + m), min(h, y1 + m))
        return Patch(rgb[box[1]:box[3], box[0]:box[2]].copy(), box, (x0, y0, x1, y1))

    @staticmethod
    def _convert(rgb: NDArray[np.uint8]) -> NDArray[np.uint8]:
        """yuv420p planes of an RGB image (swscale through PyAV, bilinear)."""
        import av
        frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(rgb), format="rgb24")
        # PyAV's stubs give the union of every format's dtype; yuv420p is uint8
        return cast(NDArray[np.uint8], frame.reformat(format="yuv420p").to_ndarray())

    def whole(self, rgb: NDArray[np.uint8], copy: bool = True) -> NDArray[np.uint8]:
        """The planes of a whole RGB frame (``copy`` as in :meth:`apply`)."""
        self._buf = self._convert(rgb)
        return self._buf.copy() if copy else self._buf

    def apply(self, p: Patch, copy: bool = True) -> NDArray[np.uint8]:
        """The planes ``(H * 3 // 2, W)`` of the frame ``p`` makes (a new array; with
        ``copy=False`` this object's own, valid until the next call)."""
        w, h = self._size
        bx0, by0, bx1, by1 = p.box
        x0, y0, x1, y1 = p.inner
        if (bx0, by0, bx1, by1) == (0, 0, w, h):
            return self.whole(p.rgb, copy)
        if self._buf is None:
            raise ValueError("the first patch must cover the whole frame")
        if x1 > x0 and y1 > y0:
            sub = self._convert(p.rgb)
            sw, sh = bx1 - bx0, by1 - by0
            buf = self._buf
            buf[y0:y1, x0:x1] = sub[y0 - by0:y1 - by0, x0 - bx0:x1 - bx0]       # Y
            for k in range(2):                                                  # U, V
                _chroma(buf, w, h, k)[y0 // 2:y1 // 2, x0 // 2:x1 // 2] = _chroma(
                    sub, sw, sh, k)[(y0 - by0) // 2:(y1 - by0) // 2,
                                    (x0 - bx0) // 2:(x1 - bx0) // 2]
        return self._buf.copy() if copy else self._buf

    def __call__(self, rgb: NDArray[np.uint8], changed: tuple[int, int, int, int] | None
                 ) -> NDArray[np.uint8]:
        """``apply(patch(rgb, changed))``: the planes of ``rgb``."""
        return self.apply(self.patch(rgb, changed))


def _chroma(planes: NDArray[np.uint8], w: int, h: int, k: int) -> NDArray[np.uint8]:
    """Chroma plane ``k`` (0: U, 1: V) of yuv420p ``planes`` as a ``(h/2, w/2)`` view."""
    n = (h // 2) * (w // 2)
    return planes.reshape(-1)[w * h + k * n:w * h + (k + 1) * n].reshape(h // 2, w // 2)


def rendered_frames(renderer: Any, states: Iterable[Any], kind: str, *,
                    show_look_point: bool = False) -> Iterator[Any]:
    """The frames of ``states`` as ``renderer`` (an OffscreenRenderer) draws them, in
    the form the ``kind`` of output takes: for ``"mp4"`` :class:`Patch` es (only
    what changed, turned into yuv420p in the encoder's thread), for ``"png"`` RGB
    images."""
    if kind == "mp4":
        yuv = Yuv420Frames(renderer.size)
        for k, state in enumerate(states):
            rgb = renderer.render(state, show_look_point=show_look_point, copy=False)
            # (converted in the encoder's thread; a run starts with a whole frame)
            yield yuv.patch(rgb, renderer.last_changed if k else None)
    else:
        for state in states:
            yield renderer.render(state, show_look_point=show_look_point)


def iter_states(sim: Any, n_frames: int, fps: int) -> Iterator[Any]:
    """Eye states at the frame times ``k / fps`` (streaming; samples stay in ``sim``)."""
    yield sim.state()
    for k in range(1, n_frames):
        yield sim.advance_to_ns(round(k * 1e9 / fps))


def gaze_recording(sim: Any, blocks: list[Any], duration_s: float) -> Any:
    """The Recording of a streamed run: ``blocks`` popped frame by frame, plus the
    samples up to ``duration_s`` (after the last frame)."""
    from ..sim.recording import SampleBlock
    sim.advance_to_ns(round(duration_s * 1e9))
    return sim.recording(SampleBlock.concat([*blocks, sim.pop_samples()]), duration_s)


def export_frames(frames: Iterator[Any], out: Path, kind: str,
                  size: tuple[int, int], fps: int, n_frames: int,
                  progress: Any = None, replace_frames: bool = False) -> None:
    """Write ``frames`` atomically to ``out`` (an MP4 file or a PNG folder); for MP4,
    frames as :class:`Mp4Sink` takes them.  ``replace_frames``: the PNG frames of an
    earlier export in ``out`` are removed when the new ones are complete."""
    if kind == "mp4":
        with atomic_file(out, suffix=".mp4") as tmp:
            _drain(frames, Mp4Sink(tmp, size, fps), progress)
    else:
        with atomic_files(out, clear=FRAME_PATTERN if replace_frames else None) as stage:
            _drain(frames, PngSink(stage, n_frames), progress)


#: bytes of frames the writer's queue may hold, counted as whole RGB frames (12
#: at 1280x720; the export's patches are smaller): the renderer runs ahead while
#: the encoder is the slower one (a deeper queue gained nothing).
QUEUE_BYTES = 32 << 20


def _drain(frames: Iterator[Any], sink: Any, progress: Any) -> None:
    writer = None
    try:
        for img in frames:
            if writer is None:        # the queue's depth from the frames' size
                writer = _Writer(sink, depth=max(4, QUEUE_BYTES // max(img.nbytes, 1)))
            writer.put(img)
            if progress is not None:
                progress.update(1)
        if writer is not None:
            writer.close()
        sink.close()
    except BaseException:
        with deferred():       # a second signal must not cut the cleanup short
            sink.abort()       # first: a writer blocked on a stalled encoder is freed
            if writer is not None:
                writer.close(abort=True)
            if writer is None or not writer.alive:
                sink.release()
        raise
