"""Focus tables and per-frame codings, as CSV.

A **focus table** is what ``withme attend`` and ``withme track`` write as ``focus.csv``:
the header ``t,person,role,targets`` (or the older ``t,person,targets``, which named a person
with a role by the role, or withme's older single-person ``t,targets``), ``t`` in
seconds, ``role`` ``-`` for none, ``targets`` the targets in focus joined by ``|``
(``other`` = *other*, ``?`` = *unknown*; an empty cell, as withme 0.1 wrote *other*, is
read as *other*). withme 0.1 also wrote a ``probabilities`` column: ``name=p`` pairs joined
by ``|`` with
:data:`NO_TARGET_KEY` (``none``) for *no target*, summing to 1 (empty when unknown or for
a model without probabilities), e.g. ``Robot=0.9120|person_2=0.0510|none=0.0370``; withme
now writes them to ``probabilities.csv`` (:mod:`withme.io.tracklogs`), and this reader
takes the old column too.

A **frame coding** is a manual coding, one row per frame and person: the header
``frame,t,person,vfoa`` (as in the shared vfoa_idiap recording), ``t`` in seconds and
``vfoa`` a label of the study configuration.

The readers only read: they return what the file says (times, names, raw labels) with
the line of each row; mapping labels to targets is the caller's job.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from withme.data.cells import (
    OTHER_TEXT,
    TARGET_SEPARATOR,
    UNKNOWN_TEXT,
    read_role_cell,
    subject_name,
)
from withme.data.timeline import MAX_SESSION
from withme.errors import InputFileError, collect
from withme.io.files import parse_csv, read_text
from withme.io.tracklogs import read_log_text

#: The key of the *no target* probability in the ``probabilities`` column.
NO_TARGET_KEY = "none"


def format_probabilities(probabilities: Mapping[str, float] | None) -> str:
    """The ``probabilities`` cell: ``name=p|...`` with 4 decimals (empty for ``None``)."""
    if not probabilities:
        return ""
    return TARGET_SEPARATOR.join(f"{name}={p:.4f}" for name, p in probabilities.items())


def parse_probabilities(text: str) -> dict[str, float] | None:
    """The mapping of a ``probabilities`` cell (``None`` when empty); ``ValueError`` if bad."""
    text = text.strip()
    if not text:
        return None
    out: dict[str, float] = {}
    for item in text.split(TARGET_SEPARATOR):
        name, sep, value = item.rpartition("=")
        p = float(value)
        if not sep or not name or not (0.0 <= p <= 1.0) or name in out:
            raise ValueError(item)
        out[name] = p
    return out


@dataclass(frozen=True)
class FocusRow:
    """One row of a focus table: ``person`` as written (the key ``person_<id>``; the role
    in the older form), ``role`` (``None``: none, or the older form), ``targets`` ``None``
    = unknown, ``()`` = other."""

    line: int
    t: float
    person: str
    targets: tuple[str, ...] | None
    probabilities: dict[str, float] | None
    role: str | None = None

    @property
    def subject(self) -> str:
        """The name the analyses give the row's person: the role, else the key."""
        return subject_name(self.person, self.role)


@dataclass(frozen=True)
class CodingRow:
    """One row of a frame coding."""

    line: int
    frame: int
    t: float
    person: str
    label: str


def _time(text: str) -> float:
    t = float(text)
    if not (math.isfinite(t) and 0 <= t <= MAX_SESSION):
        raise ValueError(text)
    return t


def _rows(path: Path, what: str, log: bool = False
          ) -> tuple[list[str], list[tuple[int, list[str]]]]:
    """The header and the non-empty rows (with their line numbers); ``log``: a log written
    row by row, whose half-written last line is left out (:func:`read_log_text`)."""
    text = read_log_text(path, what) if log else read_text(path, what)
    rows = parse_csv(text, path)
    if not rows:
        raise InputFileError(f"{path}: the {what.lower()} is empty.")
    header = [c.strip() for c in rows[0]]
    body = [(i, r) for i, r in enumerate(rows[1:], start=2) if any(c.strip() for c in r)]
    return header, body


def read_focus_table(path: str | Path) -> list[FocusRow]:
    """The rows of a focus table, in file order (every malformed row in one error)."""
    p = Path(path)
    header, body = _rows(p, "Focus table", log=True)
    if header[:2] == ["t", "targets"]:
        col_person = None
        col_targets = 1
    elif header[:3] == ["t", "person", "targets"]:
        col_person, col_targets = 1, 2
    elif header[:4] == ["t", "person", "role", "targets"]:
        col_person, col_targets = 1, 3
    else:
        raise InputFileError(
            f"{p}:1: expected the header 't,person,role,targets' (or 't,person,targets', "
            "'t,targets'), "
            f"got {','.join(header)!r}."
        )
    col_prob = header.index("probabilities") if "probabilities" in header else None
    out: list[FocusRow] = []
    problems: list[str] = []
    for line, r in body:
        if len(r) < len(header):
            problems.append(f"{p}:{line}: expected {len(header)} fields, got {len(r)}")
            continue
        try:
            t = _time(r[0])
        except ValueError:
            problems.append(f"{p}:{line}: 't' is not a time in seconds: {r[0]!r}")
            continue
        person = r[col_person].strip() if col_person is not None else ""
        cell = r[col_targets].strip()
        targets = None if cell == UNKNOWN_TEXT else () if cell == OTHER_TEXT else tuple(
            s.strip() for s in cell.split(TARGET_SEPARATOR) if s.strip())
        probs = None
        if col_prob is not None:
            try:
                probs = parse_probabilities(r[col_prob])
            except ValueError as exc:
                problems.append(f"{p}:{line}: bad probability {exc.args[0]!r} (expected "
                                "name=p with p in [0, 1])")
                continue
        role = read_role_cell(r[2]) if col_targets == 3 else None
        out.append(FocusRow(line, t, person, targets, probs, role))
    if problems:
        raise collect(problems, f"Focus table {p}", kind=InputFileError)
    return out


def read_frame_coding(path: str | Path) -> list[CodingRow]:
    """The rows of a per-frame coding ``frame,t,person,vfoa``, in file order."""
    p = Path(path)
    header, body = _rows(p, "Coding")
    if header[:4] != ["frame", "t", "person", "vfoa"]:
        raise InputFileError(
            f"{p}:1: expected the header 'frame,t,person,vfoa', got {','.join(header)!r}."
        )
    out: list[CodingRow] = []
    problems: list[str] = []
    for line, r in body:
        if len(r) < 4:
            problems.append(f"{p}:{line}: expected 4 fields, got {len(r)}")
            continue
        try:
            frame = int(r[0])
            t = _time(r[1])
        except ValueError:
            problems.append(f"{p}:{line}: expected a frame number and a time in seconds, got "
                            f"{r[0]!r}, {r[1]!r}")
            continue
        out.append(CodingRow(line, frame, t, r[2].strip(), r[3].strip()))
    if problems:
        raise collect(problems, f"Coding {p}", kind=InputFileError)
    return out
