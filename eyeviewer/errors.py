"""The errors eyeviewer raises on purpose, in one hierarchy (stdlib only).

Every error the user can cause or meet derives from :class:`EyeviewerError`; its
class says what kind of failure it is and so which exit status ``eyeviewer``
gives (``exit_status``).  Only ``eyeviewer.cli.main`` prints them (one line) and
turns them into exit statuses; the rest of the package raises them with a
message that names what was wrong and what is allowed.

The concrete classes (``ParamError``, ``OutputError``, ``EncoderError`` ...) live
beside the code that raises them and derive from one of the four kinds below;
several also keep a builtin base (``ValueError``, ``OSError``) that callers
catch.
"""

from __future__ import annotations


class EyeviewerError(Exception):
    """Base of eyeviewer's errors; ``exit_status`` is the command's exit status."""

    exit_status: int = 1


class BadInput(EyeviewerError):
    """An option, value or input file is not acceptable (exit status 2)."""

    exit_status = 2


class OutputRefused(EyeviewerError):
    """An output cannot be written where asked: it exists (and no ``--overwrite``),
    its name is not allowed, or its folder is not writable (exit status 2)."""

    exit_status = 2


class Unavailable(EyeviewerError):
    """Something the command needs is missing on this machine: a display, an
    OpenGL (EGL) context (exit status 2)."""

    exit_status = 2


class Failed(EyeviewerError):
    """The job started and failed part way: an encoder, a worker process, some
    trials of a stimulus set, a broken installation (exit status 1)."""

    exit_status = 1


__all__ = ["EyeviewerError", "BadInput", "OutputRefused", "Unavailable", "Failed"]
