"""Reading look point scripts: CSV rows ``x_deg,y_deg[,duration_s]``, one target a row.

The rows become :class:`~eyeviewer.sim.sources.LookPoint` s for a
:class:`~eyeviewer.sim.sources.ScriptSource` (the simulation itself reads no files).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

from ..sim.sources import LookPoint, SourceError

#: what a script row holds, for messages
ROW = "x_deg,y_deg[,duration_s]"


def read_script(path: str | Path) -> list[LookPoint]:
    """Read a script CSV: ``x_deg,y_deg[,duration_s]``, one target a row.

    A first row that is not numeric is taken as a header.  Blank lines and lines
    starting with ``#`` are skipped.  Errors (:class:`SourceError`) name the file,
    the line and the value.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")   # a BOM is not part of the first row
    except OSError as e:
        raise SourceError(f"cannot read script file {path}: {e.strerror or e}") from None
    except UnicodeDecodeError:
        raise SourceError(f"script file {path} is not UTF-8 text ({ROW} rows)") from None
    points: list[LookPoint] = []
    for lineno, row in enumerate(csv.reader(text.splitlines()), start=1):
        cells = [c.strip() for c in row]
        if not cells or not cells[0] or cells[0].startswith("#"):
            continue
        try:
            vals = [float(c) for c in cells if c != ""]
        except ValueError:
            if not points and lineno == 1:
                continue  # header
            raise SourceError(f"{path}:{lineno}: {_clip(','.join(cells))!r} is not "
                              f"{ROW} numbers") from None
        if len(vals) not in (2, 3):
            raise SourceError(f"{path}:{lineno}: expected 2 or 3 values ({ROW}), "
                              f"got {len(vals)}")
        if not all(math.isfinite(v) for v in vals):
            raise SourceError(f"{path}:{lineno}: values must be finite, got {cells}")
        if abs(vals[0]) >= 80 or abs(vals[1]) >= 80:
            raise SourceError(f"{path}:{lineno}: gaze ({vals[0]:g}, {vals[1]:g}) deg is "
                              f"outside the allowed -80 to 80 deg")
        dur = vals[2] if len(vals) == 3 else None
        if dur is not None and not 0 < dur <= 3600:
            raise SourceError(f"{path}:{lineno}: duration_s = {dur:g} must be in (0, 3600]")
        points.append(LookPoint(vals[0], vals[1], dur))
    if not points:
        raise SourceError(f"script file {path} holds no targets ({ROW})")
    return points


def _clip(text: str, n: int = 60) -> str:
    """At most ``n`` characters of a cell for a one-line message."""
    return text if len(text) <= n else text[: n - 3] + "..."
