"""Reading a table of head poses: withme's ``pose.csv`` or an OpenFace 2.x CSV.

withme's ``pose.csv`` (``withme pose``, ``withme track``): ``source,frame,t,face,yaw,pitch,
roll,x,y,z,quality`` (angles in degrees, AFLW2000-3D signs; x, y, z the sellion in the
optical frame, metres), with an optional ``person`` column (``withme track``): the person id
of each row is ``person`` when present (``person_<id>``, or the bare id withme 0.1 wrote),
else ``face``. OpenFace: :mod:`withme.io.openface`.

Checked, every problem at once with its ``file:line``: the header (missing columns),
numbers, times going back, and duplicate (frame, person) rows.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from withme._moved import renamed
from withme.data.poses import PoseTable
from withme.errors import InputFileError, collect
from withme.geometry.transforms import rotations_from_aflw_angles
from withme.io.files import parse_csv
from withme.io.openface import REQUIRED as OPENFACE_REQUIRED
from withme.io.openface import is_openface, openface_table, read_openface_rows, report_untracked
from withme.io.tracklogs import read_log_text

WITHME_REQUIRED = ("frame", "t", "face", "yaw", "pitch", "roll", "x", "y", "z")


def read_pose_table(path: str | Path) -> PoseTable:
    """The head poses of a ``pose.csv`` or an OpenFace 2.x CSV (sniffed from the header)."""
    p = Path(path)
    text = read_log_text(p, "Pose table")
    fast = _fast_table(text, str(p))
    if fast is not None:
        return fast
    rows = parse_csv(text, p)
    if not rows:
        raise InputFileError(f"{p}: the pose table is empty.")
    if is_openface(rows[0]):
        table, problems = read_openface_rows(rows, str(p))
    else:
        table, problems = _read_withme(rows, str(p))
    problems = sorted(problems + table_problems(table), key=_line_key)
    if problems:
        raise collect(problems, f"Invalid pose table {p}", kind=InputFileError)
    return table


def _fast_table(text: str, source: str) -> PoseTable | None:
    """The whole table parsed by pandas' C reader, when it is clean: every row complete and
    numeric, no blank line, in order. ``None`` otherwise (the row-by-row readers then name
    every problem with its line)."""
    import io

    import pandas as pd

    lines = text.splitlines()
    if len(lines) < 2 or any(not line.strip() for line in lines):
        return None
    header = [h.strip() for h in lines[0].split(",")]
    openface = is_openface(header)
    if openface:
        if "face_id" not in header:
            return None
        names: tuple[str, ...] = OPENFACE_REQUIRED
    else:
        names = ("frame", "person" if "person" in header else "face", *WITHME_REQUIRED[1:3],
                 *WITHME_REQUIRED[4:])
        names = ("frame", names[1], "t", "yaw", "pitch", "roll", "x", "y", "z")
    if any(c not in header for c in names) or len(set(header)) != len(header):
        return None
    try:
        df = pd.read_csv(io.StringIO(text), skipinitialspace=True, usecols=list(names),
                         dtype={n: np.float64 for n in names if n != "person"},
                         converters={"person": _person_number} if "person" in names else None,
                         engine="c")
    except (ValueError, pd.errors.ParserError):
        return None
    if len(df) != len(lines) - 1:
        return None
    a = df[list(names)].to_numpy(dtype=np.float64)
    if not np.isfinite(a).all() or np.any(np.abs(a[:, :2]) > 2**53):  # ids beyond int64
        return None
    line_numbers = np.arange(2, len(lines) + 1, dtype=np.int64)
    if openface:
        table = openface_table(a, line_numbers, source)
    else:
        if np.any(a[:, :2] != np.round(a[:, :2])):
            return None
        table = _table(a, line_numbers, source)
    if table_problems(table):
        return None
    if openface:
        report_untracked(a, line_numbers, source)
    return table


def _person_number(cell: str) -> float:
    """The id of a ``person`` cell (``person_<id>`` or a bare id) as a float, NaN if none."""
    from withme.data.cells import person_id

    try:
        return float(person_id(cell))
    except (ValueError, OverflowError):  # not an id, or one beyond a float (1e400 digits)
        return math.nan


def _person_ids(rows: list[list[str]], k: int) -> None:
    """Replace the ``person_<id>`` cells of column ``k`` by their bare ids, in place."""
    from withme.data.cells import PERSON_PREFIX

    for r in rows[1:]:
        if len(r) > k and r[k].strip().startswith(PERSON_PREFIX):
            r[k] = r[k].strip()[len(PERSON_PREFIX):]


def _line_key(problem: str) -> int:
    """The line number in ``file:line: ...`` (for sorting the problems)."""
    try:
        return int(problem.split(": ", 1)[0].rsplit(":", 1)[1])
    except (IndexError, ValueError):
        return 0


def _read_withme(rows: list[list[str]], source: str) -> tuple[PoseTable, list[str]]:
    header = [h.strip() for h in rows[0]]
    col = {name: k for k, name in enumerate(header)}
    missing = [c for c in WITHME_REQUIRED if c not in col]
    if missing:
        raise InputFileError(
            f"{source}:1: a pose table needs the columns {', '.join(WITHME_REQUIRED)} "
            f"(missing: {', '.join(missing)}); got {','.join(header)!r}. OpenFace CSVs are "
            "recognised by their pose_Rx column."
        )
    id_col = "person" if "person" in col else "face"
    if id_col == "person":
        _person_ids(rows, col["person"])
    names = ("frame", id_col, "t", "yaw", "pitch", "roll", "x", "y", "z")
    idx = [col[c] for c in names]
    width = len(header)
    fast = _fast(rows, idx, width)
    if fast is not None:  # every row well formed: numpy parses the columns at once
        a, line_numbers = fast
        return _table(a, line_numbers, source), []
    problems: list[str] = []
    values: list[list[float]] = []
    lines: list[int] = []
    for lineno, row in enumerate(rows[1:], start=2):
        if not row or (len(row) == 1 and not row[0].strip()):
            continue
        if len(row) != width:
            problems.append(f"{source}:{lineno}: expected {width} fields, got {len(row)}")
            continue
        v: list[float] = []
        bad: list[str] = []
        for name, k in zip(names, idx, strict=True):
            try:
                x = float(row[k])
            except ValueError:
                bad.append(name)
                continue
            if not math.isfinite(x):
                bad.append(name)
            v.append(x)
        if bad:
            problems.append(f"{source}:{lineno}: not a finite number in {', '.join(bad)}: "
                            f"{', '.join(repr(row[col[b]]) for b in bad)}")
            continue
        if v[0] != int(v[0]) or v[1] != int(v[1]) or max(abs(v[0]), abs(v[1])) > 2**53:
            problems.append(f"{source}:{lineno}: frame and {id_col} must be integers (at most "
                            "2**53)")
            continue
        values.append(v)
        lines.append(lineno)
    a = np.asarray(values, dtype=np.float64).reshape(-1, len(names))
    return _table(a, np.asarray(lines, dtype=np.int64), source), problems


def _table(a: np.ndarray, lines: np.ndarray, source: str) -> PoseTable:
    """Columns frame, id, t, yaw, pitch, roll, x, y, z -> a table."""
    return PoseTable(
        frame=a[:, 0].astype(np.int64),
        t=a[:, 2].copy(),
        person=a[:, 1].astype(np.int64),
        rotation=rotations_from_aflw_angles(a[:, 3], a[:, 4], a[:, 5]),
        translation=a[:, 6:9].copy(),
        lines=lines,
        source=source,
        kind="withme",
    )


def _fast(
    rows: list[list[str]], idx: list[int], width: int
) -> tuple[np.ndarray, np.ndarray] | None:
    """All the rows at once, when every one is complete and numeric (else ``None``: the
    row-by-row reader then names the problems)."""
    body = [(k, r) for k, r in enumerate(rows[1:], start=2)
            if r and not (len(r) == 1 and not r[0].strip())]
    if not body or any(len(r) != width for _, r in body):
        return None
    try:
        a = np.array([[r[i] for i in idx] for _, r in body], dtype=np.float64)
    except ValueError:
        return None
    if not np.isfinite(a).all() or np.any(a[:, :2] != np.round(a[:, :2])):
        return None
    if np.any(np.abs(a[:, :2]) > 2**53):  # ids beyond int64: the careful path says so
        return None
    return a, np.array([k for k, _ in body], dtype=np.int64)


def table_problems(table: PoseTable) -> list[str]:
    """Every problem of a parsed table: its order (:func:`order_problems`) and its values
    (:func:`value_problems`)."""
    return order_problems(table) + value_problems(table)


#: Farthest a head may be from the camera (metres, along any axis): a larger position is
#: a corrupt row (its squares overflowed into NaN directions, found by the fuzz suite)
MAX_DISTANCE = 1000.0


def value_problems(table: PoseTable) -> list[str]:
    """Head positions beyond :data:`MAX_DISTANCE` of the camera, and times beyond
    :data:`~withme.data.timeline.MAX_SESSION` seconds either side of zero (a session is not
    longer than a week; -1e308 would overflow every tick grid): every one, with its line."""
    from withme.data.timeline import MAX_SESSION

    far = np.flatnonzero(np.any(np.abs(table.translation) > MAX_DISTANCE, axis=1))
    out = [f"{table.source}:{table.lines[i]}: head position "
           f"({', '.join(f'{v:.6g}' for v in table.translation[i])}) m is beyond "
           f"{MAX_DISTANCE:g} m of the camera" for i in far[:50]]
    late = np.flatnonzero(np.abs(table.t) > MAX_SESSION)
    out += [f"{table.source}:{table.lines[i]}: time {table.t[i]:.6g} s is more than "
            f"{MAX_SESSION:g} s (a week) from 0" for i in late[:50]]
    return out


def order_problems(table: PoseTable) -> list[str]:
    """Times must not go back, a frame's rows must be together at one time, and a
    (frame, person) pair must not repeat: every problem, with its line."""
    problems: list[str] = []
    src = table.source
    t, frame, person, lines = table.t, table.frame, table.person, table.lines
    back = np.flatnonzero(np.diff(t) < 0) + 1
    for i in back[:50]:
        problems.append(f"{src}:{lines[i]}: time {t[i]} s comes after {t[i - 1]} s "
                        f"(line {lines[i - 1]})")
    split = np.flatnonzero((np.diff(frame) == 0) & (np.diff(t) != 0)) + 1
    for i in split[:50]:
        problems.append(f"{src}:{lines[i]}: frame {frame[i]} at {t[i]} s, but at "
                        f"{t[i - 1]} s on line {lines[i - 1]}")
    order = np.lexsort((lines, person, frame))
    same = (np.diff(frame[order]) == 0) & (np.diff(person[order]) == 0)
    for k in np.flatnonzero(same)[:50]:
        first, again = order[k], order[k + 1]
        problems.append(f"{src}:{lines[again]}: frame {frame[again]} has person "
                        f"{person[again]} twice (also line {lines[first]})")
    return problems

# withme 0.1's names that moved to another module (withme._moved)
__getattr__ = renamed(__name__, {
    "euler_xyz": "withme.geometry.transforms:euler_xyz",
    "rotation_from_angles": "withme.geometry.transforms:rotations_from_aflw_angles",
})
