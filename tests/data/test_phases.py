"""Phase feeds: timed changes in order, and the time of the next one."""

from __future__ import annotations

import math

from withme.data.phases import PhaseFeed


def test_next_time_is_the_next_timed_change_due_has_not_given() -> None:
    feed = PhaseFeed.from_intervals([(1.0, 2.0, "a"), (2.0, 3.5, "b")])
    assert feed.next_time == 1.0
    assert feed.due(0.5) == [] and feed.next_time == 1.0
    assert feed.due(2.0) == [(1.0, "a"), (2.0, None), (2.0, "b")]
    assert feed.next_time == 3.5
    assert feed.due(4.0) == [(3.5, None)]
    assert feed.next_time == math.inf
    assert PhaseFeed().next_time == math.inf
