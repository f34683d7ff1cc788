"""Task phases as a feed of changes in time order, for the online core.

A :class:`PhaseFeed` holds phase changes ``(t, phase)`` (seconds; ``phase = None`` = no
phase): from intervals given up front, pushed by the program (:meth:`PhaseFeed.push`, e.g.
by a ROS subscriber, or by the reader of a text stream,
:func:`withme.io.phasestream.feed_from_stream`, the ``--phases -`` protocol of ``withme
track``). The core asks it, before each frame at time ``t``, which changes are
:meth:`~PhaseFeed.due`. No I/O here.
"""

from __future__ import annotations

import bisect
import math
import queue
import threading
import warnings
from collections.abc import Iterable, Sequence

from withme.errors import WithmeError, WithmeWarning

#: A phase change: (time in seconds or ``None`` = now, phase or ``None`` = no phase).
PhaseEvent = tuple[float | None, str | None]


class PhaseFeed:
    """Phase changes in time order: from intervals, or pushed (by a program, or by the reader
    of a stream of lines, :func:`withme.io.phasestream.feed_from_stream`).

    :meth:`due` gives the changes to apply before the sample at time ``t``. Thread-safe for
    :meth:`push` (a queue): another thread may push while the core runs.
    """

    def __init__(self, events: Iterable[tuple[float, str | None]] = ()) -> None:
        self._timed: list[tuple[float, str | None]] = sorted(events, key=lambda e: e[0])
        self._k = 0
        self._live: queue.Queue[PhaseEvent | WithmeError] = queue.Queue()
        self.thread: threading.Thread | None = None  # the reader of a stream, if any

    @classmethod
    def from_intervals(cls, intervals: Sequence[tuple[float, float, str]]) -> PhaseFeed:
        """Phases ``[start, end)`` (seconds): a change at each start, and an end unless
        another phase starts there."""
        events: list[tuple[float, int, str | None]] = []
        for start, end, phase in intervals:
            events.append((end, 0, None))
            events.append((start, 1, phase))
        events.sort(key=lambda e: (e[0], e[1]))
        return cls((t, p) for t, _, p in events)

    def push(self, phase: str | None, t: float | None = None) -> None:
        """A phase change at ``t`` (seconds; ``None`` = from the next frame on)."""
        self._live.put((t, phase))

    def push_error(self, error: WithmeError) -> None:
        """A malformed change from a live source: :meth:`due` warns and ignores it."""
        self._live.put(error)

    @property
    def next_time(self) -> float:
        """The time (s) of the next timed change that :meth:`due` has not given yet
        (``inf``: none); changes pushed live and not yet seen by :meth:`due` aside."""
        return self._timed[self._k][0] if self._k < len(self._timed) else math.inf

    def due(self, t: float) -> list[tuple[float, str | None]]:
        """Changes at or before ``t`` (seconds), in time order. A live change without a time
        happens at ``t``; one with a later time waits for it."""
        now: list[tuple[float, str | None]] = []
        while True:
            try:
                item = self._live.get_nowait()
            except queue.Empty:
                break
            if isinstance(item, WithmeError):
                warnings.warn(f"ignored phase change: {item}", WithmeWarning, stacklevel=3)
                continue
            when, phase = item
            if when is None:
                now.append((t, phase))
            else:
                bisect.insort(self._timed, (when, phase), lo=self._k, key=lambda e: e[0])
        out: list[tuple[float, str | None]] = []
        while self._k < len(self._timed) and self._timed[self._k][0] <= t:
            out.append(self._timed[self._k])
            self._k += 1
        return out + now
