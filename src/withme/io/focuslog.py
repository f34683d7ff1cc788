"""withme's own focus log: CSV with the header ``t,targets``.

``t`` is in seconds; ``targets`` lists the targets in focus separated by ``|``; an empty
field means *other* (an estimate, no target) and ``?`` means *unknown* (no estimate).
This is what ``withme track`` writes, one row per frame, and ``withme analyze`` reads.
"""

from __future__ import annotations

import csv
import math
import time
from collections.abc import Iterable
from pathlib import Path
from typing import IO

import numpy as np

from withme.config import StudyConfig
from withme.errors import WithmeError, collect
from withme.io.files import ClosingWriter, read_text
from withme.io.robotlog import report_unknown_labels
from withme.timeline import MAX_SESSION, UNKNOWN, FocusTimeline

HEADER = ("t", "targets")
UNKNOWN_TEXT = "?"
SEPARATOR = "|"


def format_targets(targets: Iterable[str] | None) -> str:
    """The ``targets`` field for a set of names (``None`` = unknown)."""
    if targets is None:
        return UNKNOWN_TEXT
    return SEPARATOR.join(targets)


def read_focus_log(
    path: str | Path,
    config: StudyConfig,
    max_hold: float = 0.5,
    strict: bool = False,
) -> FocusTimeline:
    """Read a focus log onto the grid of ``config.tick`` s from 0 to the last sample.

    Samples are held (see :meth:`FocusTimeline.from_samples`) for at most ``max_hold``
    seconds. Names are target names or labels of the configuration. A row that is not
    ``t,targets`` with a finite ``t``, or a time going back, is an error (``file:line``);
    unknown names warn (counted as unknown) or, with ``strict``, are errors.
    """
    p = Path(path)
    rows = list(csv.reader(read_text(p, "Focus log").splitlines()))
    if not rows:
        raise WithmeError(f"{p}: the focus log is empty.")
    if tuple(c.strip() for c in rows[0][:2]) != HEADER:
        raise WithmeError(f"{p}:1: expected the header 't,targets', got {','.join(rows[0])!r}.")
    times: list[float] = []
    codes: list[int] = []
    problems: list[str] = []
    unknown: dict[str, int] = {}
    first_line: dict[str, int] = {}
    for lineno, row in enumerate(rows[1:], start=2):
        if not row or (len(row) == 1 and not row[0].strip()):
            continue
        try:
            t = float(row[0])
        except ValueError:
            t = math.nan
        if len(row) != 2 or not math.isfinite(t):
            problems.append(f"{p}:{lineno}: expected 't,targets' with t in seconds, got {row!r}")
            continue
        if times and t < times[-1]:
            problems.append(f"{p}:{lineno}: time {t} s comes after {times[-1]} s")
            continue
        if abs(t) > MAX_SESSION:
            problems.append(f"{p}:{lineno}: time {t} s is beyond {MAX_SESSION:.0f} s (7 days): "
                            "seconds since the start of the session are expected")
            continue
        field = row[1].strip()
        code = 0
        if field == UNKNOWN_TEXT:
            code = UNKNOWN
        elif field:
            for name in (s.strip() for s in field.split(SEPARATOR)):
                if not config.knows(name):
                    unknown[name] = unknown.get(name, 0) + 1
                    first_line.setdefault(name, lineno)
                    code = UNKNOWN  # a sample we cannot interpret is no estimate
                    break
                name_code = config.code(name)
                if name_code == UNKNOWN:
                    code = UNKNOWN
                    break
                code |= name_code
        times.append(t)
        codes.append(code)
    if problems:
        raise collect(problems, f"Malformed focus log {p}")
    if not times:
        raise WithmeError(f"{p}: the focus log has a header but no samples.")
    if unknown:
        report_unknown_labels(unknown, str(p), strict, first_line)
    dt = config.tick
    n = math.floor(times[-1] / dt + 1e-6) + 1
    if n <= 0:
        raise WithmeError(f"{p}: every sample is before time 0 (last at {times[-1]} s).")
    return FocusTimeline.from_samples(
        np.asarray(times), np.asarray(codes), config.targets, n, dt, 0.0, max_hold
    )


class FocusLogWriter(ClosingWriter):
    """Append ``t,targets`` rows to a focus log, flushed to the OS at every row.

    A killed process therefore loses nothing that was written. Use as a context manager.
    """

    def __init__(self, path: str | Path, flush_every: float = 0.0) -> None:
        self.path = Path(path)
        self.flush_every = float(flush_every)
        self._file: IO[str] = self.path.open("w", encoding="utf-8", newline="")
        self._writer = csv.writer(self._file, lineterminator="\n")
        self._writer.writerow(HEADER)
        self._file.flush()
        self._last_flush = time.monotonic()

    def write(self, t: float, targets: Iterable[str] | None) -> None:
        """One sample: time in seconds, target names in focus (``None`` = unknown)."""
        self._writer.writerow((f"{t:.4f}", format_targets(targets)))
        now = time.monotonic()
        if now - self._last_flush >= self.flush_every:
            self._file.flush()
            self._last_flush = now

    def close(self) -> None:
        if not self._file.closed:
            self._file.flush()
            self._file.close()


def write_focus_log(path: str | Path, focus: FocusTimeline) -> Path:
    """Write a timeline as a focus log, one row per change of focus (and the last tick)."""
    with FocusLogWriter(path) as writer:
        times = focus.times
        prev = None
        for i, code in enumerate(focus.codes):
            c = int(code)
            if c != prev or i == len(focus) - 1:
                writer.write(float(times[i]), focus.names(c))
                prev = c
    return Path(path)

