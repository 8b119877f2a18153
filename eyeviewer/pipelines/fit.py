"""The ``fit`` pipeline: recordings -> fitted preset (+ report)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import OutputRefused
from ..fit import FitResult, fit


@dataclass(frozen=True)
class FitRequest:
    recordings: tuple[str, ...]
    out: Path
    report: Path | None = None
    base: str = "human"
    strict: bool = False
    overwrite: bool = False
    geometry: dict[str, Any] = field(default_factory=dict)


class FitOutputError(OutputRefused, ValueError):
    """An output exists (and --overwrite was not given), or its folder is unusable."""


def check_outputs(req: FitRequest) -> None:
    for p in (req.out, req.report):
        if p is None:
            continue
        if p.is_dir():
            raise FitOutputError(f"{p} is a folder; give a file name")
        if p.exists() and not req.overwrite:
            raise FitOutputError(f"{p} exists; give --overwrite to replace it")
    if req.report is not None and req.report.resolve() == req.out.resolve():
        raise FitOutputError("--out and --report name the same file")


def run_fit(req: FitRequest) -> FitResult:
    """Fit, then write the preset and the report (each atomically; neither if the fit fails)."""
    check_outputs(req)
    result = fit(list(req.recordings), req.base, strict=req.strict, **req.geometry)
    if req.report is not None:
        result.report(req.report)
    result.save(req.out)
    return result
