"""Shader and asset files, found by name (from a wheel or from the checkout).

An installed wheel carries ``shaders/`` and ``assets/`` as
``eyeviewer/_data/shaders`` and ``eyeviewer/_data/assets`` (pyproject
``force-include``); a checkout has them at the top level.  Shader sources are
cached after the first read; ``#include "name.glsl"`` lines are expanded (one
level of nesting is enough for our files, but recursion is supported).
"""

from __future__ import annotations

import functools
import re
from pathlib import Path
from typing import Any

from ..errors import Failed
from ..resources import asset_dir, shader_dir

_INCLUDE = re.compile(r'^[ \t]*#include[ \t]+"([^"]+)"[ \t]*$', re.MULTILINE)

#: program name -> (vertex shader file, fragment shader file)
PROGRAMS: dict[str, tuple[str, str]] = {
    "eye": ("eye.vert", "eye.frag"),
    "skin": ("skin.vert", "skin.frag"),
    "skin_far": ("skin.vert", "skin_far.frag"),
    "dot": ("dot.vert", "dot.frag"),
    "copy": ("copy.vert", "copy.frag"),
}


class ResourceError(Failed, FileNotFoundError):
    """A shader or asset file is missing."""


def asset_path(name: str) -> Path:
    """Path of an asset file by name (relative to the assets folder)."""
    p = asset_dir() / name
    if not p.exists():
        raise ResourceError(f"asset {name!r} not found in {asset_dir()}")
    return p


@functools.lru_cache(maxsize=None)
def shader_source(name: str) -> str:
    """GLSL source of ``shaders/<name>`` with ``#include`` lines expanded (cached)."""
    return _expand(name, ())


def _expand(name: str, stack: tuple[str, ...]) -> str:
    if name in stack:
        raise ResourceError(f"shader include cycle: {' -> '.join(stack + (name,))}")
    p = shader_dir() / name
    if not p.is_file():
        raise ResourceError(f"shader {name!r} not found in {shader_dir()}")
    text = p.read_text(encoding="utf-8")
    return _INCLUDE.sub(lambda m: _expand(m.group(1), stack + (name,)), text)


def shader_files() -> list[str]:
    """Names of every GLSL file in the shaders folder."""
    return sorted(p.name for p in shader_dir().iterdir()
                  if p.suffix in (".vert", ".frag", ".glsl", ".geom"))


def load_program(ctx: Any, name: str) -> Any:
    """Compile and link program ``name`` (see :data:`PROGRAMS`) in ``ctx``.

    The caller owns the returned ``moderngl.Program`` and releases it.
    """
    try:
        vert, frag = PROGRAMS[name]
    except KeyError:
        raise ResourceError(f"no program {name!r}; known: {', '.join(PROGRAMS)}") from None
    return ctx.program(vertex_shader=shader_source(vert), fragment_shader=shader_source(frag))
