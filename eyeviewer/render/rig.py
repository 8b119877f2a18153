"""The eye rig: gaze in degrees -> one rotation quaternion per eye.

Head frame (metres): ``x`` to the viewer's right in the image, ``y`` up, ``z``
out of the face toward the viewer and the look plane (the eyes' primary
direction).  The eye centres lie at ``z = 0``; the character's right eye is on
the viewer's left (``x < 0``).  A gaze ``(x_deg, y_deg)`` of the cyclopean eye
(midway between the eyes) names the plane point ``(D tan x, D tan y, D)``
(see :mod:`eyeviewer.sim.geometry`); each eye turns to that point (vergence).

Each eye's rotation obeys Listing's law: it is the single rotation from the
primary direction ``(0, 0, 1)`` to the eye's line of sight about an axis in
Listing's plane (the plane ``z = 0``), so there is no torsion about the line
of sight for gaze from primary position.  Quaternions are pyrr's ``(x, y, z, w)``.
"""

from __future__ import annotations

import math

import numpy as np
import pyrr
from numpy.typing import NDArray

from ..sim.geometry import deg_to_plane

#: interpupillary distance (m), adult mean
IPD_M = 0.063
#: primary gaze direction in the head frame
PRIMARY = np.array([0.0, 0.0, 1.0])

# pyrr's argument-converting decorators run inspect on every call (~0.1 ms each,
# four calls a frame); the arguments here are numpy arrays already, so the pyrr
# functions they wrap are called directly
_quat_from_axis = getattr(pyrr.quaternion.create_from_axis_rotation, "__wrapped__",
                          pyrr.quaternion.create_from_axis_rotation)
_matrix_from_quat = getattr(pyrr.matrix33.create_from_quaternion, "__wrapped__",
                            pyrr.matrix33.create_from_quaternion)


def eye_centres_m(eyes: int = 2) -> NDArray[np.float64]:
    """Eye centres ``(eyes, 3)`` in metres; index 0 is the eye on the viewer's left."""
    if eyes == 1:
        return np.zeros((1, 3))
    if eyes == 2:
        return np.array([[-IPD_M / 2, 0.0, 0.0], [IPD_M / 2, 0.0, 0.0]])
    raise ValueError(f"eyes = {eyes!r}; allowed: 1 or 2")


def look_point_m(x_deg: float, y_deg: float, plane_distance_m: float) -> NDArray[np.float64]:
    """The plane point ``(3,)`` (m) named by a cyclopean gaze in degrees
    (the one deg -> plane mapping, :func:`eyeviewer.sim.geometry.deg_to_plane`)."""
    x_m, y_m = deg_to_plane(x_deg, y_deg, plane_distance_m)
    return np.array([float(x_m), float(y_m), plane_distance_m])


def listing_quaternion(direction: NDArray[np.float64]) -> NDArray[np.float64]:
    """Listing's-law rotation taking :data:`PRIMARY` to ``direction`` (pyrr xyzw)."""
    d = np.asarray(direction, float)
    d = d / np.linalg.norm(d)
    axis = np.cross(PRIMARY, d)          # always in Listing's plane (z = 0)
    s = np.linalg.norm(axis)
    angle = math.atan2(s, float(np.dot(PRIMARY, d)))
    if s < 1e-12:
        return np.array(pyrr.quaternion.create(), dtype=float)
    return np.array(_quat_from_axis(axis / s, angle), dtype=float)


def eye_quaternions(x_deg: float, y_deg: float, plane_distance_m: float,
                    eyes: int = 2) -> list[NDArray[np.float64]]:
    """One Listing's-law quaternion per eye, each eye aimed at the look point (vergence)."""
    target = look_point_m(x_deg, y_deg, plane_distance_m)
    return [listing_quaternion(target - c) for c in eye_centres_m(eyes)]


def rotate(q: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotate vector ``v (3,)`` by quaternion ``q`` (xyzw)."""
    return np.asarray(pyrr.quaternion.apply_to_vector(q, np.asarray(v, float)), float)


def quaternion_to_matrix(q: NDArray[np.float64]) -> NDArray[np.float32]:
    """3x3 rotation matrix ``M`` with ``M @ v == rotate(q, v)`` (float32)."""
    return np.asarray(_matrix_from_quat(np.asarray(q, float)), np.float32)


def torsion_deg(q: NDArray[np.float64]) -> float:
    """Torsion of rotation ``q`` about the line of sight, relative to Listing's law (deg).

    Decomposes ``q = twist(about the new line of sight) * listing(primary -> sight)``
    and returns the twist angle; 0 for any Listing's-law rotation.
    """
    sight = rotate(q, PRIMARY)
    lq = listing_quaternion(sight)
    twist = pyrr.quaternion.cross(q, pyrr.quaternion.inverse(lq))
    # twist is a rotation about ``sight``: angle from its vector part along sight
    ang = 2.0 * math.atan2(float(np.dot(twist[:3], sight)), float(twist[3]))
    ang = (ang + math.pi) % (2 * math.pi) - math.pi
    return math.degrees(ang)
