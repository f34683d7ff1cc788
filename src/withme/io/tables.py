"""CSV tables written by ``withme analyze``: the study summary, per-session ticks, per-phase
measures and the robot-vs-coding confusion of focus labels.

Every cell has a value that CSV readers take as written (:mod:`withme.data.cells`): *other*
is ``other``, unknown focus ``?``, no expected target ``-``, no phase ``-``; undefined
numbers are empty (NaN). Focus cells list their targets in the configuration's order,
joined by ``|``.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

from withme.data.cells import NO_ROLE_TEXT
from withme.evaluation.study import (
    MEASURE_COLUMNS,
    SUMMARY_COLUMNS,
    SessionResult,
    StudySummary,
    tick_columns,
)
from withme.io.files import atomic_open


def _fmt(value: float) -> str:
    return "" if value is None or math.isnan(value) else f"{value:.6g}"


def write_summary(path: str | Path, summary: StudySummary) -> Path:
    """``summary.csv``: one row per session and person (key and role), columns
    :data:`withme.evaluation.study.SUMMARY_COLUMNS`; undefined values are empty. The study's mean
    and SD go to ``study.csv`` beside it (:func:`write_study`; withme 0.1 appended them
    here as rows ``mean,all`` and ``sd,all``)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(p, "summary table") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(SUMMARY_COLUMNS)
        for key, row in summary.rows.items():
            session, person, role = summary.people.get(key, (key, "", NO_ROLE_TEXT))
            w.writerow([session, person, role, *(_fmt(row[c]) for c in MEASURE_COLUMNS)])
    return p


#: The columns of ``study.csv``: the statistic (``mean``, ``sd``), then each measure.
STUDY_COLUMNS = ("statistic", *MEASURE_COLUMNS)


def write_study(path: str | Path, summary: StudySummary) -> Path:
    """``study.csv``: the mean and the SD over the sessions and persons of each measure of
    ``summary.csv`` (rows ``mean`` and ``sd``, columns :data:`STUDY_COLUMNS`)."""
    p = Path(path)
    with atomic_open(p, "study table") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(STUDY_COLUMNS)
        for name, row in (("mean", summary.mean), ("sd", summary.sd)):
            w.writerow([name, *(_fmt(row[c]) for c in MEASURE_COLUMNS)])
    return p


def write_ticks(path: str | Path, result: SessionResult) -> Path:
    """One row per tick: time, phase, expected targets, robot (raw and filtered), coding,
    and the Algorithm 1 indicators (``counted`` = in d_e, ``with_me`` = in d_w); ``agree``
    is 1, 0, or -1 where not compared. See :func:`withme.evaluation.study.tick_columns`."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    cols = tick_columns(result)
    names = list(cols)
    t = cols["t"]
    cols["t"] = [f"{v:.3f}" for v in t]
    with atomic_open(p, "tick table") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(names)
        w.writerows(zip(*(cols[n] for n in names), strict=True))
    return p


def write_phases_table(path: str | Path, results: list[SessionResult]) -> Path:
    """``phases.csv`` of an analysis: per session, person (key), role (``-`` for none) and
    phase, its duration (s), W from the robot and from the coding (%), and agreement (%)."""
    p = Path(path)
    with atomic_open(p, "phase table") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(("session", "person", "role", "phase", "seconds", "withmeness_robot_pct",
                    "withmeness_truth_pct", "agreement_pct"))
        for r in results:
            cells = r.cells()
            for row in r.per_phase:
                w.writerow((r.name, *cells, row.phase, f"{row.seconds:.1f}",
                            _fmt(100 * row.withmeness_robot), _fmt(100 * row.withmeness_truth),
                            _fmt(100 * row.agreement)))
    return p


def write_confusion(path: str | Path, results: list[SessionResult]) -> Path:
    """``confusion.csv``: per session, person (key) and role (``-`` for none), the ticks of
    each (robot, coding) pair of focus labels over the compared ticks (long format: one row
    per non-zero cell)."""
    p = Path(path)
    with atomic_open(p, "confusion table") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(("session", "person", "role", "robot", "coding", "ticks"))
        for r in results:
            labels, cells = r.confusion_labels, r.cells()
            for i, a in enumerate(labels):
                for j, b in enumerate(labels):
                    count = int(r.confusion[i, j])
                    if count:
                        w.writerow((r.name, *cells, a, b, count))
    return p
