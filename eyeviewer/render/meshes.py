"""Meshes (trimesh), in millimetres, in the head frame of :mod:`eyeviewer.render.rig`.

* the eyeball: a sclera sphere with a corneal bulge, revolved about the eye's
  optical axis (eye-local ``+z``), with a ring exactly at the limbus;
* the skin: one height field ``z(x, y)`` over the face: a face surface with an
  orbital socket per eye, smoothly joined (smooth maximum) to a lid shell
  around each eyeball.  The palpebral fissure (the lid opening) is cut out in
  the skin shader, so that the lids can close and follow gaze without
  re-meshing; the shell encloses the cornea in every eye rotation, so a
  closed lid hides the whole eye.

The GLSL constants in ``shaders/common.glsl`` mirror the ones here.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import trimesh
from numpy.typing import NDArray

#: eyeball radius (mm)
R_EYE = 12.0
#: anterior corneal radius of curvature (mm)
R_CORNEA = 7.8
#: limbus (cornea-sclera border) radius (mm)
R_LIMBUS = 5.8
#: z of the limbus plane and of the corneal sphere centre (eye-local, mm)
Z_LIMBUS = math.sqrt(R_EYE ** 2 - R_LIMBUS ** 2)
Z_CORNEA = Z_LIMBUS - math.sqrt(R_CORNEA ** 2 - R_LIMBUS ** 2)
#: corneal apex (mm): the farthest point of the eye from its centre
Z_APEX = Z_CORNEA + R_CORNEA
#: radius of the lid shell around each eye centre (mm); > Z_APEX
R_LID = 13.35


def _globe_profile(cornea_steps: int, sclera_steps: int, back_deg: float
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The globe's profile ``(r, z)`` (eye-local mm) from the apex: the corneal arc
    to the limbus in ``cornea_steps`` steps, then the scleral arc from the limbus
    out to ``back_deg`` from the axis in ``sclera_steps`` (the limbus once)."""
    a_l = math.asin(R_LIMBUS / R_CORNEA)
    b_l = math.asin(R_LIMBUS / R_EYE)
    a = np.linspace(0.0, a_l, cornea_steps + 1)
    b = np.linspace(b_l, math.radians(back_deg), sclera_steps + 1)[1:]
    return (np.concatenate([R_CORNEA * np.sin(a), R_EYE * np.sin(b)]),
            np.concatenate([Z_CORNEA + R_CORNEA * np.cos(a), R_EYE * np.cos(b)]))


def eyeball_surface_points(step_deg: float = 0.5, back_deg: float = 110.0
                           ) -> NDArray[np.float64]:
    """Points on the front of the globe (eye-local mm, ``+z`` optical axis): the
    corneal cap inside the limbus and the scleral sphere out to ``back_deg`` from
    the axis, about ``step_deg`` apart along the profile and around the axis."""
    a_l = math.degrees(math.asin(R_LIMBUS / R_CORNEA))
    b_l = math.degrees(math.asin(R_LIMBUS / R_EYE))
    r, z = _globe_profile(max(1, int(a_l / step_deg)),
                          max(1, int((back_deg - b_l) / step_deg)), back_deg)
    t = np.linspace(0.0, 2 * math.pi, int(360 / step_deg), endpoint=False)
    return np.column_stack([np.outer(r, np.cos(t)).ravel(), np.outer(r, np.sin(t)).ravel(),
                            np.repeat(z, len(t))])


