"""Atomic output: a final name appears only when its content is complete.

``atomic_file(path)`` yields a temporary path beside ``path`` (same folder, so the
rename is atomic); on success it is renamed to ``path``, on any error (or
Ctrl-C, SIGTERM) it is removed.  ``atomic_files(folder)`` does the same for a
set of files written into one folder: they are staged in a hidden temporary
folder and moved in only when all of them are complete.  Files get the mode a
plainly created file would have (0666 less the umask: usually 0644), not the
0600 of ``tempfile``.
"""

from __future__ import annotations

import contextlib
import fnmatch
import os
import shutil
import tempfile
from pathlib import Path
from typing import Iterator

from ..errors import OutputRefused
from ..interrupts import deferred

#: what a name of a file eyeviewer writes may not contain, and why
_MAX_NAME_BYTES = 255


class OutputError(OutputRefused, OSError):
    """An output location cannot be written; the message says which and why."""


def check_name(path: str | os.PathLike[str]) -> None:
    """Raise OutputError if ``path`` is empty or a part of it cannot be a file name
    here (a control character such as a newline, more than 255 bytes)."""
    text = os.fspath(path)
    if not text.strip():
        raise OutputError("the name is empty")
    for part in Path(text).parts:
        if any(ord(c) < 32 or ord(c) == 127 for c in part):
            raise OutputError(f"{part!r} contains a control character (a newline, a tab ...)")
        if len(os.fsencode(part)) > _MAX_NAME_BYTES:
            raise OutputError(f"a name is {len(os.fsencode(part))} bytes long; allowed: "
                              f"up to {_MAX_NAME_BYTES}")


def out_name(text: str, error: type[Exception], empty: str) -> Path:
    """An ``--out`` value as a path; ``error`` with ``empty`` (what to give instead) for
    an empty value, or with the reason for a name that cannot be a file name here."""
    if not text.strip():
        raise error(f"--out is empty; {empty}")
    try:
        check_name(text)
    except OutputError as e:
        raise error(f"--out {text!r}: {e}") from None
    return Path(text)


def check_writable_dir(folder: Path) -> None:
    """Raise OutputError unless ``folder`` exists (or can be made) and is writable."""
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"{folder} exists and is not a folder")
    parent = folder if folder.exists() else _first_existing_parent(folder)
    if not parent.is_dir():
        raise OutputError(f"{parent} is not a folder")
    if not os.access(parent, os.W_OK):
        raise OutputError(f"{parent} is not writable")


def _first_existing_parent(p: Path) -> Path:
    p = p.absolute()
    while not p.exists():
        p = p.parent
    return p


def umask() -> int:
    """The process's umask (read without changing it where /proc tells it)."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)    # no way to read it but to set it (and put it back)
    os.umask(mask)
    return mask


def default_mode(path: str | os.PathLike[str]) -> None:
    """Give ``path`` the mode ``open()`` would have given a new file (0666 & ~umask)."""
    os.chmod(path, 0o666 & ~umask())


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
    tmp_path = Path(tmp)
    try:
        os.close(fd)
        default_mode(tmp_path)
        yield tmp_path
        if tmp_path.exists():              # (the block may have written it anew)
            default_mode(tmp_path)
        os.replace(tmp_path, path)
    except BaseException:
        with deferred(), contextlib.suppress(OSError):   # a second Ctrl-C: still removed
            tmp_path.unlink()
        raise


@contextlib.contextmanager
def atomic_files(folder: str | os.PathLike[str], clear: str | None = None) -> Iterator[Path]:
    """Yield a staging folder; move its files into ``folder`` when the block succeeds.

    ``folder`` is created if needed (and removed again on failure if this call
    created it).  Existing files of the same names are replaced; with ``clear``
    (a glob pattern, e.g. ``"frame_*.png"``) the files of ``folder`` it matches
    are removed first (when the new files are complete), so that no stale file of
    an earlier run stays among the new ones.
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
        new = sorted(stage.iterdir())
        if clear is not None:
            names = {f.name for f in new}
            for old in folder.iterdir():
                if fnmatch.fnmatch(old.name, clear) and old.name not in names and old.is_file():
                    old.unlink()
        for f in new:
            os.replace(f, folder / f.name)
    except BaseException:
        with deferred():
            shutil.rmtree(stage, ignore_errors=True)
            if created:
                shutil.rmtree(folder, ignore_errors=True)
        raise
    finally:
        shutil.rmtree(stage, ignore_errors=True)
