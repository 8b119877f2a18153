"""Atomic output: a final name appears only when its content is complete.

``atomic_file(path)`` yields a temporary path beside ``path`` (same folder, so the
rename is atomic); on success it is renamed to ``path``, on any error (or
Ctrl-C) it is removed.  ``atomic_files(folder)`` does the same for a set of files
written into one folder: they are staged in a hidden temporary folder and moved
in only when all of them are complete.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from pathlib import Path
from typing import Iterator


class OutputError(OSError):
    """An output location cannot be written; the message says which and why."""


def check_writable_dir(folder: Path) -> None:
    """Raise OutputError unless ``folder`` exists (or can be made) and is writable."""
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"{folder} exists and is not a folder")
    parent = folder if folder.exists() else _first_existing_parent(folder)
    if not os.access(parent, os.W_OK):
        raise OutputError(f"{parent} is not writable")


def _first_existing_parent(p: Path) -> Path:
    p = p.absolute()
    while not p.exists():
        p = p.parent
    return p


@contextlib.contextmanager
def atomic_file(path: str | os.PathLike[str], suffix: str = "") -> Iterator[Path]:
    """Yield a temporary path; rename it to ``path`` only if the block succeeds."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part" + suffix,
                                   dir=path.parent)
    except OSError as e:
        raise OutputError(f"cannot write in {path.parent}: {e.strerror or e}") from None
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.replace(tmp_path, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp_path.unlink()
        raise


@contextlib.contextmanager
def atomic_files(folder: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a staging folder; move its files into ``folder`` when the block succeeds.

    ``folder`` is created if needed (and removed again on failure if this call
    created it).  Existing files of the same names are replaced.
    """
    folder = Path(folder)
    created = not folder.exists()
    try:
        check_writable_dir(folder)
        folder.mkdir(parents=True, exist_ok=True)
        stage = Path(tempfile.mkdtemp(prefix=".eyeviewer-", suffix=".part", dir=folder))
    except OSError as e:
        raise OutputError(f"cannot write in {folder}: {e.strerror or e}") from None
    try:
        yield stage
        for f in sorted(stage.iterdir()):
            os.replace(f, folder / f.name)
    except BaseException:
        if created:
            shutil.rmtree(folder, ignore_errors=True)
        raise
    finally:
        shutil.rmtree(stage, ignore_errors=True)
