"""Screenshot files: PNG (a minimal writer, RGB 8 bit) or JPEG (Pillow), by suffix,
written atomically: no partial files."""

from __future__ import annotations

import io
import os
import struct
import zlib
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..io.atomic import atomic_file

#: screenshot suffix (lower case) -> format
IMAGE_FORMATS = {".png": "PNG", ".jpg": "JPEG", ".jpeg": "JPEG"}
#: what a message says is allowed
ALLOWED = ", ".join(IMAGE_FORMATS)


def image_format(path: str | os.PathLike[str]) -> str | None:
    """``"PNG"`` or ``"JPEG"`` for ``path``'s suffix (any case), None for others."""
    return IMAGE_FORMATS.get(Path(path).suffix.lower())


def encode_png(rgb: NDArray[np.uint8], level: int = 6) -> bytes:
    """PNG bytes of an ``(H, W, 3)`` uint8 image, top row first."""
    img = _rgb(rgb)
    h, w, _ = img.shape
    raw = np.zeros((h, 1 + 3 * w), dtype=np.uint8)   # filter byte 0 on each row
    raw[:, 1:] = img.reshape(h, 3 * w)

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    header = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
            + chunk(b"IDAT", zlib.compress(raw.tobytes(), level)) + chunk(b"IEND", b""))


def encode_jpeg(rgb: NDArray[np.uint8], quality: int = 95) -> bytes:
    """JPEG bytes of an ``(H, W, 3)`` uint8 image, top row first (Pillow)."""
    from PIL import Image
    buf = io.BytesIO()
    Image.fromarray(_rgb(rgb), "RGB").save(buf, "JPEG", quality=quality)
    return buf.getvalue()


def write_png(path: str | os.PathLike[str], rgb: NDArray[np.uint8]) -> None:
    """Write ``rgb`` to ``path`` as PNG; the file appears only when complete."""
    _write(path, encode_png(rgb))


def write_image(path: str | os.PathLike[str], rgb: NDArray[np.uint8]) -> None:
    """Write ``rgb`` in the format ``path``'s suffix names (:data:`IMAGE_FORMATS`).

    ValueError, naming the allowed suffixes, for any other suffix (nothing written).
    """
    fmt = image_format(path)
    if fmt is None:
        raise ValueError(f"{os.fspath(path)}: the suffix must be one of {ALLOWED}")
    _write(path, encode_png(rgb) if fmt == "PNG" else encode_jpeg(rgb))


def _rgb(rgb: NDArray[np.uint8]) -> NDArray[np.uint8]:
    img = np.ascontiguousarray(rgb, dtype=np.uint8)
    if img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"expected an (H, W, 3) image, got shape {img.shape}")
    return img


def _write(path: str | os.PathLike[str], data: bytes) -> None:
    with atomic_file(path) as tmp:
        tmp.write_bytes(data)
