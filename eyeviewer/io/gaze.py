"""Gaze data export: BIDS 1.11 eye-tracking physio files, one CSV, or EyeLink-style ASC.

File names come from :mod:`eyeviewer.io.bids`; in BIDS all files lie directly in
``out``::

    sub-<id>_task-<source>_recording-eye1_physio.tsv.gz        samples, no header
    sub-<id>_task-<source>_recording-eye1_physio.json          sidecar
    sub-<id>_task-<source>_recording-eye1_physioevents.tsv.gz  onset, duration, trial_type
    sub-<id>_task-<source>_recording-eye1_physioevents.json

Missing values are written ``n/a`` (BIDS) or empty (CSV); floats are written with
a fixed number of decimals (timestamps to the nanosecond, exactly).

Samples are written as they come (:class:`GazeStream`), in blocks of a fixed
number of rows, so memory stays flat whatever the duration and the bytes do not
depend on how the samples were handed in.  Blocks are formatted
(:mod:`eyeviewer.io.textfmt`) and compressed inline or, with more than two
cores, in worker threads (numpy and the compressor release the GIL for most of
their work); the ``.tsv.gz`` is one gzip member whose deflate
stream is the blocks' independently compressed, sync-flushed pieces (as pigz
does), so any gzip reader reads it and the bytes do not depend on the number of
threads.  Files are written into a staging folder and moved in only when all are
complete (nothing is left half-written on an error or Ctrl-C).
"""

from __future__ import annotations

import collections
import contextlib
import gzip
import json
import os
import struct
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import IO, TYPE_CHECKING, Any, Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from ..errors import OutputRefused
from ..sim.recording import COLUMN_INFO, COLUMNS, LABELS, NS, Recording, SampleBlock
from . import bids
from .atomic import OutputError, atomic_file, atomic_files, check_writable_dir
from .bids import BidsLabelError, bids_stem, gaze_names
from .textfmt import Codes, Fixed, Nanos, format_rows

if TYPE_CHECKING:
    from ..sim.params import Params

try:  # ISA-L's deflate is several times faster than zlib's at the same ratio
    from isal import isal_zlib as _zlib
except ImportError:  # pragma: no cover - isal is a dependency; zlib is the fallback
    import zlib as _zlib  # type: ignore[no-redef]


class GazeWriteError(OutputRefused, OSError):
    """Gaze output cannot be written; the message says where and why."""


#: rows per formatted and compressed block (about 6 MB of text)
BLOCK_ROWS = 1 << 15
#: compression level of the ``.tsv.gz`` files (fast; the ratio is within a few % of level 6)
GZIP_LEVEL = 1

#: decimals per sample column (deg to 1e-6, i.e. 0.0036 arcsec; time to 1 ns)
_DECIMALS = {"x": 6, "y": 6, "pupil_tracked": 5, "x_clean": 6, "y_clean": 6,
             "x_target": 6, "y_target": 6, "lid": 5}


@dataclass(frozen=True)
class GazeMeta:
    """How a recording was made (what the sidecar and the ASC header say)."""
    params: "Params"
    seed: int
    source: str
    duration_s: float

    @classmethod
    def of(cls, rec: Recording) -> "GazeMeta":
        return cls(rec.params, rec.seed, rec.source, rec.duration_s)


def _table_text(block: SampleBlock, sep: bytes, na: bytes) -> bytes:
    c = block.cols
    cols: list[Any] = [Nanos(c["t_ns"])]
    cols += [Fixed(c[k], d, na) for k, d in _DECIMALS.items()]
    cols.append(Codes(c["label"], LABELS))
    return format_rows(cols, sep)


def _events_text(events: Sequence[tuple[float, float, str]], sep: str) -> str:
    return "".join(f"{onset:.9f}{sep}{dur:.9f}{sep}{kind}\n" for onset, dur, kind in events)


