"""The core timeline: grid conversions, codes, intervals, the gaze-shift filter."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from withme.data.timeline import (
    OTHER,
    UNKNOWN,
    FocusTimeline,
    PhaseTimeline,
    filter_gaze_shifts,
    interval_from_ticks,
    runs,
    tick_of,
    tick_ranges,
    ticks_from_interval,
)
from withme.errors import WithmeError

TARGETS = ("A", "B", "C")
A, B, C = 1, 2, 4


def tl(codes: list[int], dt: float = 0.1) -> FocusTimeline:
    return FocusTimeline(TARGETS, np.array(codes, dtype=np.int64), dt)


# -- grid conversions --------------------------------------------------------------------
def test_half_open_interval_to_ticks() -> None:
    # ticks at 0.0, 0.1, ...: [0.2, 0.5) holds the ticks at 0.2, 0.3, 0.4
    assert ticks_from_interval(0.2, 0.5, 0.0, 0.1) == (2, 5)
    # a boundary between ticks rounds up on both sides
    assert ticks_from_interval(0.25, 0.55, 0.0, 0.1) == (3, 6)
    # millisecond ELAN times that are multiples of the tick, despite float error
    assert ticks_from_interval(3.2, 3.7, 0.0, 0.1) == (32, 37)
    assert ticks_from_interval(-5.0, 0.25, 0.0, 0.1, n=10) == (0, 3)
    assert ticks_from_interval(0.5, 0.5, 0.0, 0.1) == (5, 5)


def test_huge_times_neither_overflow_nor_warn() -> None:
    """A BORIS STOP at 1e308 s (a fuzz finding, seed 484586332): dividing by the tick gave
    inf with numpy's overflow warning; the tick is clipped far beyond any grid, silently."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert tick_of(1e308, 0.0, 0.1) == 10**15
        assert tick_of(-1e308, 0.0, 0.1) == -(10**15)
        assert tick_ranges([(0.0, 1e308)], 0.0, 0.1, 50).tolist() == [[0, 50]]


@given(
    i0=st.integers(0, 50_000),
    length=st.integers(0, 5_000),
    dt=st.sampled_from([0.1, 0.04, 1 / 24, 0.5, 1.0]),
    start=st.sampled_from([0.0, 12.3, -4.0]),
)
def test_ticks_to_interval_and_back(i0: int, length: int, dt: float, start: float) -> None:
    t0, t1 = interval_from_ticks(i0, i0 + length, start, dt)
    assert ticks_from_interval(t0, t1, start, dt) == (i0, i0 + length)


@given(
    a=st.floats(0, 1000, allow_nan=False),
    b=st.floats(0, 1000, allow_nan=False),
    dt=st.sampled_from([0.1, 0.25, 1 / 30]),
)
def test_interval_ticks_are_exactly_those_inside(a: float, b: float, dt: float) -> None:
    t0, t1 = min(a, b), max(a, b)
    i0, i1 = ticks_from_interval(t0, t1, 0.0, dt)
    if i1 > i0:
        # the first and last ticks lie inside [t0, t1) (to float tolerance), neighbours not
        assert i0 * dt >= t0 - 1e-6 * dt and (i1 - 1) * dt < t1 + 1e-6 * dt
        assert (i0 - 1) * dt < t0 + 1e-6 * dt and i1 * dt >= t1 - 1e-6 * dt
    else:
        assert i0 == i1


@given(st.lists(st.tuples(st.integers(0, 3), st.integers(1, 40)), min_size=1, max_size=30))
def test_runs_and_intervals_round_trip(spec: list[tuple[int, int]]) -> None:
    codes = [(-1 if v == 3 else v) for v, k in spec for _ in range(k)]
    focus = tl(codes)
    starts, ends, values = runs(focus.codes)
    assert int((ends - starts).sum()) == len(codes)
    assert np.all(values[1:] != values[:-1])
    rebuilt = FocusTimeline.from_intervals(focus.to_intervals(), TARGETS, len(focus), 0.1)
    np.testing.assert_array_equal(rebuilt.codes, focus.codes)


def test_codes_several_targets_other_and_unknown() -> None:
    focus = FocusTimeline.from_labels([("A",), ("A", "C"), (), None], TARGETS)
    assert focus.codes.tolist() == [A, A | C, OTHER, UNKNOWN]
    assert focus.labels() == ["A", "A|C", "", "?"]
    assert focus.in_focus("C").tolist() == [False, True, False, False]
    assert focus.known.tolist() == [True, True, True, False]
    assert focus.names(A | C) == ("A", "C")
    assert focus.names(OTHER) == ()
    assert focus.names(UNKNOWN) is None


def test_from_intervals_fills_gaps_with_unknown_and_later_wins() -> None:
    focus = FocusTimeline.from_intervals(
        [(0.0, 0.3, ["A"]), (0.2, 0.4, ["B"]), (0.6, 0.8, [])], TARGETS, n=10
    )
    assert focus.codes.tolist() == [A, A, B, B, UNKNOWN, UNKNOWN, OTHER, OTHER, UNKNOWN, UNKNOWN]