@functools.lru_cache(maxsize=2)
def eyeball_mesh(sections: int = 12, cornea_rings: int = 2, sclera_rings: int = 4,
                 back_deg: float = 110.0) -> trimesh.Trimesh:
    """A coarse convex mesh that encloses the front of the eyeball (eye-local mm,
    ``+z`` optical axis; the scleral sphere with the corneal bulge, up to
    ``back_deg`` from the axis: the rest is never seen).

    The eye shader finds the exact surface along each pixel's view ray (the
    scleral and corneal spheres), so this mesh only has to cover the globe on
    screen: coarse on purpose, as software GL shades the pixels along every
    triangle edge twice.  Its vertices lie on the surface, pushed out radially
    just enough that every point of the surface is inside (checked on a dense
    sample of it).
    """
    r, z = _globe_profile(cornea_rings, sclera_rings, back_deg)
    r[0] = 0.0
    profile = np.column_stack([r, z])[::-1]          # from the back rim to the apex
    hull = trimesh.convex.convex_hull(trimesh.creation.revolve(profile, sections=sections).vertices)
    # scaled by k about the centre, a face plane n.x = d moves to n.x = k d: the
    # smallest k that leaves every surface sample inside every plane, with a
    # margin for the surface between the samples (0.21 mm apart at most: it rises
    # less than 0.001 mm above their planes)
    n = hull.face_normals
    d = np.einsum("ij,ij->i", n, hull.vertices[hull.faces[:, 0]])
    reach = (eyeball_surface_points(1.0, back_deg) @ n.T).max(axis=0)
    hull.apply_scale(float(((reach + 0.002) / d).max()))
    return hull


def _smax(a: NDArray[np.float64], b: NDArray[np.float64], k: float) -> NDArray[np.float64]:
    h = np.clip(0.5 + 0.5 * (a - b) / k, 0.0, 1.0)
    return b + (a - b) * h + k * h * (1.0 - h)


def skin_height(x: NDArray[np.float64], y: NDArray[np.float64],
                centres_x: tuple[float, ...]) -> NDArray[np.float64]:
    """Skin height ``z`` (mm, toward the viewer) at head-frame ``(x, y)`` (mm)."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    binocular = len(centres_x) == 2
    # face surface without sockets: head curvature, brow ridge, nose bridge, cheeks
    face = (15.0 - 0.0036 * x ** 2 - 0.0025 * y ** 2
            + 2.2 * np.exp(-((y - 17.0) / 6.5) ** 2) * np.exp(-(x / 60.0) ** 2)
            - 1.2 * np.exp(-((y + 20.0) / 8.0) ** 2))
    if binocular:
        bridge = 4.5 * np.exp(-(x / (9.0 + 0.12 * np.clip(-y, 0, None))) ** 2)
        face = face + bridge * (1.0 / (1.0 + np.exp((y - 18.0) / 4.0)))
    z = face
    for cx in centres_x:
        s = (x - cx) * (1.0 if cx >= 0 else -1.0) if binocular else (x - cx)
        a = np.where(s > 0, 12.5, 24.0 if binocular else 16.0)
        z = z - 10.0 * np.exp(-((s / a) ** 2 + ((y + 0.3) / 8.5) ** 2))
    for cx in centres_x:
        # the lid shell: a sphere over the eyeball (d < R_EYE), continued beyond it
        # along its tangent cone so that its slope stays finite (no crease aliasing)
        d = np.sqrt((x - cx) ** 2 + y ** 2)
        z0 = math.sqrt(R_LID ** 2 - R_EYE ** 2)
        shell = np.where(d < R_EYE, np.sqrt(np.clip(R_LID ** 2 - d ** 2, 0, None)),
                         z0 - (R_EYE / z0) * (d - R_EYE))
        z = _smax(shell, z, 4.0)
    return z


#: key and fill light directions (toward the light), head frame
KEY_DIR = np.array([-0.45, 0.55, 0.70]) / np.linalg.norm([-0.45, 0.55, 0.70])
FILL_DIR = np.array([0.6, -0.1, 0.8]) / np.linalg.norm([0.6, -0.1, 0.8])
CAMERA_MM = 600.0
#: skin is "near" an eye (lid shading needed) within this distance of its centre (mm)
NEAR_EYE_MM = 15.0

#: eyelid fissure constants of ``shaders/lids.glsl`` (deg and mm; a test checks them):
#: the fissure spans lateral offsets ``s`` in [-W_MED, W_LAT]; open and without
#: follow the upper margin peaks at U_TOP and the lower one dips to L_BOT
LID_W_MED, LID_W_LAT, LID_U_TOP, LID_L_BOT, LID_C_MID = 10.8, 11.6, 20.5, -21.5, -11.0


def lid_coordinates(points: NDArray[np.float64], eyes: int = 2
                    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """``(s, phi, eye)`` of head-frame points ``(N, 3)`` (mm) as ``lids.glsl`` computes
    them: lateral offset from the socket's eye (mm, + away from the nose), lid
    angle ``atan(d.y, d.z)`` (deg, + up) and the index of the socket's eye."""
    from .rig import eye_centres_m
    centres = eye_centres_m(eyes) * 1000.0
    p = np.asarray(points, np.float64)
    eye = ((p[:, 0] > 0.0) & (eyes == 2)).astype(np.int64)
    d = p - centres[eye]
    side = np.where((eyes == 1) | (centres[eye, 0] >= 0.0), 1.0, -1.0)
    phi = np.degrees(np.arctan2(d[:, 1], np.maximum(d[:, 2], 1e-3)))
    return d[:, 0] * side, phi, eye


