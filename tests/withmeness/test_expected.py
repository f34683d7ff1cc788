"""With-me-ness from probabilities: it reduces to Algorithm 1 for binary expectations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from withme.errors import WithmeError
from withme.withmeness.expected import (
    OnlineExpectedWithmeness,
    expected_withmeness,
    one_hot,
    soft_indicators,
    total_variation,
)
from withme.withmeness.hard import tick_indicators


@pytest.mark.parametrize("ignore_other", [False, True])
def test_reduces_to_algorithm_1_for_binary_expectations(ignore_other: bool) -> None:
    rng = np.random.default_rng(3)
    n = 500
    codes = rng.choice([-1, 0, 1, 2, 4], n)  # unknown, other, one of three targets
    masks = rng.choice([0, 1, 3, 6, 4], n)  # expected sets
    counted, with_me = tick_indicators(codes, masks, ignore_other)
    expected = ((masks[:, None] >> np.arange(3)[None, :]) & 1).astype(float)
    s_counted, s_with = soft_indicators(one_hot(codes, 3), expected, ignore_other)
    np.testing.assert_array_equal(s_counted, counted.astype(float))
    np.testing.assert_array_equal(s_with, with_me.astype(float))
    w = expected_withmeness(one_hot(codes, 3), expected, ignore_other)
    assert w == pytest.approx(with_me.sum() / counted.sum())


def test_probabilities_and_graded_expectations() -> None:
    p = np.array([[0.5, 0.3, 0.2], [np.nan] * 3, [0.0, 0.0, 1.0]])
    q = np.array([[2.0, 1.0], [1.0, 0.0], [0.0, 1.0]])  # A twice as expected as B
    counted, with_me = soft_indicators(p, q)
    np.testing.assert_allclose(counted, [1, 0, 1])
    np.testing.assert_allclose(with_me, [0.5 + 0.3 * 0.5, 0, 0])
    assert expected_withmeness(p, q) == pytest.approx(0.65 / 2)
    assert expected_withmeness(p, q, ignore_other=True) == pytest.approx(0.65 / 0.8)
    tv = total_variation(p, q)
    assert tv[0] == pytest.approx(0.5 * (abs(0.5 - 2 / 3) + abs(0.3 - 1 / 3) + 0.2))
    assert math.isnan(tv[1]) and tv[2] == pytest.approx(1.0)


def test_bad_shapes_and_weights() -> None:
    with pytest.raises(WithmeError, match="ticks, targets \\+ 1"):
        soft_indicators(np.ones((2, 3)), np.ones((2, 3)))
    with pytest.raises(WithmeError, match="not negative"):
        total_variation(np.ones((1, 3)) / 3, [[-1.0, 1.0]])
    with pytest.raises(WithmeError, match="at most one target"):
        one_hot([3], 2)


def _online_vs_offline(ignore_other: bool):
    from withme.withmeness.expected import OnlineExpectedWithmeness, hold_samples
    from withme.withmeness.hard import OnlineWithmeness

    rng = np.random.default_rng(5)
    targets = ("A", "B", "C")
    phases = {"p": ("A",), "q": ("B", "C"), "idle": ()}
    times = np.cumsum(rng.uniform(0.02, 0.3, 400))
    times[200:] += 2.0  # a gap longer than max_hold: unknown ticks
    probs = rng.dirichlet(np.ones(4), times.size)
    probs[rng.random(times.size) < 0.1] = np.nan  # unknown samples
    changes = [(0.0, "p"), (20.0, "q"), (40.0, "idle"), (50.0, "p")]
    soft = OnlineExpectedWithmeness(targets, phases, window=5.0, dt=0.1, max_hold=0.5,
                                    ignore_other=ignore_other)
    hard = OnlineWithmeness(targets, phases, window=5.0, dt=0.1, max_hold=0.5,
                            ignore_other=ignore_other)
    soft_hard = OnlineExpectedWithmeness(targets, phases, window=5.0, dt=0.1, max_hold=0.5,
                                         ignore_other=ignore_other)
    online, online_hard, w_hard = [], [], []
    c = 0
    for t, p in zip(times, probs, strict=True):
        while c < len(changes) and changes[c][0] <= t:
            for o in (soft, hard, soft_hard):
                o.set_phase(changes[c][0], changes[c][1])
            c += 1
        known = not np.isnan(p).any()
        row = dict(zip((*targets, "none"), p.tolist(), strict=True)) if known else None
        online.append((soft.update_probabilities(t, row).tick, soft.current().w))
        best = int(np.argmax(p)) if known else -1
        hard_names = None if not known else (() if best == 3 else (targets[best],))
        w_hard.append(hard.update(t, hard_names).w)
        one = None if not known else {(*targets, "none")[best]: 1.0}
        online_hard.append(soft_hard.update_probabilities(t, one).w)
    # offline: hold the samples on the grid, soft indicators, trailing sums
    n_ticks = online[-1][0] + 1
    held = hold_samples(times, probs, n_ticks, 0.1, 0.0, 0.5)
    phase_of = np.full(n_ticks, "", dtype=object)
    for k, (start, phase) in enumerate(changes):
        end = changes[k + 1][0] if k + 1 < len(changes) else 1e9
        phase_of[(np.arange(n_ticks) * 0.1 >= start - 1e-9) &
                 (np.arange(n_ticks) * 0.1 < end - 1e-9)] = phase
    expected = np.array([[t in phases.get(ph, ()) for t in targets] for ph in phase_of], float)
    counted, with_me = soft_indicators(held, expected, ignore_other)
    c_e = np.concatenate(([0.0], np.cumsum(counted)))
    c_w = np.concatenate(([0.0], np.cumsum(with_me)))
    for tick, w in online:
        lo = max(tick + 1 - 50, 0)
        d_e, d_w = c_e[tick + 1] - c_e[lo], c_w[tick + 1] - c_w[lo]
        assert (math.isnan(w) and d_e < 1e-12) or w == pytest.approx(d_w / d_e, abs=1e-9)
    # one-hot probabilities give Algorithm 1's online W
    np.testing.assert_allclose(online_hard, w_hard, atol=1e-12, equal_nan=True)


@pytest.mark.parametrize("ignore_other", [False, True])
def test_online_expected_w_equals_the_offline_series(ignore_other: bool) -> None:
    _online_vs_offline(ignore_other)


@pytest.mark.parametrize("ignore_other", [False, True])
def test_plain_float_parts_give_the_numbers_of_the_vector_to_the_last_bit(
    ignore_other: bool,
) -> None:
    rng = np.random.default_rng(3)
    targets = ("A", "B", "C", "D")
    phases = {"ab": ("A", "B"), "cd": ("C", "D"), "all": targets}
    kw = {"window": 2.0, "dt": 0.1, "max_hold": 0.3, "ignore_other": ignore_other}
    as_vector = OnlineExpectedWithmeness(targets, phases, **kw)
    as_parts = OnlineExpectedWithmeness(targets, phases, **kw)
    t = 0.0
    seen = 0
    for i in range(1500):
        t = round(t + float(rng.uniform(0.01, 0.2)), 4)
        if i % 97 == 0:
            phase = ("ab", "cd", "all", None)[(i // 97) % 4]
            as_vector.set_phase(t, phase)
            as_parts.set_phase(t, phase)
        if rng.uniform() < 0.1:
            a, b = as_vector.update_vector(t, None), as_parts.update_parts(t, None)
        else:
            # several names per study target and "none" (as the core's targets stand for them)
            values = rng.dirichlet(np.ones(7)).tolist()
            dest = rng.integers(0, len(targets) + 1, 7)
            vector = np.bincount(dest, weights=values, minlength=len(targets) + 1)
            a = as_vector.update_vector(t, vector.astype(np.float64))
            b = as_parts.update_parts(t, values, tuple(dest.tolist()))
        assert (a.w == b.w or (math.isnan(a.w) and math.isnan(b.w))), i
        assert (a.d_w, a.d_e, a.tick, a.phase) == (b.d_w, b.d_e, b.tick, b.phase), i
        seen += not math.isnan(a.w)
    assert seen > 500
