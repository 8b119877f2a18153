"""Look point sources: where the eyes look next (MODEL.md section 7).

A source yields :class:`LookPoint` s (gaze angles in deg, and optionally a
fixation duration).  It keeps its own position in its sequence; randomness
comes from the generator the simulator passes in (the source's own stream), so
a source never touches global state.  ``next`` returning ``None`` means "no new
target now": the simulator holds the current fixation until one arrives.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

import numpy as np

from ..errors import BadInput
from .distributions import truncated_normal

if TYPE_CHECKING:
    from .params import FreeViewParams


class SourceError(BadInput, ValueError):
    """A look point source cannot be built from what was given."""


@dataclass(frozen=True)
class LookPoint:
    """A look point: gaze angles (deg) and an optional fixation duration (s)."""
    x_deg: float
    y_deg: float
    duration_s: float | None = None


class LookPointSource:
    """Base class.  Subclasses implement :meth:`_first` and :meth:`_next`."""

    name: str = "source"
    interactive: bool = False
    #: the look points are where a person's eyes landed (recorded): the model adds no
    #: targeting error of its own to them
    exact: bool = False

    def reset(self) -> None:
        """Return to the start of the sequence."""

    def first(self, rng: np.random.Generator) -> LookPoint:
        """The look point the eyes start on (a fixation, no saccade)."""
        self.reset()
        return self._first(rng)

    def next(self, rng: np.random.Generator) -> LookPoint | None:
        """The next look point, or None to hold the current one."""
        return self._next(rng)

    def _first(self, rng: np.random.Generator) -> LookPoint:
        lp = self._next(rng)
        return lp if lp is not None else LookPoint(0.0, 0.0)

    def _next(self, rng: np.random.Generator) -> LookPoint | None:
        raise NotImplementedError


class InteractiveSource(LookPointSource):
    """A target set at any moment (the viewer's draggable look point)."""

    name = "interactive"
    interactive = True

    def __init__(self, x_deg: float = 0.0, y_deg: float = 0.0) -> None:
        self._start = LookPoint(float(x_deg), float(y_deg))
        self._pending: LookPoint | None = None
        self.target = self._start

    def reset(self) -> None:
        self._pending = None
        self.target = self._start

    def set_target(self, x_deg: float, y_deg: float) -> None:
        """Make ``(x_deg, y_deg)`` the next look point."""
        if not (math.isfinite(x_deg) and math.isfinite(y_deg)):
            raise SourceError(f"target ({x_deg!r}, {y_deg!r}) must be finite degrees")
        self._pending = LookPoint(float(x_deg), float(y_deg))
        self.target = self._pending

    @property
    def pending(self) -> bool:
        return self._pending is not None

    def _first(self, rng: np.random.Generator) -> LookPoint:
        return self._start

    def _next(self, rng: np.random.Generator) -> LookPoint | None:
        lp, self._pending = self._pending, None
        return lp


class SequenceSource(LookPointSource):
    """A fixed list of look points, in order; holds the last, or loops."""

    name = "sequence"

    def __init__(self, points: Sequence[LookPoint], loop: bool = False) -> None:
        if not points:
            raise SourceError("a look point sequence needs at least one point")
        self.points = list(points)
        self.loop = loop
        self._i = 0

    def reset(self) -> None:
        self._i = 0

    def _next(self, rng: np.random.Generator) -> LookPoint | None:
        if self._i >= len(self.points):
            if not self.loop:
                return None
            self._i = 0
        lp = self.points[self._i]
        self._i += 1
        return lp


class CalibrationSource(SequenceSource):
    """An n x n calibration grid (default 9 points), centre first, looping.

    Fixation durations come from the fixation model (the points carry none).
    """

    name = "calibration"

    def __init__(self, n: int = 3, extent_deg: tuple[float, float] = (12.0, 8.0),
                 loop: bool = True) -> None:
        if n < 2:
            raise SourceError(f"calibration grid n = {n} must be at least 2")
        xs = np.linspace(-extent_deg[0], extent_deg[0], n)
        ys = np.linspace(extent_deg[1], -extent_deg[1], n)
        pts = [LookPoint(float(x), float(y)) for y in ys for x in xs]
        centre = min(pts, key=lambda p: p.x_deg ** 2 + p.y_deg ** 2)
        if centre.x_deg == 0 and centre.y_deg == 0:
            pts.remove(centre)
        super().__init__([LookPoint(0.0, 0.0)] + pts, loop=loop)


class _FromCentre(LookPointSource):
    """A source that starts at the centre and draws each point relative to the last."""

    _last = (0.0, 0.0)

    def reset(self) -> None:
        self._last = (0.0, 0.0)

    def _first(self, rng: np.random.Generator) -> LookPoint:
        return LookPoint(0.0, 0.0)


class RandomSource(_FromCentre):
    """Uniformly random look points in a rectangle: a plain stochastic scene."""

    name = "random"

    def __init__(self, extent_deg: tuple[float, float] = (15.0, 10.0),
                 min_amplitude_deg: float = 1.0) -> None:
        self.extent_deg = (float(extent_deg[0]), float(extent_deg[1]))
        self.min_amplitude_deg = float(min_amplitude_deg)
        self.reset()

    def _next(self, rng: np.random.Generator) -> LookPoint:
        ex, ey = self.extent_deg
        for _ in range(100):
            x = float(rng.uniform(-ex, ex))
            y = float(rng.uniform(-ey, ey))
            if math.hypot(x - self._last[0], y - self._last[1]) >= self.min_amplitude_deg:
                break
        self._last = (x, y)
        return LookPoint(x, y)


class FreeViewSource(_FromCentre):
    """Free viewing: each look point one saccade away, of gamma-distributed amplitude.

    Amplitudes follow a gamma law with the given median and shape (right-skewed,
    as in free viewing; e.g. Bahill et al. 1975, Tatler et al. 2008); directions
    are horizontal-biased: the angle about left or right (chosen evenly) is von
    Mises with concentration ``horizontal_bias``.  A point that would leave the
    screen (``extent_x_deg``, ``extent_y_deg`` half sizes) is drawn again; after
    50 tries the saccade heads for the screen's centre.
    """

    name = "freeview"

    def __init__(self, params: "FreeViewParams | None" = None) -> None:
        from .params import FreeViewParams
        self.p = params or FreeViewParams()
        self.reset()

    def _next(self, rng: np.random.Generator) -> LookPoint:
        p = self.p
        k = p.amplitude_shape
        from scipy.special import gammaincinv
        scale = p.amplitude_median_deg / float(gammaincinv(k, 0.5))
        x0, y0 = self._last
        x = y = 0.0
        for _ in range(50):
            amp = rng.gamma(k, scale)
            ang = rng.vonmises(0.0, p.horizontal_bias) if p.horizontal_bias > 0 else \
                rng.uniform(-math.pi, math.pi)
            if rng.random() < 0.5:
                ang += math.pi
            x, y = x0 + amp * math.cos(ang), y0 + amp * math.sin(ang)
            if abs(x) <= p.extent_x_deg and abs(y) <= p.extent_y_deg:
                break
        else:
            d = math.hypot(x0, y0)
            f = min(amp / d, 1.0) if d > 0 else 0.0
            x, y = x0 * (1 - f), y0 * (1 - f)
        self._last = (float(x), float(y))
        return LookPoint(float(x), float(y))


class ReadingSource(LookPointSource):
    """Reading a page of text (after Campbell and Maglio 2001; Rayner 1998).

    Lines of words of random length; fixations land slightly left of a word's
    centre (the preferred viewing location); forward saccades move to the next
    word (short words are often skipped, so saccades average about 7-9
    characters); occasional regressions go back one or two words; at the end of
    a line a return sweep goes to the first word of the next line, and after the
    last line the page starts over.  Fixation durations are N(225, 75) ms
    truncated to [80, 800] ms, typical of reading.
    """

    name = "reading"

    def __init__(self, chars_per_line: int = 60, lines: int = 10, char_deg: float = 0.3,
                 line_spacing_deg: float = 1.2, regression_p: float = 0.1,
                 skip_short_p: float = 0.5, seed_text: int = 7) -> None:
        self.char_deg = float(char_deg)
        self.regression_p = float(regression_p)
        self.skip_short_p = float(skip_short_p)
        text_rng = np.random.default_rng(seed_text)  # the page itself is fixed
        self.page: list[list[tuple[float, int]]] = []  # per line: (x of word start, length)
        width = chars_per_line * char_deg
        top = (lines - 1) * line_spacing_deg / 2.0
        self.line_y = [top - i * line_spacing_deg for i in range(lines)]
        for _ in range(lines):
            words, col = [], 0
            while True:
                n = int(np.clip(text_rng.geometric(0.2), 1, 12))
                if col + n > chars_per_line:
                    break
                words.append((-width / 2.0 + col * char_deg, n))
                col += n + 1
            self.page.append(words)
        self._line = 0
        self._word = 0

    def reset(self) -> None:
        self._line = 0
        self._word = 0

    def _point(self, rng: np.random.Generator) -> LookPoint:
        x0, n = self.page[self._line][self._word]
        # preferred viewing location: a little left of the word centre
        x = x0 + self.char_deg * (0.4 * n + rng.normal(0.0, 0.5))
        dur = truncated_normal(rng, 0.225, 0.075, 0.08, 0.8)
        return LookPoint(float(x), float(self.line_y[self._line]), dur)

    def _first(self, rng: np.random.Generator) -> LookPoint:
        return self._point(rng)

    def _next(self, rng: np.random.Generator) -> LookPoint:
        words = self.page[self._line]
        if self._word > 0 and rng.random() < self.regression_p:
            self._word = max(0, self._word - int(rng.integers(1, 3)))
        else:
            step = 1
            nxt = self._word + 1
            if nxt < len(words) - 1 and words[nxt][1] <= 3 and rng.random() < self.skip_short_p:
                step = 2
            self._word += step
            if self._word >= len(words):  # return sweep
                self._word = 0
                self._line = (self._line + 1) % len(self.page)
        return self._point(rng)


class ScriptSource(SequenceSource):
    """Scripted targets (a script file's rows, :func:`eyeviewer.io.scripts.read_script`),
    in the order given.

    After the last target the eyes hold it (or start over with ``loop``).
    """

    name = "script"
