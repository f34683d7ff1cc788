"""BORIS's tabular event export as a coding: state events per subject, one row per event.

BORIS (Friard & Gamba 2016) exports an observation's events as CSV or TSV ("Export events
> Tabular events"). withme reads the header row that names ``Time``, ``Subject`` and
``Behavior``, and the column with ``START``/``STOP`` (``Status`` in BORIS 7, ``Behavior
type`` in BORIS 8); rows above the header (older versions write the observation's metadata
there) are skipped. Times are seconds from the start of the media. Each subject's state
events pair up in order: a ``START`` of a behaviour opens an interval that the next
``STOP`` of the same behaviour closes; ``POINT`` events have no duration and are ignored.
The behaviour is the label, read with the study configuration like an ELAN annotation.

Nothing is dropped without a word: a STOP before its START (a typo such as ``88.90`` for
``8.890``) is an error naming both lines, a zero-length interval (START and STOP at the
same time) is left out with a warning, and a file with no state event is an error. Times
are ASCII decimals (no ``1_0``, no digits of other scripts) from 0 to
:data:`~withme.data.timeline.MAX_SESSION` (7 days, as every other reader): a larger one is
refused with its line (``1e308`` would otherwise be a look lasting to the session's end).
"""

from __future__ import annotations

import itertools
import math
import warnings
from pathlib import Path

from withme.data.timeline import MAX_SESSION
from withme.errors import InputFileError, WithmeWarning, collect, shorten
from withme.io.elan import Annotation
from withme.io.files import RowTally, parse_csv, parse_seconds, read_text

REQUIRED = ("Time", "Subject", "Behavior")
STATUS_COLUMNS = ("Status", "Behavior type")


def read_boris(path: str | Path) -> dict[str, list[Annotation]]:
    """Subject -> sorted ``(start_s, end_s, behaviour)`` intervals of its state events.

    A START without its STOP (or a STOP without a START), a time that is not a finite
    number from 0 to :data:`~withme.data.timeline.MAX_SESSION` s, and overlapping intervals
    of one subject are errors naming the file and line; every problem of the file is
    reported at once.
    """
    p = Path(path)
    text = read_text(p, "BORIS export")
    delimiter = "\t" if p.suffix.lower() == ".tsv" or "\t" in text.split("\n", 1)[0] else ","
    rows = parse_csv(text, p, delimiter)
    header_at = next((i for i, row in enumerate(rows)
                      if all(c in [x.strip() for x in row] for c in REQUIRED)), None)
    if header_at is None:
        raise InputFileError(
            f"{p}: not a BORIS tabular event export (no header row with {', '.join(REQUIRED)})."
        )
    header = [x.strip() for x in rows[header_at]]
    status_col = next((c for c in STATUS_COLUMNS if c in header), None)
    if status_col is None:
        raise InputFileError(
            f"{p}:{header_at + 1}: no 'Status' (or 'Behavior type') column with START/STOP."
        )
    col = {name: header.index(name) for name in (*REQUIRED, status_col)}
    problems: list[str] = []
    open_at: dict[tuple[str, str], tuple[float, int]] = {}
    #: events whose START had a time refused (its STOP is not a second problem)
    refused: set[tuple[str, str]] = set()
    out: dict[str, list[tuple[float, float, str, int]]] = {}
    empty: list[str] = []
    events = 0
    points = RowTally(p, "BORIS export")
    for lineno, row in enumerate(rows[header_at + 1 :], start=header_at + 2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) < len(header):
            problems.append(f"{p}:{lineno}: expected {len(header)} fields, got {len(row)}")
            continue
        status = row[col[status_col]].strip().upper()
        subject, behavior = row[col["Subject"]].strip(), row[col["Behavior"]].strip()
        key = (subject, behavior)
        t = parse_seconds(row[col["Time"]])
        bad_time = None
        if not math.isfinite(t) or t < 0:
            bad_time = f"time {row[col['Time']]!r} is not a time in seconds"
        elif t > MAX_SESSION:
            bad_time = (f"time {t} s is beyond {MAX_SESSION:.0f} s (7 days): seconds from the "
                        "start of the media are expected")
        if bad_time is not None:
            problems.append(f"{p}:{lineno}: {bad_time}")
            # one problem per bad time: its event's other end is not reported again
            if status == "START":
                refused.add(key)
            elif status == "STOP":
                open_at.pop(key, None)
            continue
        events += status in ("START", "STOP")
        if status == "START":
            if key in open_at:
                problems.append(f"{p}:{lineno}: START of {behavior!r} ({subject}) at {t} s, "
                                f"but the START at line {open_at[key][1]} has no STOP yet")
                continue
            open_at[key] = (t, lineno)
        elif status == "STOP":
            if key not in open_at and key in refused:
                refused.discard(key)  # the STOP of a START whose time was refused
                continue
            if key not in open_at:
                problems.append(f"{p}:{lineno}: STOP of {behavior!r} ({subject}) at {t} s "
                                "without a START")
                continue
            t0, line0 = open_at.pop(key)
            if t > t0:
                out.setdefault(subject, []).append((t0, t, behavior, line0))
            elif t < t0:
                problems.append(f"{p}:{lineno}: STOP of {shorten(behavior)} ({subject}) at "
                                f"{t} s comes before its START at {t0} s (line {line0})")
            else:
                empty.append(f"line {line0}-{lineno} ({shorten(behavior)} at {t} s)")
        elif status == "POINT":
            points.drop("POINT events (no duration: the state coding has none)", lineno)
        else:
            problems.append(f"{p}:{lineno}: expected START, STOP or POINT in {status_col!r}, "
                            f"got {row[col[status_col]]!r}")
    for (subject, behavior), (t0, line0) in open_at.items():
        problems.append(f"{p}:{line0}: START of {behavior!r} ({subject}) at {t0} s has no STOP")
    result: dict[str, list[Annotation]] = {}
    for subject, items in out.items():
        items.sort()
        for a, b in itertools.pairwise(items):
            if b[0] < a[1]:
                problems.append(f"{p}:{b[3]}: {b[2]!r} ({subject}) from {b[0]} s overlaps "
                                f"{a[2]!r} (line {a[3]}, until {a[1]} s)")
        result[subject] = [(a, b, label) for a, b, label, _ in items]
    if problems:
        raise collect(
            sorted(problems, key=_line_of), f"Invalid BORIS export {p}", kind=InputFileError
        )
    if not events:
        raise InputFileError(
            f"{p}: no START or STOP event after the header (line "
            f"{header_at + 1}): the export holds no coding."
        )
    points.keep(events)
    points.report()
    if empty:
        shown = ", ".join(empty[:5]) + (f" and {len(empty) - 5} more" if len(empty) > 5 else "")
        warnings.warn(f"{p}: {len(empty)} state event(s) of no duration left out: {shown}",
                      WithmeWarning, stacklevel=2)
    return result


def _line_of(problem: str) -> int:
    head = problem.split(": ", 1)[0]
    tail = head.rsplit(":", 1)[-1]
    return int(tail) if tail.isdigit() else 0
