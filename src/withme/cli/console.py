"""The terminal side of every command: warnings and errors that do not glue onto a progress
bar (:mod:`withme.progress`), SIGTERM (and SIGHUP) stopping a run the way Ctrl-C does, and a
reader that goes away (a pipe into ``head``) ending the command quietly instead of with a
traceback.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
import warnings
from collections.abc import Iterator
from types import FrameType

from withme.progress import close_bars, line_start


class Terminated(KeyboardInterrupt):
    """Raised in the main thread when the process gets SIGTERM or SIGHUP: it unwinds like
    Ctrl-C (every ``finally`` runs: logs are closed, the annotated video is finished)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _raise_terminated(signum: int, frame: FrameType | None) -> None:
    raise Terminated(signum)


@contextlib.contextmanager
def terminate_as_interrupt() -> Iterator[None]:
    """While the block runs, SIGTERM and SIGHUP raise :class:`Terminated` in the main thread
    (a no-op elsewhere: Python delivers signals to the main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    names = ("SIGTERM", "SIGHUP")
    previous = {}
    for name in names:
        signum = getattr(signal, name, None)
        if signum is not None:
            previous[signum] = signal.signal(signum, _raise_terminated)
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def say(message: str) -> None:
    """Print a command's last message (an error, ``interrupted``) on stderr, on a line of
    its own: the progress bars are closed first (each erases itself), so that none is
    redrawn after it."""
    start = line_start()
    close_bars()
    print(start + message, file=sys.stderr, flush=True)


def install_warning_printer() -> None:
    """Make warnings start on a line of their own while a progress bar is drawn. Only the
    formatting changes (``warnings.formatwarning``), so that ``warnings.catch_warnings``,
    ``pytest.warns`` and ``-W`` work as usual."""
    fmt = warnings.formatwarning

    def formatwarning(
        message: Warning | str,
        category: type[Warning],
        filename: str,
        lineno: int,
        line: str | None = None,
    ) -> str:
        return line_start() + fmt(message, category, filename, lineno, line)

    warnings.formatwarning = formatwarning


def exit_status_of_interrupt(exc: KeyboardInterrupt) -> int:
    """Print what stopped the run; the shell's status for it (130 for Ctrl-C, 128 + n)."""
    if isinstance(exc, Terminated):
        say(f"terminated ({signal.Signals(exc.signum).name})")
        return 128 + exc.signum
    say("interrupted")
    return 130
