"""withme's own focus log: CSV with the header ``t,person,role,targets`` (or, as withme
wrote it before the ``role`` column, ``t,person,targets``; or ``t,targets``).

A trailing ``probabilities`` column (withme 0.1's packed probabilities, see
:mod:`withme.io.tracklogs`) is allowed and not read.

``t`` is in seconds; ``targets`` lists the targets in focus separated by ``|``; ``other``
(or, as withme 0.1 wrote it, an empty field) means *other* (an estimate, no target) and
``?`` means *unknown* (no estimate). A person is read under the name the analyses give
them (:func:`withme.data.cells.subject_name`): their role where the row has one, else their
key ``person_<id>``; the older form named them so already.
This is what ``withme track`` writes, one row per frame, and ``withme analyze`` reads.
"""

from __future__ import annotations

import csv
import math
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import IO

import numpy as np

from withme.data.cells import (
    OTHER_TEXT,
    TARGET_SEPARATOR,
    UNKNOWN_TEXT,
    format_targets,
    key_and_role,
    read_role_cell,
    subject_name,
)
from withme.data.config import StudyConfig
from withme.data.session import ONE_PERSON
from withme.data.timeline import MAX_SESSION, UNKNOWN, FocusTimeline
from withme.defaults import MAX_HOLD
from withme.errors import InputFileError, collect, shorten
from withme.io.files import ClosingWriter, check_grid, parse_csv, parse_seconds
from withme.io.robotlog import report_unknown_labels
from withme.io.tracklogs import read_log_text

HEADER = ("t", "targets")


#: Header of the per-person focus log (``withme track`` since 0.2).
PERSON_HEADER = ("t", "person", "targets")
#: Header of the per-person focus log with the person's role (the form written now).
ROLE_HEADER = ("t", "person", "role", "targets")


def _is_person_name(name: str, persons: set[str]) -> bool:
    return name in persons or (name.startswith("person_") and name[7:].isdigit())


def _code_of_field(field: str, config: StudyConfig, persons: set[str]) -> tuple[int, str | None]:
    """The focus code of a ``targets`` cell, and the first name the configuration does not
    know (then the code is ``UNKNOWN``: a sample we cannot interpret is no estimate)."""
    if field == UNKNOWN_TEXT:
        return UNKNOWN, None
    if field == OTHER_TEXT:
        return 0, None
    code = 0
    for name in (s.strip() for s in field.split(TARGET_SEPARATOR)) if field else ():
        if not config.knows(name):
            if _is_person_name(name, persons):
                continue  # a person outside the study's targets: other
            return UNKNOWN, name
        name_code = config.code(name)
        if name_code == UNKNOWN:
            return UNKNOWN, None
        code |= name_code
    return code, None


def read_person_focus(
    path: str | Path,
    config: StudyConfig,
    max_hold: float = MAX_HOLD,
    strict: bool = False,
    one_person: str = ONE_PERSON,
) -> dict[str, FocusTimeline]:
    """Read a focus log, one timeline per person, all on one grid of ``config.tick`` s from
    0 to the last sample of any person (see :func:`read_person_focus_span`)."""
    return read_person_focus_span(path, config, max_hold, strict, one_person)[0]


