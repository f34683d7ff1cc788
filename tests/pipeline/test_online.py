"""Online with-me-ness equals the offline trailing W, tick for tick."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pytest

from conftest import shared_path
from withme.data.config import load_preset
from withme.data.timeline import UNKNOWN, FocusTimeline, PhaseTimeline
from withme.io.elan import read_elan
from withme.io.robotlog import read_robot_log
from withme.withmeness.hard import OnlineWithmeness, trailing_withmeness

SUBJECTS = ("subject_1", "subject_2", "subject_3", "subject_4")


def phase_events(
    intervals: Sequence[tuple[float, float, str]],
) -> list[tuple[float, int, str | None]]:
    """(time, order, phase): ends (phase None) sort before starts at the same time."""
    events: list[tuple[float, int, str | None]] = []
    for start, end, phase in intervals:
        events.append((end, 0, None))
        events.append((start, 1, phase))
    return sorted(events, key=lambda e: (e[0], e[1]))


def online_vs_offline(
    times: np.ndarray,
    codes: np.ndarray,
    intervals: Sequence[tuple[float, float, str]],
    targets: Sequence[str],
    mapping: dict[str, tuple[str, ...]],
    n: int,
    max_hold: float,
    window: float = 30.0,
    dt: float = 0.1,
) -> tuple[float, int]:
    """Max |online - offline| over the ticks the online estimator reported, and their count."""
    focus = FocusTimeline.from_samples(times, codes, targets, n, dt, 0.0, max_hold)
    phases = PhaseTimeline.from_intervals(intervals, n, dt, 0.0, phases=tuple(mapping))
    offline = trailing_withmeness(focus, phases.expected(mapping, targets), round(window / dt))
    online = OnlineWithmeness(targets, mapping, window=window, dt=dt, max_hold=max_hold)
    events = phase_events(intervals)
    k = 0
    worst, compared = 0.0, 0
    for t, code in zip(times.tolist(), codes.tolist(), strict=True):
        while k < len(events) and events[k][0] <= t:
            online.set_phase(events[k][0], events[k][2])
            k += 1
        up = online.update(t, int(code))
        if 0 <= up.tick < n:
            a, b = up.w, offline[up.tick]
            if math.isnan(a) or math.isnan(b):
                assert math.isnan(a) and math.isnan(b), (t, up.tick, a, b)
            else:
                worst = max(worst, abs(a - b))
            compared += 1
    return worst, compared


@pytest.mark.parametrize("subject", SUBJECTS)
def test_online_equals_offline_on_hri2016(subject: str) -> None:
    folder = shared_path("hri2016", subject)
    config = load_preset("hri2016")
    robot = read_robot_log(folder / "capturedFoA.csv", config)
    eaf = next(folder.glob("*.eaf"))
    intervals = read_elan(eaf, [config.phase_tier])[config.phase_tier]
    n = len(robot)
    mapping = dict(config.phases)
    # 1. one sample per tick, at the tick times, as the robot logged them
    worst, compared = online_vs_offline(
        robot.times, robot.codes, intervals, config.targets, mapping, n, max_hold=0.1
    )
    assert compared == n
    assert worst <= 1e-9
    # 2. irregular frames (~24 fps with jitter and dropouts) sampling the same focus
    rng = np.random.default_rng(int(subject[-1]))
    steps = rng.uniform(0.02, 0.065, size=int(robot.end / 0.02))
    times = np.cumsum(steps)
    times = times[times < robot.end]
    keep = rng.random(times.size) > 0.05
    for gap in rng.choice(times.size, size=20, replace=False):  # 20 dropouts of ~2 s
        keep[gap : gap + 50] = False
    times = times[keep]
    idx = np.minimum(np.floor(times / robot.dt + 1e-9).astype(int), n - 1)
    codes = robot.codes[idx]
    worst, compared = online_vs_offline(
        times, codes, intervals, config.targets, mapping, n, max_hold=1.0
    )
    assert compared > 0.9 * n * keep.mean()
    assert worst <= 1e-9
    assert np.any(FocusTimeline.from_samples(times, codes, config.targets, n).codes == UNKNOWN)


def test_online_equals_offline_synthetic() -> None:
    """Hand-made: phases between frames, frames between ticks, a hold that runs out."""
    targets = ("A", "B")
    mapping = {"p": ("A",), "q": ("B",), "idle": ()}
    rng = np.random.default_rng(7)
    times = np.sort(rng.uniform(0, 40, 700))
    codes = rng.integers(-1, 4, times.size)
    intervals = [(0.33, 7.71, "p"), (7.71, 15.05, "q"), (20.0, 33.333, "p"), (33.4, 39.0, "idle")]
    for hold in (0.05, 0.5, 2.0):
        worst, compared = online_vs_offline(
            times, codes, intervals, targets, mapping, 400, max_hold=hold, window=5.0
        )
        assert compared > 300 and worst <= 1e-9
