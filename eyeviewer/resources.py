"""Where shaders/ and assets/ live: inside the wheel, or the checkout.

A wheel ships them as ``eyeviewer/_data/shaders`` and ``eyeviewer/_data/assets``
(pyproject force-include); a checkout has them at the repository's top level.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def _data_dir(name: str) -> Path:
    try:
        packaged = Path(str(resources.files("eyeviewer") / "_data" / name))
        if packaged.is_dir():
            return packaged
    except (ModuleNotFoundError, TypeError):  # pragma: no cover
        pass
    return Path(__file__).resolve().parent.parent / name


def shader_dir() -> Path:
    """Folder of the GLSL shader files."""
    return _data_dir("shaders")


def asset_dir() -> Path:
    """Folder of meshes, textures and presets."""
    return _data_dir("assets")
