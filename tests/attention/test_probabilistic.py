"""The probabilistic focus: likelihoods, the forward filter and smoothing (known answers)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from withme.attention.probabilistic import (
    FocusFilter,
    decide,
    forward,
    forward_backward,
    likelihoods,
    phase_prior,
)
from withme.errors import WithmeError

TARGETS = np.array([-30.0, 0.0, 30.0])  # pan of three targets, degrees
NONE = 3  # the state index of "no target"


def noisy_session(seed: int = 7, n: int = 3000, rate: float = 20.0, noise: float = 12.0):
    """True states with episodes of 1.5 s on average; a gaze with Gaussian noise of
    ``noise`` degrees, which is also the model's tolerance; "no target" looks 60 to 90
    degrees away."""
    rng = np.random.default_rng(seed)
    truth = np.empty(n, dtype=np.int64)
    state = 0
    for i in range(n):
        if rng.random() < 1.0 / (1.5 * rate):
            state = int(rng.integers(0, 4))
        truth[i] = state
    away = rng.uniform(60.0, 90.0, n) * rng.choice([-1.0, 1.0], n)
    true_pan = np.where(truth == NONE, away, TARGETS[np.minimum(truth, 2)])
    gaze = true_pan + rng.normal(0.0, noise, n)
    miss = np.abs(gaze[:, None] - TARGETS[None, :])
    lik = np.array([likelihoods(m, np.full(3, noise)) for m in miss])  # the true noise
    return np.arange(n) / rate, lik, truth


def test_likelihood_boundary_is_unfocused_at_tolerances() -> None:
    lik = likelihoods([10.0 * math.sqrt(2.0) - 1e-6, 10.0 * math.sqrt(2.0) + 1e-6], [10.0, 10.0])
    assert lik[0] > lik[2] > lik[1]
    assert lik[2] == pytest.approx(math.exp(-1.0))


def test_hmm_recovers_the_true_sequence_better_than_per_frame_decisions() -> None:
    times, lik, truth = noisy_session()
    per_frame = float(np.mean(np.argmax(lik, axis=1) == truth))
    filtered = float(np.mean(decide(forward(times, lik)) == truth))
    smoothed = float(np.mean(decide(forward_backward(times, lik)) == truth))
    # measured: 0.839 per frame, 0.928 filtered, 0.964 smoothed (default dwell of 0.5 s)
    assert per_frame < 0.85
    assert filtered > per_frame + 0.07
    assert smoothed > filtered + 0.02


def test_online_filter_equals_the_offline_forward_pass() -> None:
    times, lik, _ = noisy_session(n=400)
    lik[50:60] = np.nan  # no face for half a second
    offline = forward(times, lik)
    online = FocusFilter(3)
    for i, t in enumerate(times):
        post = online.update(t, None if np.isnan(lik[i]).any() else lik[i])
        if post is None:
            assert np.isnan(offline[i]).all()
        else:
            np.testing.assert_array_equal(post, offline[i])
    assert (decide(offline)[50:60] == -1).all()


def test_smoothing_uses_the_future_and_agrees_at_the_end() -> None:
    times, lik, _ = noisy_session(n=400)
    f, s = forward(times, lik), forward_backward(times, lik)
    np.testing.assert_allclose(s[-1], f[-1])  # nothing after the last sample
    assert np.abs(s - f).max() > 0.1  # elsewhere the future changes the probabilities
    np.testing.assert_allclose(s.sum(axis=1), 1.0)


def test_transition_follows_the_time_between_samples() -> None:
    filt = FocusFilter(1, dwell=0.5)
    filt.update(0.0, np.array([1.0, 0.0]) + 1e-300)  # surely target 0
    filt.update(0.5, np.ones(2))  # no information: one dwell time later
    p = math.exp(-1.0)
    np.testing.assert_allclose(filt.belief, [p + (1 - p) / 2, (1 - p) / 2])


def test_phase_prior_tips_an_ambiguous_frame() -> None:
    lik = likelihoods([10.0, 10.0], [10.0, 10.0])
    flat = decide(forward([0.0], lik[None, :]))[0]
    prior = phase_prior(2, [1], 3.0)
    assert prior[1] == pytest.approx(3.0 / 5.0)
    tipped = decide(forward([0.0], lik[None, :], prior=prior[None, :]))[0]
    assert flat == 0 and tipped == 1


def test_bad_inputs() -> None:
    with pytest.raises(WithmeError, match="'dwell' to be a positive number"):
        FocusFilter(2, dwell=0.0)
    with pytest.raises(WithmeError, match="in time order"):
        forward([1.0, 0.0], np.ones((2, 2)))
    filt = FocusFilter(1)
    filt.update(1.0, np.ones(2))
    with pytest.raises(WithmeError, match="in time order"):
        filt.update(0.5, np.ones(2))
    with pytest.raises(WithmeError, match="no probability"):
        filt.update(2.0, np.zeros(2))
    with pytest.raises(WithmeError, match="one likelihood row per time"):
        forward_backward([0.0], np.ones((2, 2)))
    with pytest.raises(WithmeError, match="'prior weight' to be a positive"):
        phase_prior(2, [0], -1.0)


def test_float_sum_adds_in_numpy_order() -> None:
    from withme.attention.probabilistic import float_sum

    rng = np.random.default_rng(7)
    differs = 0
    for n in [*range(0, 40), 64, 127, 128, 129, 300, 1000]:
        for _ in range(20):
            x = rng.random(n) ** 4  # spread magnitudes: the order of additions shows
            assert float_sum(x.tolist()) == float(x.sum()), n
            differs += n > 2 and float_sum(x.tolist()) != math.fsum(x.tolist())
    assert differs > 50  # not the exact sum: numpy's own rounding, reproduced
