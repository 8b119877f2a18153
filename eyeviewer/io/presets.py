"""Presets: model parameters as TOML files (the files ``--preset`` and the viewer read).

A preset is a TOML document with one table per parameter group, e.g.::

    # eyeviewer preset
    [jitter]
    alpha = 0.6
    f0_hz = 0.85

Groups and fields left out keep their defaults; unknown ones are an error.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

from ..errors import BadInput
from ..sim.params import ParamError, Params
from .atomic import atomic_file

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


class PresetError(BadInput, ValueError):
    """A preset cannot be read or holds invalid parameters (one-line message)."""


def parse_preset(text: str, origin: str = "preset") -> Params:
    """Params from TOML text."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise PresetError(f"{origin} is not valid TOML ({e})") from None
    data.pop("description", None)
    try:
        return Params.from_dict(data)
    except (ParamError, TypeError) as e:
        raise PresetError(str(e)) from None


def find_preset(name: str | Path) -> Path:
    """The file of a preset: an existing path, or a bundled preset's name.

    Raises :class:`PresetError` naming the bundled presets (and the closest one
    to a misspelt name) when ``name`` is neither.
    """
    p = Path(name)
    if p.exists():
        return p
    presets = bundled()
    if not p.suffix and str(name) in presets:
        return presets[str(name)]
    import difflib
    close = difflib.get_close_matches(p.stem if p.suffix == ".toml" else str(name),
                                      list(presets), n=1, cutoff=0.6)
    hint = f"did you mean {close[0]!r}? " if close else ""
    raise PresetError(f"no such file or bundled preset; {hint}bundled: {', '.join(presets)}")


def load_preset(path: str | Path) -> Params:
    """Params from a preset file, or a bundled preset by name (see :func:`bundled`)."""
    p = find_preset(path)
    try:
        text = p.read_text(encoding="utf-8-sig")
    except OSError as e:
        raise PresetError(f"cannot read {p}: {e.strerror or e}") from None
    except UnicodeDecodeError:
        raise PresetError(f"{p} is not a UTF-8 text (TOML) file") from None
    return parse_preset(text, str(p))


def preset_description(path: Path) -> str:
    """The ``description`` string of a preset file ("" if none)."""
    try:
        return str(tomllib.loads(path.read_text(encoding="utf-8-sig")).get("description", ""))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return ""


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        if isinstance(v, float) and not math.isfinite(v):
            raise PresetError(f"cannot write non-finite value {v!r}")
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    raise PresetError(f"cannot write value {v!r} to TOML")


def dumps_preset(params: Params, description: str = "", only_changed: bool = False) -> str:
    """TOML text for ``params`` (all fields, or only those differing from defaults)."""
    lines = ["# eyeviewer preset"]
    if description:
        lines.append(f"description = {_toml_value(description)}")
    defaults = Params().to_dict()
    for group, values in params.to_dict().items():
        items = {k: v for k, v in values.items()
                 if not only_changed or defaults[group].get(k) != v}
        if not items:
            continue
        lines.append("")
        lines.append(f"[{group}]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in items.items()]
    return "\n".join(lines) + "\n"


def save_preset(params: Params, path: str | Path, description: str = "",
                only_changed: bool = False) -> Path:
    """Write ``params`` as a TOML preset (atomically); return the path."""
    path = Path(path)
    text = dumps_preset(params, description, only_changed)
    try:
        with atomic_file(path) as tmp:
            tmp.write_text(text)
    except OSError as e:
        raise PresetError(f"cannot write {path}: {e.strerror or e}") from None
    return path


def bundled() -> dict[str, Path]:
    """Bundled presets by name (``assets/presets/*.toml``)."""
    from ..resources import asset_dir
    d = asset_dir() / "presets"
    return {p.stem: p for p in sorted(d.glob("*.toml"))} if d.is_dir() else {}