def lid_margins_deg(s: NDArray[np.float64], openness: float, follow_deg: float
                    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Upper and lower lid margins (deg) at lateral offsets ``s`` (mm): the
    formula of ``lid_margins`` in ``shaders/lids.glsl``, in float64 (the shader
    is the reference; this copy only decides, with slack, which triangles a
    frame must draw, and a render test compares the result with drawing all)."""
    s = np.asarray(s, np.float64)
    u = np.where(s > 0.0, s / LID_W_LAT, s / LID_W_MED)
    w = np.maximum(1.0 - u * u, 0.0)
    canth = -3.0 + 5.5 * (0.5 + 0.5 * u)
    uu = u + 0.14 * w
    ul = u - 0.10 * w
    follow = follow_deg * np.sqrt(w)
    U = canth + (LID_U_TOP - canth) * np.sqrt(np.maximum(1.0 - uu * uu, 0.0)) + follow
    L = canth + (LID_L_BOT - canth) * np.maximum(1.0 - ul * ul, 0.0) ** 0.75 + 0.4 * follow
    C = canth + (LID_C_MID - canth) * w ** 0.75 + 0.4 * follow
    o = min(max(float(openness), 0.0), 1.0)
    up = C + (U - C) * o
    lo = (C + 0.8) + (L - C - 0.8) * o
    out = np.abs(u) >= 1.0
    return np.where(out, -90.0, up), np.where(out, 90.0, lo)


def _eyebrows(X: NDArray[np.float64], Y: NDArray[np.float64], centres_x: tuple[float, ...],
              albedo: NDArray[np.float64], rng: np.random.Generator) -> NDArray[np.float64]:
    """Darken the albedo where the eyebrows grow (soft, with uneven density)."""
    hair = np.array([0.10, 0.065, 0.045])
    dens = np.zeros_like(X)
    for _ in range(14):
        k = rng.uniform(0.35, 1.3)
        a = rng.uniform(-0.5, 0.5)
        dens += np.cos(k * (X * np.cos(a) + Y * np.sin(a)) + rng.uniform(0, 2 * np.pi))
    dens = 0.9 + 0.12 * dens / (dens.std() + 1e-12)
    for cx in centres_x:
        sgn = 1.0 if (cx >= 0 or len(centres_x) == 1) else -1.0
        s = (X - cx) * sgn
        t = np.clip((s + 15.0) / 38.0, 0.0, 1.0)               # 0 medial head .. 1 lateral tail
        yc = 17.5 + 4.5 * np.sin(np.pi * np.clip(t * 1.2, 0, 1)) - 2.0 * t ** 2
        half = 4.6 * (1.0 - 0.55 * t)
        across = np.clip(1.0 - np.abs(Y - yc) / half, 0.0, 1.0)
        along = np.clip((s + 15.0) / 4.0, 0, 1) * np.clip((23.0 - s) / 5.0, 0, 1)
        m = np.clip(across * 1.8, 0, 1) ** 1.2 * along * (0.8 - 0.25 * t)
        m = np.clip(m * dens, 0, 1)[..., None]
        albedo = albedo * (1 - m) + hair * m
    return albedo


def _bake_skin(X: NDArray[np.float64], Y: NDArray[np.float64], Z: NDArray[np.float64],
               N: NDArray[np.float64], ao: NDArray[np.float64], centres_x: tuple[float, ...],
               rng: np.random.Generator) -> NDArray[np.float64]:
    """Lit linear-RGB skin colour per vertex (the skin and its lights never move)."""
    # soft mottling: a few random plane waves (resolution-free, smooth)
    blot = np.zeros_like(X)
    for _ in range(24):
        k = rng.uniform(0.15, 1.1)
        a = rng.uniform(0, 2 * np.pi)
        blot += np.cos(k * (X * np.cos(a) + Y * np.sin(a)) + rng.uniform(0, 2 * np.pi))
    blot /= blot.std() + 1e-12
    albedo = np.array([0.74, 0.45, 0.34]) * (1.0 + 0.045 * blot)[..., None]
    d = np.min([np.hypot(X - cx, Y) for cx in centres_x], axis=0)
    socket = np.exp(-(d / 17.0) ** 2)
    albedo = (albedo * (1 - 0.4 * socket[..., None])
              + 0.4 * socket[..., None] * np.array([0.58, 0.32, 0.27]))
    albedo = _eyebrows(X, Y, centres_x, albedo, rng)
    ndl = N @ KEY_DIR
    wrap = np.clip((ndl + 0.45) / 1.45, 0, None)
    sss = np.array([1.0, 0.55, 0.45])
    t = np.clip(ndl / 0.5, 0, 1)[..., None]
    diff = wrap[..., None] * (sss * (1 - t) + t) * 0.95
    diff = diff + 0.35 * np.clip(N @ FILL_DIR, 0, None)[..., None] * np.array([0.85, 0.9, 1.0])
    V = np.stack([-X, -Y, CAMERA_MM - Z], axis=-1)
    V /= np.linalg.norm(V, axis=-1, keepdims=True)
    H = V + KEY_DIR
    H /= np.linalg.norm(H, axis=-1, keepdims=True)
    spec = np.clip(np.sum(N * H, axis=-1), 0, None) ** 10 * 0.07   # broad: vertices sample it
    return (albedo * (0.22 + diff) + spec[..., None]) * ao[..., None]


def _grid_points(x0: float, x1: float, y0: float, y1: float, step: float) -> NDArray[np.float64]:
    xs = np.arange(x0, x1 + 1e-9, step)
    ys = np.arange(y0, y1 + 1e-9, step)
    return np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)


def skin_points(eyes: int = 2) -> NDArray[np.float64]:
    """Mesh vertices ``(N, 2)`` (x, y mm): 1.4 mm near the eyes, 2.5 mm around, 5 mm far."""
    from .rig import eye_centres_m
    centres = [(float(c[0]) * 1000.0, 0.0) for c in eye_centres_m(eyes)]
    half_x = 115.0 if eyes == 2 else 80.0
    far = _grid_points(-half_x, half_x, -80.0, 80.0, 5.0)
    mid = np.concatenate([_grid_points(cx - 32, cx + 32, -32, 32, 2.5) for cx, _ in centres])
    fine = np.concatenate([_grid_points(cx - 20, cx + 20, -20, 20, 1.4) + [0.35, 0.2]
                           for cx, _ in centres])

    def dist(p: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.min([np.hypot(p[:, 0] - cx, p[:, 1] - cy) for cx, cy in centres], axis=0)
    pts = [far[dist(far) > 32.0], mid[(dist(mid) > 20.0) & (dist(mid) <= 31.0)],
           fine[dist(fine) <= 19.5]]
    for cx, _ in centres:               # the eyebrows (s: lateral offset)
        sgn = 1.0 if (cx >= 0 or eyes == 1) else -1.0
        brow = _grid_points(-18.0, 27.0, 12.0, 31.0, 1.6)
        brow[:, 0] = cx + sgn * brow[:, 0]
        pts.append(brow[dist(brow) > 20.0])
    if eyes == 2:                       # the nose bridge between the eyes
        bridge = _grid_points(-9.0, 9.0, -40.0, 40.0, 2.0)
        pts.append(bridge[dist(bridge) > 21.0])
    return np.unique(np.round(np.concatenate(pts), 4), axis=0)


@functools.lru_cache(maxsize=4)
def skin_arrays(eyes: int = 2) -> tuple[NDArray[np.float32], NDArray[np.int32], NDArray[np.int32]]:
    """Skin vertices ``(N, 6)`` float32 (x, y, z mm; lit linear r, g, b) and two
    triangle lists ``(M, 3)`` int32: far from the eyes, and near them (lids).

    Adaptive (Delaunay) triangulation, fine only where the lids are, since
    software GL pays per triangle; normals and a cheap ambient-occlusion term
    (how far a point lies below its surroundings: creases and sockets are
    darker) from the analytic height field; lighting baked (the skin, the
    camera and the lights never move).
    """
    from scipy.spatial import Delaunay
    from .rig import eye_centres_m
    centres_x = tuple(float(c[0]) * 1000.0 for c in eye_centres_m(eyes))
    P = skin_points(eyes)
    X, Y = P[:, 0], P[:, 1]
    Z = skin_height(X, Y, centres_x)
    e = 0.05
    dzdx = (skin_height(X + e, Y, centres_x) - skin_height(X - e, Y, centres_x)) / (2 * e)
    dzdy = (skin_height(X, Y + e, centres_x) - skin_height(X, Y - e, centres_x)) / (2 * e)
    N = np.stack([-dzdx, -dzdy, np.ones_like(Z)], axis=-1)
    N /= np.linalg.norm(N, axis=-1, keepdims=True)
    around = []
    for rad in (2.5, 5.0):
        for ang in np.linspace(0, 2 * np.pi, 12, endpoint=False):
            around.append(skin_height(X + rad * np.cos(ang), Y + rad * np.sin(ang), centres_x))
    ao = np.clip(1.0 - 0.09 * np.clip(np.mean(around, axis=0) - Z, 0, None), 0.35, 1.0)
    col = _bake_skin(X, Y, Z, N, ao, centres_x, np.random.default_rng(7))
    verts = np.concatenate([P, Z[:, None], col], axis=-1).astype(np.float32)
    tris = Delaunay(P).simplices.astype(np.int32)
    cen = P[tris].mean(axis=1)
    near = np.zeros(len(tris), bool)
    for cx in centres_x:
        near |= np.hypot(cen[:, 0] - cx, cen[:, 1]) < NEAR_EYE_MM
    return verts, np.ascontiguousarray(tris[~near]), np.ascontiguousarray(tris[near])


def split_fissure(verts: NDArray[np.float32], tris: NDArray[np.int32], eyes: int = 2
                  ) -> tuple[NDArray[np.int32], NDArray[np.int32]]:
    """Split ``tris`` into those the lid margins, lash lines and lashes can reach
    (a box around each palpebral fissure; lid follow up to about 16 deg stays
    inside it) and the rest, which needs no lid shading.
    """
    from .rig import eye_centres_m
    cen = verts[tris, :2].mean(axis=1)
    box = np.zeros(len(tris), bool)
    for c in eye_centres_m(eyes):
        cx = float(c[0]) * 1000.0
        box |= (np.abs(cen[:, 0] - cx) < 13.5) & (cen[:, 1] > -10.0) & (cen[:, 1] < 11.0)
    return np.ascontiguousarray(tris[box]), np.ascontiguousarray(tris[~box])


def skin_mesh(eyes: int = 2) -> trimesh.Trimesh:
    """The skin height field as a trimesh (for inspection and export)."""
    v, far, near = skin_arrays(eyes)
    return trimesh.Trimesh(v[:, :3], np.concatenate([far, near]), process=False)
