"""A small analysed session whose figures and tables are known, shared by the tests of the
report, its figures and the analysis tables."""

from __future__ import annotations

from withme.data.config import StudyConfig
from withme.data.session import SessionData
from withme.data.timeline import FocusTimeline, PhaseTimeline
from withme.evaluation.study import SessionResult, analyze_session

N = 100  # 10 s of 0.1 s ticks
CONFIG = StudyConfig(name="t", targets=("A", "B"), phases={"p": ("A",), "q": ("B",)},
                     window=2.0, step=1.0)


def make_result(name: str = "s1", coded: bool = True) -> SessionResult:
    """Robot: A [0,3), B [3,5), other [5,6), unknown [6,8), A [8,10).

    Coding: A [0,4), B [4,6), A [6,10). Phases: p (expects A) [0,6), q (expects B) [6,10).
    """
    targets = CONFIG.targets
    robot = FocusTimeline.from_intervals(
        [(0, 3, ["A"]), (3, 5, ["B"]), (5, 6, []), (6, 8, None), (8, 10, ["A"])], targets, N
    )
    coding = FocusTimeline.from_intervals(
        [(0, 4, ["A"]), (4, 6, ["B"]), (6, 10, ["A"])], targets, N
    )
    phases = PhaseTimeline.from_intervals([(0, 6, "p"), (6, 10, "q")], N)
    data = SessionData(name, robot, phases, coding if coded else None)
    return analyze_session(data, CONFIG)
