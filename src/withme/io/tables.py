"""CSV tables written by ``withme analyze``: the study summary and per-session ticks."""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from withme.analysis import SUMMARY_COLUMNS, SessionResult, StudySummary
from withme.evaluation import NOT_COMPARED, tick_agreement
from withme.withmeness import tick_indicators


def _fmt(value: float) -> str:
    return "" if value is None or math.isnan(value) else f"{value:.6g}"


def write_summary(path: str | Path, summary: StudySummary) -> Path:
    """``summary.csv``: one row per session, then a ``mean`` and an ``sd`` row.

    Columns: ``session,agreement_pct,kappa,withmeness_truth_pct,withmeness_robot_pct,
    withmeness_robot_no_other_pct,sliding_r``; undefined values are empty.
    """
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    with p.open("w", encoding="utf-8", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(SUMMARY_COLUMNS)
        rows = [*summary.rows.items(), ("mean", summary.mean), ("sd", summary.sd)]
        for name, row in rows:
            w.writerow([name, *(_fmt(row[c]) for c in SUMMARY_COLUMNS[1:])])
    return p


def write_ticks(path: str | Path, result: SessionResult) -> Path:
    """One row per tick: time, phase, expected targets, robot (raw and filtered), coding,
    and the Algorithm 1 indicators (``counted`` = in d_e, ``with_me`` = in d_w)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    robot = result.robot
    n = len(robot)
    expected_labels = {int(c): robot.label(int(c)) for c in np.unique(result.expected)}
    c_r, w_r = tick_indicators(robot.codes, result.expected)
    columns: list[tuple[str, Sequence[object]]] = [
        ("t", [f"{t:.3f}" for t in robot.times]),
        ("phase", list(result.phases.labels())),
        ("expected", [expected_labels[int(c)] for c in result.expected]),
        ("robot_raw", result.robot_raw.labels()),
        ("robot", robot.labels()),
        ("robot_counted", c_r.astype(int).tolist()),
        ("robot_with_me", w_r.astype(int).tolist()),
    ]
    if result.coding is not None:
        coding = result.coding
        c_t, w_t = tick_indicators(coding.codes, result.expected)
        agree = tick_agreement(robot, coding)
        columns += [
            ("coding", coding.labels()),
            ("coding_counted", c_t.astype(int).tolist()),
            ("coding_with_me", w_t.astype(int).tolist()),
            ("agree", ["" if a == NOT_COMPARED else str(a) for a in agree]),
        ]
    with p.open("w", encoding="utf-8", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow([name for name, _ in columns])
        for i in range(n):
            w.writerow([values[i] for _, values in columns])
    return p
