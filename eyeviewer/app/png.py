"""A minimal PNG writer (RGB, 8 bit), written atomically: no partial files."""

from __future__ import annotations

import os
import struct
import zlib

import numpy as np
from numpy.typing import NDArray

from ..io.atomic import atomic_file


def encode_png(rgb: NDArray[np.uint8], level: int = 6) -> bytes:
    """PNG bytes of an ``(H, W, 3)`` uint8 image, top row first."""
    img = np.ascontiguousarray(rgb, dtype=np.uint8)
    if img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"expected an (H, W, 3) image, got shape {img.shape}")
    h, w, _ = img.shape
    raw = np.zeros((h, 1 + 3 * w), dtype=np.uint8)   # filter byte 0 on each row
    raw[:, 1:] = img.reshape(h, 3 * w)

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    header = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
            + chunk(b"IDAT", zlib.compress(raw.tobytes(), level)) + chunk(b"IEND", b""))


def write_png(path: str | os.PathLike[str], rgb: NDArray[np.uint8]) -> None:
    """Write ``rgb`` to ``path``; the file appears only when complete."""
    data = encode_png(rgb)
    with atomic_file(path) as tmp:
        tmp.write_bytes(data)