def test_from_samples_holds_each_sample_for_at_most_max_hold() -> None:
    times = [0.0, 0.25, 1.0]
    codes = [A, B, C]
    focus = FocusTimeline.from_samples(times, codes, TARGETS, n=20, dt=0.1, max_hold=0.5)
    expected = [A, A, A, B, B, B, B, B, UNKNOWN, UNKNOWN] + [C] * 6 + [UNKNOWN] * 4
    assert focus.codes.tolist() == expected


def test_dataframe_export() -> None:
    df = tl([A, A | B, OTHER, UNKNOWN]).to_dataframe()
    assert list(df.columns) == ["t", "code", "targets", "known", "A", "B", "C"]
    assert df["targets"].tolist() == ["A", "A|B", "", "?"]
    assert df["B"].tolist() == [False, True, False, False]
    np.testing.assert_allclose(df["t"], [0.0, 0.1, 0.2, 0.3])


def test_phase_timeline_expected_masks() -> None:
    phases = PhaseTimeline.from_intervals(
        [(0.0, 0.2, "p"), (0.2, 0.4, "q"), (0.4, 0.5, "unmapped")], n=6
    )
    mapping = {"p": ("A",), "q": ("B", "C")}
    assert phases.expected(mapping, TARGETS).tolist() == [A, A, B | C, B | C, 0, 0]
    assert phases.labels() == ["p", "p", "q", "q", "unmapped", ""]
    assert phases.to_intervals()[-1] == pytest.approx((0.5, 0.6, None))


# -- validation ---------------------------------------------------------------------------
def test_invalid_codes_and_vocabularies() -> None:
    with pytest.raises(WithmeError, match="outside the vocabulary of 3 targets"):
        tl([8])
    with pytest.raises(WithmeError, match="must be >= -1"):
        tl([-2])
    with pytest.raises(WithmeError, match="'A' appears twice"):
        FocusTimeline(("A", "A"), np.zeros(1, dtype=np.int64))
    with pytest.raises(WithmeError, match="positive number of seconds"):
        tl([0], dt=0.0)
    with pytest.raises(WithmeError, match="Unknown target 'D'"):
        FocusTimeline.from_labels([("D",)], TARGETS)
    with pytest.raises(WithmeError, match="may not contain"):
        FocusTimeline(("a|b",), np.zeros(1, dtype=np.int64))


# -- gaze-shift filter (hand-computed cases) ---------------------------------------------
def test_short_other_between_two_targets_takes_the_previous_target() -> None:
    # A A A, other x4 (0.4 s < 0.5 s), B B: the other episode becomes A
    focus = tl([A, A, A, 0, 0, 0, 0, B, B])
    assert filter_gaze_shifts(focus).codes.tolist() == [A] * 7 + [B, B]


def test_other_of_exactly_the_threshold_is_kept() -> None:
    focus = tl([A, A, 0, 0, 0, 0, 0, B])  # 5 ticks = 0.5 s: not shorter than 0.5 s
    assert filter_gaze_shifts(focus).codes.tolist() == focus.codes.tolist()


def test_short_other_next_to_unknown_or_edges_is_kept() -> None:
    focus = tl([0, 0, A, A, 0, UNKNOWN, B, 0, 0])
    assert filter_gaze_shifts(focus).codes.tolist() == focus.codes.tolist()


def test_rule_other_leaves_short_targets_alone_rule_any_fills_them() -> None:
    focus = tl([A, A, A, A, A, B, B, C, C, C, C, C])  # B for 0.2 s between A and C
    assert filter_gaze_shifts(focus, rule="other").codes.tolist() == focus.codes.tolist()
    assert filter_gaze_shifts(focus, rule="any").codes.tolist() == [A] * 7 + [C] * 5


def test_rule_any_joins_a_burst_of_short_runs_to_the_target_before() -> None:
    focus = tl([A] * 6 + [B, 0, C] + [C] * 5)  # B, other, C(x6): B and other are short
    out = filter_gaze_shifts(focus, rule="any").codes.tolist()
    assert out == [A] * 8 + [C] * 6


def test_filter_threshold_zero_is_identity_and_bad_values_are_errors() -> None:
    focus = tl([A, 0, B])
    assert filter_gaze_shifts(focus, threshold=0.0).codes.tolist() == [A, 0, B]
    with pytest.raises(WithmeError, match="gaze-shift rule 'other' or 'any'"):
        filter_gaze_shifts(focus, rule="all")  # type: ignore[arg-type]
    with pytest.raises(WithmeError, match="threshold >= 0"):
        filter_gaze_shifts(focus, threshold=-1)


@given(
    st.lists(
        st.tuples(st.floats(-10, 200, allow_nan=False), st.floats(0, 50, allow_nan=False)),
        max_size=20,
    ),
    st.integers(0, 1500),
)
def test_tick_ranges_equal_one_interval_at_a_time(
    spans: list[tuple[float, float]], n: int
) -> None:
    from withme.data.timeline import tick_ranges

    bounds = [(a, a + length) for a, length in spans]
    got = tick_ranges(bounds, 0.0, 0.1, n).tolist()
    assert got == [list(ticks_from_interval(a, b, 0.0, 0.1, n)) for a, b in bounds]
