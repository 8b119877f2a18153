"""The manifest of a stimulus set: ``manifest.csv`` (the complete trials) and
``manifest.json`` (the settings, checked when a rerun resumes).

``manifest.csv`` columns: ``trial, condition, file, gaze, seed, position`` and
one column per parameter that differs between the conditions (dotted names,
e.g. ``jitter.enabled``).  ``position`` is ``left``/``right`` with two
conditions (``1`` ... ``k``, left to right, with k > 2): where the condition is
shown when the videos are presented side by side (and where it *is* in a
side-by-side video).  It lists exactly the trials that are complete on disk,
also after an interrupted run.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

from ...io.atomic import atomic_file
from .conditions import StimuliError
from .design import position_label, trial_seed
from .plan import Plan

MANIFEST = "manifest.csv"
SETTINGS = "manifest.json"


def manifest_rows(plan: Plan, trials: list[int]) -> tuple[list[str], list[list[Any]]]:
    """The header and the rows (one per trial and condition) of ``manifest.csv``."""
    flats = [plan.params[c.label].flat() for c in plan.conditions]
    if len(flats) > 1:
        keys = [k for k in flats[0] if len({repr(f[k]) for f in flats}) > 1]
    else:
        keys = list(plan.conditions[0].changes)
    header = ["trial", "condition", "file", "gaze", "seed", "position", *keys]
    k = len(plan.conditions)
    rows: list[list[Any]] = []
    for t in trials:
        pos = plan.positions(t)
        for i, c in enumerate(plan.conditions):
            video = plan.video(t, None if plan.side_by_side else c)
            flat = plan.params[c.label].flat()
            rows.append([t, c.name, video.relative_to(plan.out).as_posix(),
                         plan.gaze_files(t, c)[0].relative_to(plan.out).as_posix(),
                         trial_seed(plan.seed, t), position_label(pos[i], k),
                         *[_csv_value(flat[key]) for key in keys]])
    return header, rows


def _csv_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if v is None:
        return ""
    return f"{v:g}" if isinstance(v, float) else str(v)


def write_manifest(plan: Plan, trials: list[int]) -> Path:
    """Write ``manifest.csv`` listing ``trials`` (atomically)."""
    header, rows = manifest_rows(plan, trials)
    buf = io.StringIO()
    wr = csv.writer(buf, lineterminator="\n")
    wr.writerow(header)
    wr.writerows(rows)
    path = plan.out / MANIFEST
    with atomic_file(path) as tmp:
        tmp.write_text(buf.getvalue())
    return path


def check_settings(plan: Plan, overwrite: bool) -> None:
    """Refuse to add to a set made with other settings (unless ``overwrite``)."""
    path = plan.out / SETTINGS
    if overwrite or not path.exists():
        return
    try:
        old = json.loads(path.read_text())
    except (OSError, ValueError):
        return
    old_cfg = old.get("settings", {}) if isinstance(old, dict) else {}
    diff = sorted(k for k in set(old_cfg) | set(plan.config)
                  if old_cfg.get(k) != json.loads(json.dumps(plan.config.get(k))))
    if diff:
        raise StimuliError(f"--out {plan.out}: holds a stimulus set made with other settings "
                           f"(differs in: {', '.join(diff)}); use --overwrite or another folder")


def write_settings(plan: Plan) -> Path:
    """Write ``manifest.json``: the settings and every condition's parameters."""
    from ... import __version__
    doc = {"eyeviewer": __version__, "settings": plan.config,
           "condition_params": {c.name: plan.params[c.label].to_dict()
                                for c in plan.conditions}}
    path = plan.out / SETTINGS
    with atomic_file(path) as tmp:
        tmp.write_text(json.dumps(doc, indent=2) + "\n")
    return path


__all__ = ["manifest_rows", "write_manifest", "check_settings", "write_settings",
           "MANIFEST", "SETTINGS"]
