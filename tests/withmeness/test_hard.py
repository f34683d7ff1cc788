"""With-me-ness (Algorithm 1): known answers, exclusion rules, window sums, online."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from withme.data.timeline import UNKNOWN, FocusTimeline, PhaseTimeline
from withme.errors import WithmeError
from withme.withmeness.hard import (
    OnlineWithmeness,
    TickAccumulator,
    compute_withmeness,
    sliding_withmeness,
    tick_indicators,
    trailing_withmeness,
)

TARGETS = ("A", "B", "C")
A, B, C = 1, 2, 4


def tl(codes: list[int] | np.ndarray) -> FocusTimeline:
    return FocusTimeline(TARGETS, np.asarray(codes, dtype=np.int64), 0.1)


def test_always_looking_where_expected_gives_one() -> None:
    phases = PhaseTimeline.from_intervals([(0, 10, "p"), (10, 20, "q")], n=200)
    expected = phases.expected({"p": ["A"], "q": ["B", "C"]}, TARGETS)
    focus = tl(np.where(np.arange(200) < 100, A, C))
    result = compute_withmeness(focus, expected)
    assert result.w == 1.0
    assert result.d_e == pytest.approx(20.0) and result.d_w == pytest.approx(20.0)


def test_never_looking_where_expected_gives_zero() -> None:
    expected = np.full(50, A)
    assert compute_withmeness(tl([B] * 50), expected).w == 0.0


def test_exclusions_hand_computed() -> None:
    # tick:      0  1  2  3        4  5  6      7  8  9
    focus = tl([A, A, B, UNKNOWN, 0, 0, A | C, A, B, C])
    expected = np.array([A, A, A, A, A, A, C, 0, 0, 0])
    # ticks 7-9: nothing expected -> out; tick 3: unknown -> out; 4, 5: other -> in d_e only
    # d_e = ticks {0,1,2,4,5,6} = 0.6 s; d_w = {0, 1, 6} (A|C has C, expected) = 0.3 s
    w = compute_withmeness(focus, expected)
    assert (w.d_e, w.d_w) == pytest.approx((0.6, 0.3))
    assert w.w == pytest.approx(0.5)
    # ignoring other: d_e = {0,1,2,6}
    w2 = compute_withmeness(focus, expected, ignore_other=True)
    assert w2.w == pytest.approx(3 / 4)
    counted, with_me = tick_indicators(focus.codes, expected)
    assert counted.tolist() == [1, 1, 1, 0, 1, 1, 1, 0, 0, 0]
    assert with_me.tolist() == [1, 1, 0, 0, 0, 0, 1, 0, 0, 0]


def test_nothing_expected_or_nothing_known_is_undefined_not_zero() -> None:
    assert math.isnan(compute_withmeness(tl([A, A]), np.zeros(2, dtype=np.int64)).w)
    assert math.isnan(compute_withmeness(tl([UNKNOWN] * 3), np.full(3, A)).w)


def test_interval_is_half_open() -> None:
    focus = tl([A, A, B, B, A, A])
    expected = np.full(6, A)
    assert compute_withmeness(focus, expected, 0.0, 0.2).w == 1.0  # ticks 0, 1
    assert compute_withmeness(focus, expected, 0.2, 0.4).w == 0.0  # ticks 2, 3
    assert compute_withmeness(focus, expected, 0.1, 0.5).w == pytest.approx(0.5)
    with pytest.raises(WithmeError, match="t0 <= t1"):
        compute_withmeness(focus, expected, 0.5, 0.1)


def test_shape_mismatch_is_an_error() -> None:
    with pytest.raises(WithmeError, match="same ticks"):
        compute_withmeness(tl([A, A]), np.full(3, A))


def loop_sliding(focus: FocusTimeline, expected: np.ndarray, wt: int, st_: int) -> list[float]:
    """The straightforward per-window loop of the paper's analysis."""
    out = []
    for i in range(0, len(focus) - wt + 1, st_):
        d_e = d_w = 0
        for k in range(i, i + wt):
            f, e = int(focus.codes[k]), int(expected[k])
            if e > 0 and f != UNKNOWN:
                d_e += 1
                d_w += f > 0 and (f & e) != 0
        out.append(d_w / d_e if d_e else math.nan)
    return out