def physio_sidecar(rec: Recording | GazeMeta) -> dict[str, Any]:
    """The ``_physio.json`` sidecar: BIDS fields plus the seed and every parameter."""
    side: dict[str, Any] = {
        "SamplingFrequency": rec.params.sampling.rate_hz,
        "StartTime": 0.0,
        "Columns": list(COLUMNS),
        "PhysioType": "eyetrack",
        "RecordedEye": "cyclopean",
        "SampleCoordinateSystem": "eye-in-head",
        "SampleCoordinateUnits": "deg",
        "EnvironmentCoordinates": "center",
        "Manufacturer": "eyeviewer (synthetic data)",
        "ManufacturersModelName": "eyeviewer procedural eye-movement model",
        "SoftwareVersions": _version(),
        "EyeviewerSeed": rec.seed,
        "EyeviewerSource": rec.source,
        "EyeviewerDuration": rec.duration_s,
        "EyeviewerParameters": rec.params.to_dict(),
        "EyeviewerNotes": ("Sampling periods are N(1000/F, period_sd_ms) ms clipped below at "
                           "clock.h_s, so SamplingFrequency is the nominal rate."),
    }
    for name in COLUMNS:
        unit, desc = COLUMN_INFO[name]
        entry: dict[str, Any] = {"Description": desc}
        if unit:
            entry["Units"] = unit
        if name == "label":
            entry["Levels"] = {k: f"ground-truth {k}" for k in LABELS}
        side[name] = entry
    return side


def events_sidecar() -> dict[str, Any]:
    return {
        "Columns": ["onset", "duration", "trial_type"],
        "Description": "Ground-truth oculomotor events of the simulation; fixations and "
                       "saccades are cut where a blink covers them, so events do not overlap.",
        "onset": {"Description": "event start, seconds from the start of the recording",
                  "Units": "s"},
        "duration": {"Description": "event duration", "Units": "s"},
        "trial_type": {"Description": "event kind",
                       "Levels": {k: f"ground-truth {k}" for k in LABELS}},
    }


def _version() -> str:
    from .. import __version__
    return f"eyeviewer {__version__}"


# ------------------------------------------------------------------ block files
def _deflate(text: bytes) -> bytes:
    c = _zlib.compressobj(GZIP_LEVEL, _zlib.DEFLATED, -15)
    return c.compress(text) + c.flush(_zlib.Z_SYNC_FLUSH)


class _BlockFile:
    """A file written from blocks formatted (and deflated) in worker threads, in order."""

    _GZIP_HEADER = b"\x1f\x8b\x08\x00" + b"\x00\x00\x00\x00" + b"\x00\xff"  # mtime 0, OS unknown

    def __init__(self, path: Path, fmt: Callable[[SampleBlock], bytes], compress: bool,
                 pool: ThreadPoolExecutor | None, workers: int, header: bytes = b"") -> None:
        self._fh: IO[bytes] = open(path, "wb")
        self._fmt = fmt
        self._compress = compress
        self._pool = pool
        self._inflight: collections.deque[Future[tuple[bytes, bytes]]] = collections.deque()
        self._limit = workers + 1          # blocks in flight: bounds the memory
        self._crc = 0
        self._size = 0
        if compress:
            self._fh.write(self._GZIP_HEADER)
        if header:
            self._submit(lambda: header)

    def _submit(self, make: Callable[[], bytes]) -> None:
        def job() -> tuple[bytes, bytes]:
            text = make()
            return text, (_deflate(text) if self._compress else text)
        if self._pool is None:
            done: Future[tuple[bytes, bytes]] = Future()
            done.set_result(job())
            self._inflight.append(done)
        else:
            self._inflight.append(self._pool.submit(job))
        while len(self._inflight) > self._limit:
            self._drain_one()

    def write(self, block: SampleBlock) -> None:
        self._submit(lambda: self._fmt(block))

    def _drain_one(self) -> None:
        text, data = self._inflight.popleft().result()
        if self._compress:
            self._crc = _zlib.crc32(text, self._crc)
            self._size += len(text)
        self._fh.write(data)

    def close(self) -> None:
        while self._inflight:
            self._drain_one()
        if self._compress:   # an empty final block, then CRC-32 and size (RFC 1952)
            self._fh.write(b"\x03\x00" + struct.pack("<II", self._crc & 0xFFFFFFFF,
                                                     self._size & 0xFFFFFFFF))
        self._fh.close()

    def abort(self) -> None:
        for f in self._inflight:
            f.cancel()
        self._inflight.clear()
        self._fh.close()


