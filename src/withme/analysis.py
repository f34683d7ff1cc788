"""The paper's measures for one session and across sessions (no I/O).

For a session: the robot's estimate (gaze-shift filtered), the manual coding (optional),
and the expected targets per tick, all on one grid. See :func:`analyze_session`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from withme.config import StudyConfig
from withme.evaluation import Correlation, agreement, cohen_kappa, mean_sd, pearson, tracking_rate
from withme.timeline import FocusTimeline, IntArray, PhaseTimeline, filter_gaze_shifts
from withme.withmeness import SlidingWithmeness, compute_withmeness, sliding_withmeness


@dataclass(frozen=True)
class SessionData:
    """One session on one grid: robot estimate, manual coding (or None), phases."""

    name: str
    robot: FocusTimeline
    phases: PhaseTimeline
    coding: FocusTimeline | None = None

    def expected(self, config: StudyConfig) -> IntArray:
        return self.phases.expected(config.phases, self.robot.targets)


@dataclass(frozen=True)
class SessionResult:
    """The measures of one session. Fractions in [0, 1]; NaN where undefined."""

    name: str
    robot: FocusTimeline  # after the gaze-shift filter
    robot_raw: FocusTimeline
    coding: FocusTimeline | None
    phases: PhaseTimeline
    expected: IntArray
    tracking: float
    agreement: float
    kappa: float
    withmeness_truth: float
    withmeness_robot: float
    withmeness_robot_no_other: float
    sliding_truth: SlidingWithmeness | None
    sliding_robot: SlidingWithmeness
    sliding_r: Correlation = field(default_factory=lambda: Correlation(math.nan, 0, math.nan))

    @property
    def duration(self) -> float:
        return len(self.robot) * self.robot.dt


def analyze_session(data: SessionData, config: StudyConfig) -> SessionResult:
    """All measures of one session, following the paper's conventions.

    1. the robot's estimate goes through the gaze-shift filter
       (:func:`~withme.timeline.filter_gaze_shifts`, ``config.gaze_shift_*``);
    2. with-me-ness (Algorithm 1) from the robot, from the coding, and from the robot
       ignoring ticks measured as *other*;
    3. agreement and Cohen's kappa, robot vs coding, over the ticks where both are known;
    4. sliding with-me-ness (``config.window``, ``config.step``) and the Pearson r between
       the coding-based and the robot-based series.
    """
    robot = filter_gaze_shifts(data.robot, config.gaze_shift_threshold, config.gaze_shift_rule)
    expected = data.expected(config)
    w_robot = compute_withmeness(robot, expected).w
    w_robot_no_other = compute_withmeness(robot, expected, ignore_other=True).w
    s_robot = sliding_withmeness(robot, expected, config.window, config.step)
    if data.coding is not None:
        coding = data.coding
        w_truth = compute_withmeness(coding, expected).w
        s_truth: SlidingWithmeness | None = sliding_withmeness(
            coding, expected, config.window, config.step
        )
        agree = agreement(robot, coding)
        kappa = cohen_kappa(robot, coding)
        assert s_truth is not None
        r = pearson(s_truth.w, s_robot.w)
    else:
        w_truth = agree = kappa = math.nan
        s_truth = None
        r = Correlation(math.nan, 0, math.nan)
    return SessionResult(
        name=data.name,
        robot=robot,
        robot_raw=data.robot,
        coding=data.coding,
        phases=data.phases,
        expected=expected,
        tracking=tracking_rate(data.robot),
        agreement=agree,
        kappa=kappa,
        withmeness_truth=w_truth,
        withmeness_robot=w_robot,
        withmeness_robot_no_other=w_robot_no_other,
        sliding_truth=s_truth,
        sliding_robot=s_robot,
        sliding_r=r,
    )


#: Columns of ``summary.csv``, in order, and how each comes from a result.
SUMMARY_COLUMNS: tuple[str, ...] = (
    "session",
    "agreement_pct",
    "kappa",
    "withmeness_truth_pct",
    "withmeness_robot_pct",
    "withmeness_robot_no_other_pct",
    "sliding_r",
)


def summary_row(result: SessionResult) -> dict[str, float]:
    """The numeric columns of ``summary.csv`` for one session (percent where ``_pct``)."""
    return {
        "agreement_pct": 100 * result.agreement,
        "kappa": result.kappa,
        "withmeness_truth_pct": 100 * result.withmeness_truth,
        "withmeness_robot_pct": 100 * result.withmeness_robot,
        "withmeness_robot_no_other_pct": 100 * result.withmeness_robot_no_other,
        "sliding_r": result.sliding_r.r,
    }


@dataclass(frozen=True)
class StudySummary:
    """Across sessions: per-column mean and SD, and truth-vs-robot W correlation."""

    rows: dict[str, dict[str, float]]
    mean: dict[str, float]
    sd: dict[str, float]
    truth_vs_robot: Correlation


def summarize(results: Sequence[SessionResult]) -> StudySummary:
    """Mean and sample SD of every measure; Pearson r of coding- vs robot-based W."""
    rows = {r.name: summary_row(r) for r in results}
    columns = SUMMARY_COLUMNS[1:]
    mean: dict[str, float] = {}
    sd: dict[str, float] = {}
    for col in columns:
        mean[col], sd[col] = mean_sd([row[col] for row in rows.values()])
    truth: NDArray[np.float64] = np.array([r.withmeness_truth for r in results], dtype=float)
    robot: NDArray[np.float64] = np.array([r.withmeness_robot for r in results], dtype=float)
    return StudySummary(rows, mean, sd, pearson(truth, robot))
