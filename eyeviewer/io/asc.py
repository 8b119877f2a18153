"""EyeLink-style ASC export (``eyeviewer simulate --format asc``).

The file imitates what SR Research's ``edf2asc -ftime`` writes for a monocular
(right eye) recording, so that EyeLink tools and parsers read it (it is checked
against pymovements' ``from_asc`` in the test suite):

* a ``**`` preamble (eyeviewer, synthetic data, the screen geometry), then ``MSG``
  lines: ``DISPLAY_COORDS``, ``RECCFG``, ``GAZE_COORDS`` and ``EYEVIEWER_*``
  messages with the seed, the source and the screen geometry;
* ``START``, ``PRESCALER``, ``VPRESCALER``, ``PUPIL DIAMETER``, ``EVENTS`` and
  ``SAMPLES`` header lines;
* one sample line per tracker sample: time (ms, 3 decimals: the simulated
  sampling clock is irregular, so times are fractional as with ``-ftime``), gaze
  x, y (screen pixels, 1 decimal, ``.`` when lost), pupil diameter (mm, 3
  decimals; ``0.0`` when lost; EyeLink's own pupil units are arbitrary), and
  the flags field ``...``;
* the ground-truth events as ``SFIX``/``EFIX``, ``SSACC``/``ESACC`` and
  ``SBLINK``/``EBLINK`` lines, eye ``R``.  As in EyeLink files an event's start
  and end times are the times of its first and last *sample*, and the duration
  field is ``end - start`` plus one nominal sample period; the start line comes
  just before the event's first sample, the end line just after its last.  An
  event that holds no sample (possible only for slivers of a fixation cut by a
  blink) is not written.  ``EFIX`` carries the mean tracked x, y (px) and pupil;
  ``ESACC`` the tracked start and end x, y (px), the amplitude (deg, great-circle
  between the clean start and end positions) and the peak velocity (deg/s, of
  the clean signal, two-sample differences);
* ``END`` with the resolution (pixels per degree at the screen centre).

Pixel mapping (one convention, :mod:`eyeviewer.sim.geometry`): the screen is
the look plane at ``geometry.plane_distance_m`` (default 0.6 m), centred on the
primary position.  A gaze ``(x_deg, y_deg)`` (+x right, +y up) hits the plane at
``(D tan x, D tan y)`` metres and is written as pixel::

    x_px = W_px / 2 + D tan(x) * W_px / W_m
    y_px = H_px / 2 - D tan(y) * H_px / H_m      (origin top left, y down)

with the default screen :data:`DEFAULT_SCREEN`, 1920 x 1080 px of 0.53 x 0.30 m
(a 24-inch 16:9 monitor).  The inverse is
:func:`eyeviewer.sim.geometry.pixels_to_deg`, so ``recorded:FILE,units=px,...``
sources and pymovements' ``pix2deg`` (screen 53 x 30 cm at 60 cm) recover degrees.
``GAZE_COORDS 0 0 1919 1079`` lists the highest pixel index, as EyeLink does.
Gaze off the screen gives negative or too-large pixels, as in EyeLink files.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, Sequence

import numpy as np
from numpy.typing import NDArray

from ..sim import geometry
from ..sim.geometry import amplitude_deg
from ..sim.recording import NS, Recording, SampleBlock
from .atomic import atomic_file
from .bids import bids_stem, gaze_names
from .textfmt import Fixed, format_rows, row_lengths

if TYPE_CHECKING:
    from .gaze import GazeMeta


@dataclass(frozen=True)
class Screen:
    """A screen: resolution (px) and physical size (m)."""
    width_px: int = 1920
    height_px: int = 1080
    width_m: float = 0.53
    height_m: float = 0.30


DEFAULT_SCREEN = Screen()

_START = {"fixation": "SFIX", "saccade": "SSACC", "blink": "SBLINK"}
_END = {"fixation": "EFIX", "saccade": "ESACC", "blink": "EBLINK"}


def deg_to_pixels(x_deg: NDArray[np.float64], y_deg: NDArray[np.float64], screen: Screen,
                  distance_m: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Gaze (deg, +y up) -> screen pixels (origin top left, +y down); see the module doc."""
    return geometry.deg_to_pixels(x_deg, y_deg, screen_px=(screen.width_px, screen.height_px),
                                  screen_m=(screen.width_m, screen.height_m),
                                  distance_m=distance_m)


def pixels_per_degree(screen: Screen, distance_m: float) -> tuple[float, float]:
    """Resolution at the screen centre (px/deg), as in EyeLink's ``RES`` fields."""
    d = distance_m * np.tan(np.radians(1.0))
    return (float(d * screen.width_px / screen.width_m),
            float(d * screen.height_px / screen.height_m))


def _fmt(v: float, dec: int, na: str = ".") -> str:
    return na if not np.isfinite(v) else f"{v:.{dec}f}"


def _ms(t_ms: float) -> str:
    """A time in ms with 3 decimals, rounded exactly as the sample lines are
    (:mod:`eyeviewer.io.textfmt`), so an event's times match its samples' times."""
    q = round(abs(t_ms) * 1000.0)
    return f"{'-' if t_ms < 0 else ''}{q // 1000}.{q % 1000:03d}"