codes_strategy = st.lists(st.sampled_from([UNKNOWN, 0, A, B, C, A | B]), min_size=1, max_size=300)
expected_strategy = st.lists(st.sampled_from([0, A, B | C]), min_size=300, max_size=300)


@settings(max_examples=60, deadline=None)
@given(codes=codes_strategy, exp=expected_strategy, wt=st.integers(1, 40), st_=st.integers(1, 7))
def test_sliding_equals_the_per_window_loop(
    codes: list[int], exp: list[int], wt: int, st_: int
) -> None:
    focus = tl(codes)
    expected = np.array(exp[: len(codes)], dtype=np.int64)
    series = sliding_withmeness(focus, expected, window=wt * 0.1, step=st_ * 0.1)
    np.testing.assert_allclose(series.w, loop_sliding(focus, expected, wt, st_), equal_nan=True)
    assert len(series) == (max(0, (len(codes) - wt) // st_ + 1) if len(codes) >= wt else 0)
    np.testing.assert_allclose(series.t, np.arange(len(series)) * st_ * 0.1)


@settings(max_examples=40, deadline=None)
@given(codes=codes_strategy, exp=expected_strategy, wt=st.integers(1, 50))
def test_trailing_equals_window_sums(codes: list[int], exp: list[int], wt: int) -> None:
    focus = tl(codes)
    expected = np.array(exp[: len(codes)], dtype=np.int64)
    got = trailing_withmeness(focus, expected, wt)
    for i in range(len(codes)):
        lo = max(0, i - wt + 1)
        ref = compute_withmeness(focus, expected, lo * 0.1, (i + 1) * 0.1).w
        assert (math.isnan(ref) and math.isnan(got[i])) or got[i] == pytest.approx(ref)


def test_sliding_window_must_be_a_multiple_of_the_tick() -> None:
    with pytest.raises(WithmeError, match="multiple of the tick"):
        sliding_withmeness(tl([A] * 10), np.full(10, A), window=0.25)
    with pytest.raises(WithmeError, match="'step' to be a positive multiple"):
        sliding_withmeness(tl([A] * 10), np.full(10, A), window=0.5, step=0)


def test_session_shorter_than_the_window_has_no_sliding_value() -> None:
    assert len(sliding_withmeness(tl([A] * 10), np.full(10, A), window=30.0)) == 0


# -- online ------------------------------------------------------------------------------
def test_online_equals_offline_on_irregular_samples() -> None:
    rng = np.random.default_rng(7)
    times = np.cumsum(rng.uniform(0.01, 0.3, size=2000))
    times[500:520] += 3.0  # a gap longer than max_hold: unknown there
    times = np.sort(times)
    choices = [UNKNOWN, 0, A, B, C, A | C]
    codes = rng.choice(choices, size=times.size)
    phase_times = [0.0, 40.0, 90.0, 150.0]
    phase_names = ["p", "q", "idle", "p"]
    mapping = {"p": ["A"], "q": ["B", "C"], "idle": []}
    online = OnlineWithmeness(TARGETS, mapping, window=5.0, dt=0.1, max_hold=0.5)
    reported: dict[int, float] = {}
    pending = list(zip(phase_times, phase_names, strict=True))
    for t, c in zip(times, codes, strict=True):
        while pending and pending[0][0] <= t:
            online.set_phase(*pending.pop(0))
        upd = online.update(float(t), int(c))
        reported[upd.tick] = upd.w
    n = max(reported) + 1
    focus = FocusTimeline.from_samples(times, codes, TARGETS, n, 0.1, 0.0, max_hold=0.5)
    ends = [*phase_times[1:], n * 0.1]
    phases = PhaseTimeline.from_intervals(
        [(a, b, p) for a, b, p in zip(phase_times, ends, phase_names, strict=True)], n
    )
    offline = trailing_withmeness(focus, phases.expected(mapping, TARGETS), 50)
    ticks = np.array(sorted(reported))
    got = np.array([reported[k] for k in ticks])
    np.testing.assert_allclose(got, offline[ticks], atol=1e-12, equal_nan=True)
    assert np.isfinite(got).sum() > 1000
    # divided as the online W divides (durations), the offline series is the online one
    # to the last bit
    exact = trailing_withmeness(focus, phases.expected(mapping, TARGETS), 50, dt=0.1)
    assert got.tobytes() == exact[ticks].tobytes()
    assert not np.array_equal(offline[ticks], exact[ticks], equal_nan=True)  # rounding


class _Votes(TickAccumulator):
    """A tick counts when the phase is "on", and is with me when its sample is "yes"."""

    def count(self, sample: str | None, phase: str | None) -> tuple[float, float]:
        counted = phase == "on" and sample is not None
        return counted, counted and sample == "yes"

    def vote(self, t: float, sample: str | None) -> float:
        t = self._check_time(t)
        self._take(t, sample, math.ceil(t / self.dt - 1e-6), math.floor(t / self.dt + 1e-6) + 1)
        return self.current(t).w


def test_a_tick_accumulator_holds_samples_and_phases_for_its_own_count() -> None:
    acc = _Votes(window_ticks=4, dt=1.0, max_hold=1.5)
    assert acc.set_phase(0.0, "on") == 0.0
    assert acc.vote(0.0, "yes") == 1.0  # tick 0
    assert acc.vote(1.0, "no") == 0.5  # ticks 0, 1
    # the window (1, 5]: tick 2 holds "no" (1 s old), 3 and 4 are unknown (over 1.5 s), 5 yes
    assert acc.vote(5.0, "yes") == 0.5
    assert acc.current().d_e == 2.0 and acc.current().tick == 5
    acc.set_phase(5.5, "off")  # from tick 6 on nothing counts
    assert acc.vote(7.0, "yes") == 1.0  # the window (3, 7]: only tick 5 counts
    assert math.isnan(acc.vote(10.0, "yes"))  # (6, 10]: nothing
    with pytest.raises(WithmeError, match="time order"):
        acc.vote(9.5, "yes")
    with pytest.raises(WithmeError, match="at least 1 tick"):
        _Votes(window_ticks=0, dt=1.0)
    with pytest.raises(NotImplementedError):
        TickAccumulator(3, 1.0).count(None, None)


def test_online_rejects_time_going_back_and_unknown_targets() -> None:
    online = OnlineWithmeness(TARGETS, {"p": ["A"]})
    online.update(1.0, ["A"])
    with pytest.raises(WithmeError, match="time order"):
        online.update(0.5, ["A"])
    with pytest.raises(WithmeError, match="Unknown target 'Z'"):
        online.update(2.0, ["Z"])
    with pytest.raises(WithmeError, match="Unknown target 'Q'"):
        OnlineWithmeness(TARGETS, {"p": ["Q"]})


def test_a_late_phase_change_starts_on_the_first_tick_not_yet_final() -> None:
    online = OnlineWithmeness(("A",), {"p": ["A"]}, window=30.0, dt=0.1)
    for k in range(11):  # samples up to 1.0 s: ticks 0..10 are final
        online.update(k / 10, ["A"])
    assert online.set_phase(1.0, "p") == pytest.approx(1.1)  # tick 10 cannot change now
    online.update(1.1, ["A"])
    online.update(1.2, ["A"])
    assert online.set_phase(1.23, None) == pytest.approx(1.3)  # not final yet: its own tick
    for k in (13, 14):
        upd = online.update(k / 10, ["A"])
    focus = FocusTimeline(("A",), np.ones(15, dtype=np.int64), 0.1)
    expected = PhaseTimeline.from_intervals([(1.1, 1.3, "p")], n=15).expected(
        {"p": ["A"]}, ("A",)
    )
    offline = trailing_withmeness(focus, expected, 300)
    assert upd.d_e == pytest.approx(0.2) == compute_withmeness(focus, expected).d_e
    assert upd.w == offline[-1] == 1.0
