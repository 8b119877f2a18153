"""SIGINT and SIGTERM as exceptions, so that one cleanup path serves both (stdlib only).

SIGINT raises :class:`KeyboardInterrupt` (Python's own behaviour) and SIGTERM
(a cluster's time limit, ``kill``) raises :class:`Terminated`; both are
``BaseException`` s, so the ``try``/``finally`` and ``except BaseException``
blocks that remove temporary files and stop child processes run for either.
``eyeviewer.cli.main`` installs the handlers first thing and maps the two to
exit statuses 130 and 143.

:func:`deferred` holds both signals for a short block that must not be cut in
the middle (starting a child process whose handle the cleanup needs, the
cleanup itself); they take effect when the block ends.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from types import FrameType
from typing import Any, Callable, Iterator

SIGNALS = (signal.SIGINT, signal.SIGTERM)
#: exit status after each signal (128 + signal number, as shells report it)
EXIT_STATUS: dict[int, int] = {signal.SIGINT: 130, signal.SIGTERM: 143}


class Terminated(BaseException):
    """SIGTERM arrived (raised in the main thread, as KeyboardInterrupt is for SIGINT)."""

    signum = signal.SIGTERM


#: the first signal the handlers saw since :func:`install` (None: none)
_received: list[int] = []


def received() -> int | None:
    """The first SIGINT/SIGTERM the handlers saw since :func:`install`, or None.

    An interrupt can surface as another exception: raised inside an extension
    module's import it becomes an ImportError, and Ctrl-C reaches a child process
    (ffmpeg) too, whose death then looks like its failure.  What the user did
    is the signal, so that is what the command reports.
    """
    return _received[0] if _received else None


def raise_interrupt(signum: int, frame: FrameType | None) -> None:
    """SIGINT handler: KeyboardInterrupt, as Python's own, noting the signal."""
    _received.append(signum)
    raise KeyboardInterrupt()


def raise_terminated(signum: int, frame: FrameType | None) -> None:
    """SIGTERM handler: :class:`Terminated`, noting the signal."""
    _received.append(signum)
    raise Terminated()


def _in_main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def install() -> dict[int, Any]:
    """Install the handlers; return the previous ones (for :func:`restore`).

    A signal the parent set to be ignored stays ignored (a background job of a
    shell ignores SIGINT so that Ctrl-C in the terminal does not stop it).  Does
    nothing outside the main thread (signal handlers live there only).
    """
    if not _in_main_thread():
        return {}
    _received.clear()
    previous: dict[int, Any] = {}
    for signum, handler in ((signal.SIGINT, raise_interrupt),
                            (signal.SIGTERM, raise_terminated)):
        old = signal.getsignal(signum)
        if old is signal.SIG_IGN:
            continue
        previous[signum] = old
        signal.signal(signum, handler)
    return previous


def restore(previous: dict[int, Any]) -> None:
    """Put back the handlers :func:`install` replaced."""
    if not _in_main_thread():
        return
    for signum, handler in previous.items():
        signal.signal(signum, handler if handler is not None else signal.SIG_DFL)


def ignore() -> None:
    """Ignore SIGINT and SIGTERM from now on (the command is already stopping;
    :func:`restore` undoes it)."""
    if _in_main_thread():
        for sig in SIGNALS:
            signal.signal(sig, signal.SIG_IGN)


def interrupted_by(exc: BaseException) -> int | None:
    """The signal that ``exc`` (whatever its class) comes from, or None: the one
    :func:`received` saw, else SIGINT for a KeyboardInterrupt and SIGTERM for a
    :class:`Terminated` raised without one."""
    if _received:
        return _received[0]
    if isinstance(exc, Terminated):
        return signal.SIGTERM
    if isinstance(exc, KeyboardInterrupt):
        return signal.SIGINT
    return None


@contextlib.contextmanager
def deferred(block_children: bool = False) -> Iterator[None]:
    """Hold SIGINT and SIGTERM until the block ends, then act on the first one held.

    The Python-level handlers only record the signal inside the block.  With
    ``block_children`` the two are also blocked in this thread's signal mask, so
    that a child process started inside inherits them blocked (until it unblocks
    them itself, see :func:`unblock`): a child that must install its own
    handlers before any signal reaches it.  In a thread other than the main one
    this does nothing (no handler runs there).
    """
    if not _in_main_thread():
        yield
        return
    held: list[int] = []

    def hold(signum: int, frame: FrameType | None) -> None:
        held.append(signum)

    saved: dict[int, Any] = {}
    for sig in SIGNALS:
        old = signal.getsignal(sig)
        if old in (signal.SIG_IGN, signal.SIG_DFL, None):
            continue            # ignored, or nothing of ours to run: leave it
        saved[int(sig)] = old
        signal.signal(sig, hold)
    if block_children:
        signal.pthread_sigmask(signal.SIG_BLOCK, SIGNALS)
    try:
        yield
    finally:
        for num, handler_ in saved.items():
            signal.signal(num, handler_)
        if block_children:       # a signal held in the mask runs its handler now
            signal.pthread_sigmask(signal.SIG_UNBLOCK, SIGNALS)
        if held:
            handler: Callable[[int, FrameType | None], Any] = saved[held[0]]
            handler(held[0], None)


def unblock() -> None:
    """Unblock SIGINT and SIGTERM in this thread (a child started under
    ``deferred(block_children=True)`` calls this once its handlers are set)."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, SIGNALS)


__all__ = ["Terminated", "install", "restore", "deferred", "unblock", "received", "ignore",
           "interrupted_by", "raise_interrupt", "raise_terminated", "EXIT_STATUS"]