def read_person_focus_span(
    path: str | Path,
    config: StudyConfig,
    max_hold: float = MAX_HOLD,
    strict: bool = False,
    one_person: str = ONE_PERSON,
    keys: dict[str, tuple[str, str | None]] | None = None,
    key_of: Mapping[str, str] | None = None,
) -> tuple[dict[str, FocusTimeline], float]:
    """Read a focus log: one timeline per person, all on one grid of ``config.tick`` s from
    0 to the last sample of any person, and the time of its first row (seconds; a ``?``
    row counts: the log says the focus was unknown then, as ``withme track`` writes for a
    person not in view since the run began).

    Two formats: ``t,person,targets`` (one row per frame per person in view, ``?`` rows
    while a known person is out of view) and the one-person ``t,targets`` (read as the one
    person ``one_person``). Per person, samples are held (see
    :meth:`FocusTimeline.from_samples`) for at most ``max_hold`` seconds (by default
    :data:`withme.data.timeline.MAX_HOLD`, the tracker's and the online W's hold). Names are target
    names or labels of the configuration; another person the configuration does not name
    as a target (a person of the file, or ``person_<id>``) is *other* for the analysis (an
    estimate, no study target). A malformed row, a non-finite ``t``, or a person's time
    going back is an error (``file:line``, every one at once); unknown names warn (counted
    as unknown) or, with ``strict``, are errors.

    ``keys``, when given, receives each person's key ``person_<id>`` and role (``None``:
    none) under the name the timelines have (:func:`withme.data.cells.subject_name`): from
    the ``role`` column, or, in the form before it, a role's key from ``key_of`` (the names
    of the folder's ``session.json``, :func:`withme.io.record.keys_of_names`). A one-person
    ``t,targets`` log gives none.
    """
    p = Path(path)
    rows = parse_csv(read_log_text(p, "Focus log"), p)
    if not rows:
        raise InputFileError(f"{p}: the focus log is empty.")
    head = tuple(c.strip() for c in rows[0])
    col_role = None
    if head == ROLE_HEADER:
        width, col_role, col_targets = 4, 2, 3
    elif head[:3] == PERSON_HEADER and head[3:] in ((), ("probabilities",)):
        width = len(head)  # the probabilities of the probabilistic attention model: not read
        col_targets = 2
    elif head[:2] == HEADER and len(head) == 2:
        width, col_targets = 2, 1
    else:
        raise InputFileError(
            f"{p}:1: expected the header 't,person,role,targets', 't,person,targets' or "
            f"'t,targets', got {','.join(rows[0])!r}."
        )

    def person_of(row: list[str]) -> str:
        """The person of a row (of the right width), under the analyses' name."""
        key = row[1].strip()
        return key if col_role is None or not key else subject_name(
            key, read_role_cell(row[col_role]))

    persons = {row[1].strip() for row in rows[1:] if width >= 3 and len(row) == width}
    if col_role is not None:
        pairs = {(row[1].strip(), read_role_cell(row[col_role])) for row in rows[1:]
                 if len(row) == width and row[1].strip()}
        named = {subject_name(key, role): (key, role) for key, role in sorted(
            pairs, key=lambda pair: (pair[0], pair[1] or ""))}
    else:
        named = {name: key_and_role(name, key_of or {}) for name in persons if name}
    persons |= set(named)
    if keys is not None and width >= 3:
        keys.update(named)
    samples: dict[str, tuple[list[float], list[int]]] = {}
    problems: list[str] = []
    unknown: dict[str, int] = {}
    first_line: dict[str, int] = {}
    codes_of: dict[str, int] = {}
    expected_row = "'" + ",".join(head) + "'"
    for lineno, row in enumerate(rows[1:], start=2):
        if not row or (len(row) == 1 and not row[0].strip()):
            continue
        t = parse_seconds(row[0])  # ASCII decimal only: no '1_0', no other scripts' digits
        person = person_of(row) if width >= 3 and len(row) == width else one_person
        if len(row) != width or not math.isfinite(t) or not person:
            problems.append(f"{p}:{lineno}: expected {expected_row} with t in seconds, got "
                            f"{shorten(str(row))}")
            continue
        if abs(t) > MAX_SESSION:
            problems.append(f"{p}:{lineno}: time {t} s is beyond {MAX_SESSION:.0f} s (7 days): "
                            "seconds since the start of the session are expected")
            continue
        times, codes = samples.setdefault(person, ([], []))
        if times and t < times[-1]:
            who = f" for {person!r}" if width >= 3 else ""
            problems.append(f"{p}:{lineno}: time {t} s comes after {times[-1]} s{who}")
            continue
        field = row[col_targets].strip()
        code = codes_of.get(field)
        if code is None:
            code, bad = _code_of_field(field, config, persons)
            if bad is None:
                codes_of[field] = code
            else:
                unknown[bad] = unknown.get(bad, 0) + 1
                first_line.setdefault(bad, lineno)
        times.append(t)
        codes.append(code)
    if problems:
        raise collect(problems, f"Malformed focus log {p}", kind=InputFileError)
    if not samples:
        raise InputFileError(f"{p}: the focus log has a header but no samples.")
    if unknown:
        report_unknown_labels(unknown, str(p), strict, first_line)
    dt = config.tick
    last = max(times[-1] for times, _ in samples.values())
    n = math.floor(last / dt + 1e-6) + 1
    if n <= 0:
        raise InputFileError(f"{p}: every sample is before time 0 (last at {last} s).")
    check_grid(n, dt, str(p))
    first = min(times[0] for times, _ in samples.values())
    return {
        person: FocusTimeline.from_samples(
            np.asarray(times), np.asarray(codes), config.targets, n, dt, 0.0, max_hold
        )
        for person, (times, codes) in samples.items()
    }, first


def read_focus_log(
    path: str | Path,
    config: StudyConfig,
    max_hold: float = MAX_HOLD,
    strict: bool = False,
) -> FocusTimeline:
    """Read a one-person focus log (``t,targets``, or ``t,person,targets`` with one person)
    onto the grid of ``config.tick`` s from 0 to the last sample; see
    :func:`read_person_focus`, which reads logs of several persons."""
    people = read_person_focus(path, config, max_hold, strict)
    if len(people) > 1:
        raise InputFileError(
            f"{path}: the focus log holds {len(people)} persons "
            f"({', '.join(people)}); read it with read_person_focus."
        )
    return next(iter(people.values()))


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

