"""Conversions between gaze angles, look-plane metres and screen pixels.

Convention (used everywhere in eyeviewer): gaze ``(x_deg, y_deg)`` is in degrees
of visual angle from the primary position; ``+x`` means the look point is to the
viewer's right in the rendered image, ``+y`` means up.  The look plane is
perpendicular to the primary direction at ``distance_m``; a gaze angle maps to
the plane point ``(D tan x, D tan y)`` (the tangent-plane convention of eye
trackers' "degrees of visual angle" along each axis).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray


def deg_to_plane(x_deg: ArrayLike, y_deg: ArrayLike, distance_m: float
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Gaze angles (deg) -> look-plane coordinates (m)."""
    return (distance_m * np.tan(np.radians(x_deg)),
            distance_m * np.tan(np.radians(y_deg)))


def plane_to_deg(x_m: ArrayLike, y_m: ArrayLike, distance_m: float
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Look-plane coordinates (m) -> gaze angles (deg)."""
    return (np.degrees(np.arctan2(x_m, distance_m)),
            np.degrees(np.arctan2(y_m, distance_m)))


def direction(x_deg: ArrayLike, y_deg: ArrayLike) -> NDArray[np.float64]:
    """Unit gaze direction(s) ``(..., 3)``: x right, y up, z toward the look plane."""
    tx = np.tan(np.radians(np.asarray(x_deg, dtype=np.float64)))
    ty = np.tan(np.radians(np.asarray(y_deg, dtype=np.float64)))
    v = np.stack(np.broadcast_arrays(tx, ty, np.ones_like(tx)), axis=-1)
    norm: NDArray[np.float64] = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / norm


def amplitude_deg(x0: ArrayLike, y0: ArrayLike, x1: ArrayLike, y1: ArrayLike
                  ) -> NDArray[np.float64]:
    """Great-circle angle (deg) between two gaze directions (the saccade amplitude)."""
    a = direction(x0, y0)
    b = direction(x1, y1)
    cross: NDArray[np.float64] = np.linalg.norm(np.cross(a, b), axis=-1)
    dot: NDArray[np.float64] = np.sum(a * b, axis=-1)
    return np.degrees(np.arctan2(cross, dot))


def amplitude_deg_scalar(x0: float, y0: float, x1: float, y1: float) -> float:
    """:func:`amplitude_deg` for plain floats (fast path for event generation)."""
    ax, ay = math.tan(math.radians(x0)), math.tan(math.radians(y0))
    bx, by = math.tan(math.radians(x1)), math.tan(math.radians(y1))
    na = math.sqrt(ax * ax + ay * ay + 1.0)
    nb = math.sqrt(bx * bx + by * by + 1.0)
    cx, cy, cz = ay - by, bx - ax, ax * by - ay * bx
    cross = math.sqrt(cx * cx + cy * cy + cz * cz)
    dot = ax * bx + ay * by + 1.0
    return math.degrees(math.atan2(cross / (na * nb), dot / (na * nb)))


def deg_to_pixels(x_deg: ArrayLike, y_deg: ArrayLike, *, screen_px: tuple[int, int],
                  screen_m: tuple[float, float], distance_m: float
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Gaze angles (deg, y up) -> screen pixels (origin top-left, y down); the
    inverse of :func:`pixels_to_deg`."""
    w_px, h_px = screen_px
    w_m, h_m = screen_m
    xm, ym = deg_to_plane(x_deg, y_deg, distance_m)
    return w_px / 2.0 + xm * (w_px / w_m), h_px / 2.0 - ym * (h_px / h_m)


def pixels_to_deg(x_px: ArrayLike, y_px: ArrayLike, *, screen_px: tuple[int, int],
                  screen_m: tuple[float, float], distance_m: float
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Screen pixels (origin top-left, y down) -> gaze angles (deg, y up).

    The screen centre is the primary position; ``screen_px`` is (width, height)
    in pixels and ``screen_m`` the physical (width, height) in metres.
    """
    w_px, h_px = screen_px
    w_m, h_m = screen_m
    xm = (np.asarray(x_px, float) - w_px / 2.0) * (w_m / w_px)
    ym = (h_px / 2.0 - np.asarray(y_px, float)) * (h_m / h_px)
    return plane_to_deg(xm, ym, distance_m)