class _Rechunk:
    """Regroups sample blocks of any sizes into blocks of exactly ``rows`` rows."""

    def __init__(self, rows: int) -> None:
        self.rows = rows
        self._parts: list[SampleBlock] = []
        self._n = 0

    def push(self, block: SampleBlock) -> list[SampleBlock]:
        if len(block):
            self._parts.append(block)
            self._n += len(block)
        out = []
        while self._n >= self.rows:
            whole = SampleBlock.concat(self._parts)
            k = (self._n // self.rows) * self.rows
            out += [SampleBlock({c: v[s:s + self.rows] for c, v in whole.cols.items()})
                    for s in range(0, k, self.rows)]
            rest = SampleBlock({c: v[k:] for c, v in whole.cols.items()})
            self._parts, self._n = ([rest] if len(rest) else []), len(rest)
        return out

    def flush(self) -> list[SampleBlock]:
        parts, self._parts, self._n = self._parts, [], 0
        return [SampleBlock.concat(parts)] if parts else []


def _default_threads() -> int:
    """Worker threads for formatting and compression: none (inline) on two cores or
    fewer, where the simulation, the formatting and the GIL already fill them and
    threads only add hand-overs."""
    cpus = os.cpu_count() or 1
    return 0 if cpus <= 2 else min(4, cpus - 1)


def gaze_file_names(fmt: str, source: str, subject: str = "01",
                    stem: str | None = None) -> list[str]:
    """The names :func:`write_gaze` writes (``stem`` given: named after it, not BIDS)."""
    return gaze_names(fmt, stem if stem is not None else bids_stem(subject, source))


class GazeStream:
    """Writes gaze files from sample blocks handed in as they are simulated.

    Use as a context manager::

        with GazeStream(out, "bids", meta) as gs:
            gs.write(block)          # as often as needed, in time order
            paths = gs.finish(events)

    ``threads``: worker threads for formatting and compressing blocks (0: inline;
    default: :func:`_default_threads`).  ``settle(events, settled_ns)`` (ASC only;
    ignored otherwise) hands in events
    known to be complete, so the ASC writer can write the samples before
    ``settled_ns`` and hold only the rest.  Nothing appears in ``out`` unless
    :meth:`finish` returns.
    """

    def __init__(self, out: Path, fmt: str, meta: GazeMeta, subject: str = "01",
                 stem: str | None = None, threads: int | None = None) -> None:
        if fmt not in bids.FORMATS:
            raise GazeWriteError(f"format {fmt!r} is not allowed; allowed: "
                                 f"{', '.join(bids.FORMATS)}")
        self.out = Path(out)
        self.fmt = fmt
        self.meta = meta
        self.names = gaze_file_names(fmt, meta.source, subject, stem)
        self.threads = _default_threads() if threads is None else threads
        self._stack = contextlib.ExitStack()
        self._chunks = _Rechunk(BLOCK_ROWS)
        self._table: _BlockFile | None = None
        self._asc: Any = None
        self._done = False

    def __enter__(self) -> "GazeStream":
        try:
            self._stage = self._stack.enter_context(atomic_files(self.out))
            self._pool = (self._stack.enter_context(ThreadPoolExecutor(self.threads))
                          if self.threads else None)
            first = self._stage / self.names[0]
            if self.fmt == "bids":
                self._table = _BlockFile(first, lambda b: _table_text(b, b"\t", b"n/a"), True,
                                         self._pool, max(self.threads, 1))
            elif self.fmt == "csv":
                header = (",".join(COLUMNS) + "\n").encode()
                self._table = _BlockFile(first, lambda b: _table_text(b, b",", b""), False,
                                         self._pool, max(self.threads, 1), header=header)
            else:
                from .asc import AscWriter
                fh = self._stack.enter_context(open(first, "w", encoding="ascii", newline="\n"))
                self._asc = AscWriter(fh, self.meta)
        except BaseException:
            self._stack.close()
            raise
        return self

    def write(self, block: SampleBlock) -> None:
        """Append samples (in time order)."""
        if self._asc is not None:
            self._asc.add(block)
            return
        assert self._table is not None
        for b in self._chunks.push(block):
            self._table.write(b)

    def settle(self, events: Sequence[tuple[float, float, str]], settled_ns: int) -> None:
        if self._asc is not None:
            self._asc.settle(events, settled_ns)

    def finish(self, events: Sequence[tuple[float, float, str]]) -> list[Path]:
        """Write the events and sidecars, close the files and move them into ``out``."""
        stage = self._stage
        if self._asc is not None:
            self._asc.close(events)
        else:
            assert self._table is not None
            for b in self._chunks.flush():
                self._table.write(b)
            self._table.close()
        if self.fmt == "bids":
            (stage / self.names[1]).write_text(json.dumps(physio_sidecar(self.meta), indent=2)
                                               + "\n")
            with open(stage / self.names[2], "wb") as raw, \
                    gzip.GzipFile(filename="", mode="wb", fileobj=raw, mtime=0) as gz:
                gz.write(_events_text(events, "\t").encode())
            (stage / self.names[3]).write_text(json.dumps(events_sidecar(), indent=2) + "\n")
        elif self.fmt == "csv":
            with open(stage / self.names[1], "w", newline="\n") as fh:
                fh.write("onset,duration,trial_type\n")
                fh.write(_events_text(events, ","))
        self._done = True
        self._stack.close()          # moves the staged files into ``out``
        return [self.out / n for n in self.names]

    def __exit__(self, et: type[BaseException] | None, e: BaseException | None,
                 tb: TracebackType | None) -> None:
        if self._done:
            return
        if self._table is not None:
            self._table.abort()
        if e is None:     # left without finish(): an error, never a partial output
            e = RuntimeError("GazeStream left before finish(); nothing was written")
            et, tb = RuntimeError, None
        self._stack.__exit__(et, e, tb)


def existing_outputs(out: Path, names: Sequence[str]) -> list[Path]:
    """Those of ``out / names`` that exist already."""
    return [out / n for n in names if os.path.lexists(out / n)]


def write_gaze(rec: Recording, out: Path, fmt: str = "bids", subject: str = "01",
               stem: str | None = None) -> list[Path]:
    """Write ``rec`` as ``fmt`` ("bids", "csv" or "asc") into folder ``out``.

    Files are named by :mod:`eyeviewer.io.bids` after ``subject`` and the source,
    or after ``stem`` if given (``<stem>_physio.tsv.gz``, ... : gaze written beside
    a video).  Existing files of those names are replaced.  Raises
    :class:`GazeWriteError` (one-line message) if ``out`` cannot be written.
    """
    out = Path(out)
    try:
        with GazeStream(out, fmt, GazeMeta.of(rec), subject, stem) as gs:
            gs.write(rec.samples)
            return gs.finish(rec.events)
    except (OutputError, BidsLabelError) as e:
        raise GazeWriteError(str(e)) from None
    except OSError as e:
        if isinstance(e, GazeWriteError):
            raise
        raise GazeWriteError(f"cannot write {out}: {e.strerror or e}") from None


def write_bids(rec: Recording, out: Path, subject: str = "01") -> list[Path]:
    """The four BIDS physio files of ``rec`` in ``out`` (see :func:`write_gaze`)."""
    return write_gaze(rec, out, "bids", subject)


def write_csv(rec: Recording, out: Path, subject: str = "01") -> list[Path]:
    """One CSV with a header and the export columns; events in a second CSV."""
    return write_gaze(rec, out, "csv", subject)


def read_bids_physio(path: str | Path) -> tuple[dict[str, NDArray[Any]], dict[str, Any]]:
    """Read an eyeviewer/BIDS ``_physio.tsv.gz`` (and its sidecar) into columns."""
    path = Path(path)
    side = json.loads((path.parent / bids.sidecar_of(path.name)).read_text())
    names = side["Columns"]
    with gzip.open(path, "rt") as fh:
        rows = [line.rstrip("\n").split("\t") for line in fh if line.strip()]
    cols: dict[str, NDArray[Any]] = {}
    for j, name in enumerate(names):
        vals = [r[j] for r in rows]
        if name == "label":
            cols[name] = np.asarray(vals)
        else:
            cols[name] = np.array([np.nan if v == "n/a" else float(v) for v in vals])
    return cols, side


__all__ = ["GazeWriteError", "GazeMeta", "GazeStream", "write_gaze", "write_bids", "write_csv",
           "read_bids_physio", "bids_stem", "gaze_file_names", "existing_outputs",
           "physio_sidecar", "events_sidecar", "atomic_file", "check_writable_dir", "NS"]
