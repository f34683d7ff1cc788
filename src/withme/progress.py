"""Progress bars, in one place: on stderr, only on a terminal unless asked for, and never
sharing a line with a message.

* :func:`bar`: a tqdm bar named after what it counts (a file's name, ``sessions``,
  ``batch``), or a :class:`NoBar` that does nothing (and does not import tqdm) when no bar
  is wanted;
* ``show``: ``True`` (a bar even when stderr is not a terminal: ``--progress``), ``False``
  (none: ``--no-progress``, ``--quiet``), ``None`` (the default: a bar only when stderr is a
  terminal, so that a log file does not fill with the bar's ``\\r`` updates);
* :func:`line_start`: what to write before a message so that it starts on a line of its
  own while a bar is drawn (warnings, errors, ``interrupted``).
"""

from __future__ import annotations

import sys
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO, Any


def on_terminal(stream: IO[str] | None = None) -> bool:
    """Whether ``stream`` (default: stderr) is a terminal."""
    stream = sys.stderr if stream is None else stream
    try:
        return stream is not None and stream.isatty()
    except (AttributeError, ValueError):  # closed, or replaced by an object without isatty
        return False


def wanted(show: bool | None) -> bool:
    """Whether a bar is drawn: ``show`` when given, else whether stderr is a terminal."""
    return on_terminal() if show is None else bool(show)


class NoBar:
    """What the commands use of a tqdm bar, doing nothing (tqdm is not even imported:
    about 45 ms of a short command). Iterating it iterates what it was given."""

    def __init__(self, iterable: Iterable[Any] | None = None, total: int | None = None) -> None:
        self.iterable = iterable
        self.total = total
        self.n = 0

    def __iter__(self) -> Iterator[Any]:
        return iter(self.iterable if self.iterable is not None else ())

    def set_postfix_str(self, _text: str = "", refresh: bool = True) -> None:
        pass

    def update(self, n: int = 1) -> None:
        self.n += n

    def refresh(self) -> None:
        pass

    def close(self) -> None:
        pass

    @staticmethod
    def write(message: str, file: IO[str] | None = None) -> None:
        print(message, file=sys.stderr if file is None else file, flush=True)

    def __enter__(self) -> NoBar:
        return self

    def __exit__(self, *_exc: object) -> None:
        pass


def bar(
    iterable: Iterable[Any] | None = None,
    total: int | None = None,
    label: str = "",
    unit: str = "frame",
    show: bool | None = None,
    **options: Any,
) -> Any:
    """A progress bar on stderr named ``label`` (a path's file name), counting ``unit``\\ s,
    erased when closed; a :class:`NoBar` when no bar is :func:`wanted`. ``options`` go to
    tqdm (``dynamic_ncols``, ``smoothing``)."""
    if not wanted(show):
        return NoBar(iterable, total)
    from tqdm import tqdm

    name = Path(label).name if label and ("/" in label or "\\" in label) else label
    return tqdm(iterable, total=total, desc=name or f"{unit}s", unit=unit, file=sys.stderr,
                leave=False, **options)


def _drawn() -> bool:
    """Whether a tqdm bar is open (tqdm imported by :func:`bar` and a bar not closed)."""
    bars = getattr(getattr(sys.modules.get("tqdm"), "tqdm", None), "_instances", None)
    return bool(bars)


def line_start() -> str:
    """What takes a message off a progress bar's line: nothing when no bar is drawn; on a
    terminal a carriage return and erase-line (tqdm redraws the bar at its next update),
    elsewhere (a log file, with ``--progress``) a newline after the bar's last text."""
    if not _drawn():
        return ""
    return "\r\x1b[K" if on_terminal() else "\n"


def close_bars() -> None:
    """Close every open bar (each erases itself): before a command's last message (an
    error, ``interrupted``), so that nothing redraws a bar after it."""
    if not _drawn():
        return
    from tqdm import tqdm

    for open_bar in list(tqdm._instances):
        open_bar.close()
