"""Task phases as CSV: header ``start,end,phase``, times in seconds, half-open ``[start, end)``.

A row with the phase ``-`` (``12.0000,30.0000,-``; withme 0.1 wrote an empty cell, read
too) is *known time without a phase*: no
phase was active, nothing is expected (as ``withme track`` writes the time before the
first live phase and between phases). It counts towards what the file covers (the
coverage check of :mod:`withme.io.session`), unlike time the file does not mention.
"""

from __future__ import annotations

import csv
import itertools
import math
from collections.abc import Sequence
from pathlib import Path

from withme.data.cells import phase_cell, read_phase_cell
from withme.data.timeline import MAX_SESSION
from withme.errors import InputFileError, collect, shorten
from withme.io.files import parse_seconds, read_csv

HEADER = ("start", "end", "phase")


def read_phases_csv(path: str | Path) -> list[tuple[float, float, str]]:
    """Phase intervals, sorted; malformed rows and overlaps are errors (``file:line``).

    Rows without a phase (known time without a phase) are left out: see
    :func:`read_phase_rows` for every row."""
    return [row for row in read_phase_rows(path) if row[2]]


def read_phase_rows(path: str | Path) -> list[tuple[float, float, str]]:
    """Every row of a phase file, sorted, the phase ``""`` where the file says that no
    phase was active; malformed rows and overlaps (with or without a phase) are errors."""
    p = Path(path)
    rows = read_csv(p, "Phase file")
    if not rows:
        raise InputFileError(f"{p}: the phase file is empty.")
    if tuple(c.strip() for c in rows[0]) != HEADER:
        raise InputFileError(f"{p}:1: expected the header 'start,end,phase', got {rows[0]!r}.")
    problems: list[str] = []
    out: list[tuple[float, float, str, int]] = []
    for lineno, row in enumerate(rows[1:], start=2):
        if not row or (len(row) == 1 and not row[0].strip()):
            continue
        # ASCII decimals only (no '1_0', no other scripts' digits), within a session
        start, end = (parse_seconds(row[k]) if len(row) > k else math.nan for k in (0, 1))
        if len(row) != 3 or not (math.isfinite(start) and math.isfinite(end)):
            problems.append(f"{p}:{lineno}: expected 'start,end,phase' in seconds (an empty "
                            f"phase for time without a phase), got {shorten(str(row))}")
            continue
        if max(abs(start), abs(end)) > MAX_SESSION:
            problems.append(f"{p}:{lineno}: {_what(read_phase_cell(row[2]))} at {start}-{end} s "
                            f"is beyond {MAX_SESSION:.0f} s (7 days): seconds from the session "
                            "start are expected")
            continue
        if end <= start:
            problems.append(f"{p}:{lineno}: {_what(read_phase_cell(row[2]))} ends ({end} s) "
                            "before it starts")
            continue
        out.append((start, end, read_phase_cell(row[2]), lineno))
    out.sort()
    for a, b in itertools.pairwise(out):
        if b[0] < a[1]:
            problems.append(
                f"{p}:{b[3]}: {_what(b[2])} starting at {b[0]} s overlaps "
                f"{repr(a[2]) if a[2] else 'the time without a phase'} "
                f"(line {a[3]}, until {a[1]} s)"
            )
    if problems:
        raise collect(problems, f"Invalid phase file {p}", kind=InputFileError)
    return [(s, e, ph) for s, e, ph, _ in out]


def _what(phase: str) -> str:
    return f"phase {shorten(phase)}" if phase else "the time without a phase"


def write_phases_csv(path: str | Path, phases: Sequence[tuple[float, float, str]]) -> Path:
    """Write ``start,end,phase`` rows (4 decimals); a phase ``""`` is time without a phase
    (written ``-``)."""
    p = Path(path)
    from withme.io.files import atomic_open

    with atomic_open(p, "phase file") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(HEADER)
        for start, end, phase in phases:
            w.writerow((f"{start:.4f}", f"{end:.4f}", phase_cell(phase)))
    return p
