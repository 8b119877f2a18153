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

import numpy as np
from numpy.typing import NDArray

from ..sim import geometry
from ..sim.geometry import amplitude_deg
from ..sim.recording import NS, Recording
from .atomic import atomic_file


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
    return float(d * screen.width_px / screen.width_m), float(d * screen.height_px / screen.height_m)


def _fmt(v: float, dec: int, na: str = ".") -> str:
    return na if not np.isfinite(v) else f"{v:.{dec}f}"


def _sample_lines(t_ms: NDArray[np.float64], x: NDArray[np.float64], y: NDArray[np.float64],
                  pupil: NDArray[np.float64]) -> list[str]:
    def col(v: NDArray[np.float64], dec: int, na: str) -> NDArray[np.str_]:
        out = np.char.mod(f"%.{dec}f", np.nan_to_num(v))
        bad = ~np.isfinite(v)
        if bad.any():
            out[bad] = na
        return out
    rows = np.char.add(np.char.mod("%.3f", t_ms), "\t")
    rows = np.char.add(rows, col(x, 1, "."))
    rows = np.char.add(np.char.add(rows, "\t"), col(y, 1, "."))
    rows = np.char.add(np.char.add(rows, "\t"), col(pupil, 3, "0.0"))
    return np.char.add(rows, "\t...").tolist()


def asc_lines(rec: Recording, screen: Screen = DEFAULT_SCREEN) -> list[str]:
    """The lines of the ASC file of ``rec`` (without newlines)."""
    from .. import __version__
    c = rec.samples.cols
    t_ns = c["t_ns"]
    t_ms = t_ns / 1e6
    dist = rec.params.geometry.plane_distance_m
    rate = rec.params.sampling.rate_hz
    period_ms = 1000.0 / rate
    xp, yp = deg_to_pixels(c["x"], c["y"], screen, dist)
    pupil = c["pupil_tracked"]
    resx, resy = pixels_per_degree(screen, dist)
    w1, h1 = screen.width_px - 1, screen.height_px - 1
    t0 = f"{t_ms[0]:.3f}" if t_ms.size else "0.000"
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
        f"MSG\t{t0} EYEVIEWER_SCREEN {screen.width_px} {screen.height_px} {screen.width_m:.4f} "
        f"{screen.height_m:.4f} {dist:.4f}",
        f"MSG\t{t0} EYEVIEWER_SEED {rec.seed}",
        f"MSG\t{t0} EYEVIEWER_SOURCE {rec.source}",
        f"MSG\t{t0} EYEVIEWER_UNITS gaze px (see SCREEN), pupil diameter mm, time ms",
        f"START\t{t0} \tRIGHT\tSAMPLES\tEVENTS",
        "PRESCALER\t1",
        "VPRESCALER\t1",
        "PUPIL\tDIAMETER",
        f"EVENTS\tGAZE\tRIGHT\tRATE\t{rate:.2f}\tTRACKING\tCR\tFILTER\t0",
        f"SAMPLES\tGAZE\tRIGHT\tRATE\t{rate:.2f}\tTRACKING\tCR\tFILTER\t0",
    ]
    samples = _sample_lines(t_ms, xp, yp, pupil)
    # events -> (index of first sample, index of last sample)
    before: dict[int, list[str]] = {}
    after: dict[int, list[str]] = {}
    xc, yc = c["x_clean"], c["y_clean"]
    for onset, dur, kind in rec.events:
        if kind not in _START:
            # EyeLink's parser has no PSO event: its samples lie between ESACC and
            # SFIX, as in a real ASC file; the BIDS and CSV exports label them.
            continue
        a_ns, b_ns = int(round(onset * NS)), int(round((onset + dur) * NS))
        i = int(np.searchsorted(t_ns, a_ns, side="left"))
        j = int(np.searchsorted(t_ns, b_ns, side="left")) - 1   # samples in [onset, end)
        if j < i:
            continue
        s, e = f"{t_ms[i]:.3f}", f"{t_ms[j]:.3f}"
        d = f"{t_ms[j] - t_ms[i] + period_ms:.3f}"
        before.setdefault(i, []).append(f"{_START[kind]} R   {s}")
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
        after.setdefault(j, []).append(end)
    body: list[str] = []
    for k, line in enumerate(samples):
        if k in before:
            body += before[k]
        body.append(line)
        if k in after:
            body += after[k]
    t_end = f"{t_ms[-1]:.3f}" if t_ms.size else t0
    tail = [f"END\t{t_end} \tSAMPLES\tEVENTS\tRES\t{resx:.2f}\t{resy:.2f}"]
    return head + body + tail


def write_asc(rec: Recording, out: Path, subject: str = "01",
              screen: Screen = DEFAULT_SCREEN) -> list[Path]:
    """Write ``rec`` as an EyeLink-style ASC file into folder ``out`` (atomically).

    The file is ``sub-<subject>_task-<source>_recording-eye1.asc``; returns ``[path]``.
    """
    from .gaze import bids_stem
    out = Path(out)
    path = out / f"{bids_stem(subject, rec.source)}.asc"
    lines = asc_lines(rec, screen)
    with atomic_file(path) as tmp:
        with open(tmp, "w", encoding="ascii", newline="\n") as fh:
            fh.write("\n".join(lines))
            fh.write("\n")
    return [path]


__all__ = ["Screen", "DEFAULT_SCREEN", "deg_to_pixels", "pixels_per_degree", "asc_lines",
           "write_asc"]
