"""Rendering (moderngl only): the context factory, the eye renderer, readback.

``create_context()`` is the one place that makes GL contexts; ``EyeRenderer``
draws one :class:`~eyeviewer.sim.EyeState` into one framebuffer;
``read_rgb`` is the single readback helper (flips once, returns top row first);
``OffscreenRenderer`` bundles a headless context, a framebuffer and a renderer.
"""

from __future__ import annotations

from .offscreen import OffscreenRenderer, create_context, read_rgb
from .renderer import EyeRenderer

__all__ = ["create_context", "EyeRenderer", "read_rgb", "OffscreenRenderer"]
