"""The export's incremental yuv420p conversion against whole-frame conversion, on
synthetic frames whose changes sit right at the edge of the rectangle named."""

import numpy as np
import pytest

from eyeviewer.io import video


def whole(rgb: np.ndarray) -> np.ndarray:
    import av
    return av.VideoFrame.from_ndarray(rgb, format="rgb24").reformat(
        format="yuv420p").to_ndarray()


@pytest.mark.parametrize("size", [(64, 48), (66, 46)])
def test_patches_equal_whole_conversion_for_tight_rectangles(size: tuple[int, int]) -> None:
    """Each frame changes every pixel of a random rectangle (odd corners and
    sizes, at the borders too) and nothing else; converting only the patch must
    give the planes of converting the whole frame, bit for bit, frame after frame
    (an error would carry into every later frame)."""
    w, h = size
    rng = np.random.default_rng(3)
    rgb = rng.integers(0, 256, (h, w, 3), np.uint8)
    conv = video.Yuv420Frames(size)
    assert np.array_equal(conv(rgb, None), whole(rgb))
    for _ in range(300):
        x, y = int(rng.integers(0, w)), int(rng.integers(0, h))
        cw, ch = int(rng.integers(1, w - x + 1)), int(rng.integers(1, h - y + 1))
        rgb = rgb.copy()
        rgb[y:y + ch, x:x + cw] = rng.integers(0, 256, (ch, cw, 3), np.uint8)
        assert np.array_equal(conv(rgb, (x, y, cw, ch)), whole(rgb)), (x, y, cw, ch)
    rgb2 = rgb.copy()
    assert np.array_equal(conv(rgb2, (5, 5, 0, 0)), whole(rgb2))      # nothing changed
