"""Procedural textures, generated once (seeded, deterministic) at start-up.

All generators return ``uint8`` arrays, row 0 first, and are cached so that
several renderers in one process share the work.
"""

from __future__ import annotations

import functools

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

_SEED = 20240611


def _norm(a: NDArray[np.float64]) -> NDArray[np.float64]:
    a = a - a.mean()
    return a / (a.std() + 1e-12)


def _streaks(rng: np.random.Generator, shape: tuple[int, int], sigma: tuple[float, float],
             warp: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """Unit-variance noise smoothed anisotropically (axis 0 radius, axis 1 angle, wraps)."""
    n = rng.standard_normal(shape)
    n = ndimage.gaussian_filter(n, sigma, mode=("nearest", "wrap"))
    if warp is not None:  # shear each row along the angle (fibres that wander)
        rows = np.arange(shape[0])[:, None]
        cols = (np.arange(shape[1])[None, :] + warp) % shape[1]
        n = ndimage.map_coordinates(n, [np.broadcast_to(rows, shape), cols], order=1,
                                    mode="grid-wrap")
    return _norm(n)


@functools.lru_cache(maxsize=4)
def iris_texture(width: int = 1024, height: int = 256) -> NDArray[np.uint8]:
    """Iris albedo in polar layout ``(height, width, 3)`` (sRGB uint8).

    Row ``v`` runs from the pupil margin (row 0) to the limbus (last row);
    column ``u`` is the angle around the pupil (wraps).  Radial fibres
    (stroma), crypts, a wavy collarette, a dark pupillary ruff and a darker
    outer rim; hazel centre fading into a grey-green-blue periphery.
    """
    rng = np.random.default_rng(_SEED)
    H, W = height, width
    v = np.linspace(0.0, 1.0, H)[:, None]
    u = np.linspace(0.0, 1.0, W, endpoint=False)[None, :]

    wander = ndimage.gaussian_filter1d(rng.standard_normal((H, 8)), 6, axis=0, mode="nearest")
    warp = np.cumsum(ndimage.zoom(wander, (1, W / 8), order=1, mode="grid-wrap"), axis=0) * 0.02
    fib_fine = _streaks(rng, (H, W), (14.0, 0.7), warp)
    fib_mid = _streaks(rng, (H, W), (30.0, 2.0), warp * 1.5)
    fib_coarse = _streaks(rng, (H, W), (50.0, 7.0))
    blotch = _streaks(rng, (H, W), (12.0, 12.0))

    # collarette: a wavy ring about a third of the way out
    phase = _streaks(rng, (1, W), (1.0, 10.0))[0]
    coll_v = 0.32 + 0.045 * phase[None, :]
    coll = np.exp(-((v - coll_v) / 0.035) ** 2)
    inner = 1.0 / (1.0 + np.exp((v - coll_v) / 0.03))        # pupillary zone

    # colours (linear-ish 0..1, converted at the end)
    periphery = np.array([0.36, 0.45, 0.47])   # grey-green-blue
    centre = np.array([0.55, 0.36, 0.16])      # hazel / amber
    base = periphery * (1 - inner[..., None]) + centre * inner[..., None]
    tint = 0.06 * blotch[..., None] * np.array([0.8, 0.6, 0.2])

    lum = (1.0 + 0.16 * fib_fine + 0.13 * fib_mid + 0.10 * fib_coarse)[..., None]
    col = base * lum + tint
    col = col + 0.16 * coll[..., None] * np.array([0.9, 0.75, 0.5])

    # crypts: dark, radially elongated pits around the collarette and mid-zone
    crypts = np.zeros((H, W))
    for _ in range(70):          # (separable Gaussians: an outer product, not H x W exps)
        cv = rng.uniform(0.22, 0.8)
        cu = rng.uniform(0, W)
        du = np.minimum(np.abs(np.arange(W) - cu), W - np.abs(np.arange(W) - cu))
        across = np.exp(-(du / rng.uniform(2.0, 6.0)) ** 2)
        along = np.exp(-((v[:, 0] - cv) / rng.uniform(0.02, 0.07)) ** 2)
        crypts += np.outer(along * rng.uniform(0.3, 0.8), across)
    col = col * (1.0 - 0.55 * np.clip(crypts, 0, 1))[..., None]

    # concentric contraction furrows in the periphery
    furrow = np.clip(np.sin(2 * np.pi * (v * 6.5 + 0.03 * fib_coarse)), 0, 1) ** 6 * (v > 0.55)
    col = col * (1.0 - 0.12 * furrow)[..., None]

    # pupillary ruff (dark brown fringe) and the darker outer rim
    ruff = np.exp(-(v / 0.035) ** 2) * (0.8 + 0.2 * fib_fine)
    col = col * (1.0 - 0.75 * ruff)[..., None]
    rim = np.clip((v - 0.8) / 0.2, 0, 1) ** 1.5
    col = col * (1.0 - 0.45 * rim)[..., None]
    col = np.clip(col, 0, 1) * (0.92 + 0.0 * u[..., None])
    return (np.clip(col, 0, 1) ** (1 / 1.15) * 255 + 0.5).astype(np.uint8)


@functools.lru_cache(maxsize=4)
def sclera_texture(width: int = 512, height: int = 256) -> NDArray[np.uint8]:
    """Sclera detail ``(height, width, 4)`` uint8 in polar layout around the gaze axis.

    Row ``v`` is the angle from the limbus (row 0) to 90 deg behind it (last
    row), column the angle around the axis.  RGB: vein colour, A: vein
    strength (thin branching vessels, stronger away from the cornea), plus a
    faint yellow-pink mottling in RGB where A is 0.
    """
    from PIL import Image, ImageDraw, ImageFilter
    rng = np.random.default_rng(_SEED + 1)
    W, H = width, height
    img = Image.new("L", (W * 3, H), 0)     # three copies across, to wrap seamlessly
    draw = ImageDraw.Draw(img)

    def vessel(x: float, y: float, ang: float, width_px: float, length: int) -> None:
        for _ in range(length):
            nx = x + 2.0 * np.sin(ang)
            ny = y - 2.0 * np.cos(ang)
            shade = int(255 * min(1.0, 0.25 + ny / H))
            draw.line([(x, y), (nx, ny)], fill=shade, width=max(1, int(round(width_px))))
            x, y = nx, ny
            ang += rng.normal(0, 0.25)
            width_px *= 0.985
            if rng.random() < 0.03 and width_px > 1.2:
                vessel(x, y, ang + rng.choice([-0.7, 0.7]), width_px * 0.7, length // 2)
            if y < H * 0.08:
                break

    for _ in range(34):
        vessel(rng.uniform(W, 2 * W), H - 1, rng.normal(0, 0.35), rng.uniform(1.5, 3.2),
               int(rng.uniform(40, 110)))
    a = np.asarray(img.filter(ImageFilter.GaussianBlur(0.8)), np.float64)
    a = a[:, :W] + a[:, W:2 * W] + a[:, 2 * W:]
    a = np.clip(a / 255.0, 0, 1)
    mott = _streaks(rng, (H, W), (10.0, 10.0))
    rgb = np.empty((H, W, 3))
    rgb[..., 0] = 0.70 + 0.03 * mott
    rgb[..., 1] = 0.13 + 0.02 * mott
    rgb[..., 2] = 0.12
    out = np.concatenate([rgb, a[..., None]], axis=-1)
    return (np.clip(out, 0, 1) * 255 + 0.5).astype(np.uint8)
