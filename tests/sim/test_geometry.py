"""The one module of conversions: deg <-> look-plane metres <-> screen pixels."""

import numpy as np

from eyeviewer.sim.geometry import (amplitude_deg, amplitude_deg_scalar, deg_to_pixels,
                                    deg_to_plane, pixels_to_deg, plane_to_deg)

SCREEN = {"screen_px": (1920, 1080), "screen_m": (0.53, 0.30), "distance_m": 0.6}


def test_round_trips_and_orientation():
    x = np.array([-20.0, -3.0, 0.0, 7.5, 25.0])
    y = np.array([10.0, -2.0, 0.0, 4.0, -15.0])
    np.testing.assert_allclose(plane_to_deg(*deg_to_plane(x, y, 0.6), 0.6), (x, y), atol=1e-12)
    px, py = deg_to_pixels(x, y, **SCREEN)
    np.testing.assert_allclose(pixels_to_deg(px, py, **SCREEN), (x, y), atol=1e-12)
    assert deg_to_pixels(0.0, 0.0, **SCREEN) == (960.0, 540.0)      # primary = centre
    cx, cy = deg_to_pixels(5.0, 5.0, **SCREEN)
    assert cx > 960 and cy < 540                                     # +x right, +y up


def test_amplitude_is_the_great_circle_angle():
    assert amplitude_deg(-5.0, 0.0, 5.0, 0.0) == 10.0
    rng = np.random.default_rng(0)
    a = rng.uniform(-30, 30, (200, 4))
    vec = amplitude_deg(a[:, 0], a[:, 1], a[:, 2], a[:, 3])
    sca = [amplitude_deg_scalar(*row) for row in a]
    np.testing.assert_allclose(vec, sca, atol=1e-9)