def _end_ns(event: tuple[float, float, str]) -> int:
    return int(round((event[0] + event[1]) * NS))


class AscWriter:
    """Writes an ASC file from sample blocks and completed events, as they come.

    Samples are held until the events that cover them are known (:meth:`settle`),
    so memory is bounded by the longest event plus one block, whatever the
    duration.  The bytes do not depend on how samples and events were handed in.
    """

    _KEYS = ("t_ns", "xp", "yp", "pupil", "xc", "yc")

    def __init__(self, fh: IO[str], meta: "GazeMeta | Recording",
                 screen: Screen = DEFAULT_SCREEN) -> None:
        self.fh = fh
        self.meta = meta
        self.screen = screen
        self.dist = meta.params.geometry.plane_distance_m
        self.period_ms = 1000.0 / meta.params.sampling.rate_hz
        self._buf: dict[str, NDArray[Any]] = {k: np.zeros(0) for k in self._KEYS}
        self._buf["t_ns"] = np.zeros(0, np.int64)
        self._events: list[tuple[float, float, str]] = []
        self._settled = -1
        self._started = False
        self._t_end: str | None = None

    def add(self, block: SampleBlock) -> None:
        """Append samples (in time order); they are written once settled."""
        if not len(block):
            return
        c = block.cols
        xp, yp = deg_to_pixels(c["x"], c["y"], self.screen, self.dist)
        new = {"t_ns": c["t_ns"], "xp": xp, "yp": yp, "pupil": c["pupil_tracked"],
               "xc": c["x_clean"], "yc": c["y_clean"]}
        self._buf = {k: np.concatenate([self._buf[k], new[k]]) for k in self._KEYS}

    def settle(self, events: Sequence[tuple[float, float, str]], settled_ns: int) -> None:
        """``events`` are complete (in order, ending at or before ``settled_ns``), and
        no other event ends before ``settled_ns``: write the samples before it."""
        self._events += list(events)
        self._emit(settled_ns)
        self._settled = max(self._settled, int(settled_ns))

    def close(self, events: Sequence[tuple[float, float, str]]) -> None:
        """Write what is left; ``events``: all events of the recording (those not
        settled yet are taken from it)."""
        self._events += [e for e in events if _end_ns(e) > self._settled]
        self._emit(None)
        t_end = self._t_end or self._t0
        resx, resy = pixels_per_degree(self.screen, self.dist)
        self.fh.write(f"END\t{t_end} \tSAMPLES\tEVENTS\tRES\t{resx:.2f}\t{resy:.2f}\n")

    # ---------------------------------------------------------------- output
    def _header(self) -> None:
        from .. import __version__
        meta, screen, dist = self.meta, self.screen, self.dist
        rate = meta.params.sampling.rate_hz
        t = self._buf["t_ns"]
        self._t0 = t0 = _ms(t[0] / 1e6) if t.size else "0.000"
        w1, h1 = screen.width_px - 1, screen.height_px - 1
        geom = (f"{screen.width_px} x {screen.height_px} px, {screen.width_m:.3f} x "
                f"{screen.height_m:.3f} m, distance {dist:.3f} m")
        head = [
            f"** CONVERTED FROM eyeviewer {__version__} synthetic recording (no EDF file)",
            "** TYPE: EDF_FILE BINARY EVENT SAMPLE TAGGED",
            f"** RECORDED BY eyeviewer {__version__} (synthetic data, EyeLink-style ASC)",
            f"** SCREEN: {geom}",
            "** MAPPING: x_px = W/2 + D tan(x_deg) W_px/W_m, y_px = H/2 - D tan(y_deg) H_px/H_m",
            "**",
            "",
            f"MSG\t{t0} DISPLAY_COORDS 0 0 {w1} {h1}",
            f"MSG\t{t0} RECCFG CR {int(round(rate))} 0 0 R",
            f"MSG\t{t0} GAZE_COORDS 0.00 0.00 {w1:.2f} {h1:.2f}",
            f"MSG\t{t0} EYEVIEWER_SCREEN {screen.width_px} {screen.height_px} "
            f"{screen.width_m:.4f} {screen.height_m:.4f} {dist:.4f}",
            f"MSG\t{t0} EYEVIEWER_SEED {meta.seed}",
            f"MSG\t{t0} EYEVIEWER_SOURCE {meta.source}",
            f"MSG\t{t0} EYEVIEWER_UNITS gaze px (see SCREEN), pupil diameter mm, time ms",
            f"START\t{t0} \tRIGHT\tSAMPLES\tEVENTS",
            "PRESCALER\t1",
            "VPRESCALER\t1",
            "PUPIL\tDIAMETER",
            f"EVENTS\tGAZE\tRIGHT\tRATE\t{rate:.2f}\tTRACKING\tCR\tFILTER\t0",
            f"SAMPLES\tGAZE\tRIGHT\tRATE\t{rate:.2f}\tTRACKING\tCR\tFILTER\t0",
        ]
        self.fh.write("\n".join(head) + "\n")
        self._started = True

    def _event_lines(self, ev: tuple[float, float, str], cut: int
                     ) -> tuple[int, int, str, str] | None:
        """(first, last sample index in the buffer, start line, end line) of ``ev``."""
        onset, dur, kind = ev
        if kind not in _START:
            # EyeLink's parser has no PSO event: its samples lie between ESACC and
            # SFIX, as in a real ASC file; the BIDS and CSV exports label them.
            return None
        b = self._buf
        t_ns = b["t_ns"][:cut]
        a_ns, b_ns = int(round(onset * NS)), int(round((onset + dur) * NS))
        i = int(np.searchsorted(t_ns, a_ns, side="left"))
        j = int(np.searchsorted(t_ns, b_ns, side="left")) - 1   # samples in [onset, end)
        if j < i:
            return None
        t_i, t_j = t_ns[i] / 1e6, t_ns[j] / 1e6
        s, e = _ms(t_i), _ms(t_j)
        d = f"{t_j - t_i + self.period_ms:.3f}"
        xp, yp, pupil, xc, yc = b["xp"], b["yp"], b["pupil"], b["xc"], b["yc"]
        start = f"{_START[kind]} R   {s}"
        if kind == "fixation":
            sel = slice(i, j + 1)
            with np.errstate(invalid="ignore"):
                mx = np.nanmean(xp[sel]) if np.isfinite(xp[sel]).any() else np.nan
                my = np.nanmean(yp[sel]) if np.isfinite(yp[sel]).any() else np.nan
                mp = np.nanmean(pupil[sel]) if np.isfinite(pupil[sel]).any() else np.nan
            end = (f"EFIX R   {s}\t{e}\t{d}\t{_fmt(mx, 1)}\t{_fmt(my, 1)}\t"
                   f"{_fmt(mp, 3, '0')}")
        elif kind == "saccade":
            amp = float(amplitude_deg(xc[i], yc[i], xc[j], yc[j]))
            if j > i:
                seg = slice(i, j + 1)
                v = np.hypot(np.diff(xc[seg]), np.diff(yc[seg])) / (np.diff(t_ns[seg]) / NS)
                pv = float(v.max())
            else:
                pv = 0.0
            end = (f"ESACC R  {s}\t{e}\t{d}\t{_fmt(xp[i], 1)}\t{_fmt(yp[i], 1)}\t"
                   f"{_fmt(xp[j], 1)}\t{_fmt(yp[j], 1)}\t{amp:.2f}\t{pv:.0f}")
        else:
            end = f"EBLINK R {s}\t{e}\t{d}"
        return i, j, start, end

    def _emit(self, until_ns: int | None) -> None:
        if not self._started:
            if until_ns is not None and not self._buf["t_ns"].size:
                return
            self._header()
        b = self._buf
        cut = (b["t_ns"].size if until_ns is None
               else int(np.searchsorted(b["t_ns"], until_ns, side="left")))
        if until_ns is not None and cut == 0:
            return
        events, self._events = self._events, []
        inserts: list[tuple[int, int, int, str]] = []   # (row, 0 after / 1 before, seq, line)
        for k, ev in enumerate(events):
            found = self._event_lines(ev, cut)
            if found is None:
                continue
            i, j, start, end = found
            inserts.append((i, 1, k, start))
            inserts.append((j + 1, 0, k, end))
        text = format_rows([Fixed(b["t_ns"][:cut] / 1e6, 3), Fixed(b["xp"][:cut], 1, b"."),
                            Fixed(b["yp"][:cut], 1, b"."), Fixed(b["pupil"][:cut], 3, b"0.0"),
                            b"..."], b"\t").decode("ascii") if cut else ""
        if inserts:
            starts = row_lengths(text.encode("ascii")) if cut else np.zeros(1, np.int64)
            prev = 0
            parts = []
            for row, _, _, line in sorted(inserts):
                pos = int(starts[row])
                parts.append(text[prev:pos])
                parts.append(line + "\n")
                prev = pos
            parts.append(text[prev:])
            text = "".join(parts)
        self.fh.write(text)
        if cut:
            self._t_end = _ms(b["t_ns"][cut - 1] / 1e6)
        self._buf = {k: v[cut:] for k, v in b.items()}


def write_asc(rec: Recording, out: Path, subject: str = "01",
              screen: Screen = DEFAULT_SCREEN, stem: str | None = None) -> list[Path]:
    """Write ``rec`` as an EyeLink-style ASC file into folder ``out`` (atomically).

    The file is ``sub-<subject>_task-<source>_recording-eye1.asc`` (or
    ``<stem>.asc``); returns ``[path]``.
    """
    out = Path(out)
    path = out / gaze_names("asc", stem if stem is not None else bids_stem(subject, rec.source))[0]
    with atomic_file(path) as tmp:
        with open(tmp, "w", encoding="ascii", newline="\n") as fh:
            w = AscWriter(fh, rec, screen)
            w.add(rec.samples)
            w.close(rec.events)
    return [path]


__all__ = ["Screen", "DEFAULT_SCREEN", "deg_to_pixels", "pixels_per_degree", "AscWriter",
           "write_asc"]
