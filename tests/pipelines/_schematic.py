"""A GL-free stand-in for :class:`eyeviewer.render.OffscreenRenderer` (tests only).

Given to the pipelines as ``renderer_factory``; a module of its own so that the
stimulus workers (spawned processes) can import it by name.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray


class SchematicRenderer:
    """A grey frame with a dark disc where the eye looks (the frame spans 40 deg each
    way), its radius following the pupil and its brightness the lid openness.
    Same interface: ``render(state) -> (H, W, 3) uint8``, ``size``, ``last_changed``
    (None: the whole frame may have changed), ``release``."""

    def __init__(self, size: tuple[int, int], *, eyes: int = 2,
                 plane_distance_m: float = 0.6) -> None:
        self.size = (int(size[0]), int(size[1]))
        self.last_changed = None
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


class FailingRenderer(SchematicRenderer):
    """Fails the moment it is made (a machine without EGL)."""

    def __init__(self, size: tuple[int, int], **kw: Any) -> None:
        raise RuntimeError("eglInitialize failed\nsecond line")
