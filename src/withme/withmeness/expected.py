"""With-me-ness from probabilities, and expectations as distributions over targets.

An extension of the paper's Algorithm 1 (see :mod:`withme.withmeness.hard`). Per tick ``i``:

* ``p_i``: the probabilities of the states, the ``n`` targets then *no target* (a row of
  NaN: unknown, no estimate), e.g. from :mod:`withme.attention.probabilistic`;
* ``q_i``: the expectation, a non-negative weight per target: a binary mask (the paper's set
  of expected targets) or a distribution (the paper's proposal of expectations as
  distributions). Only its shape matters: it is read relative to its largest weight,
  ``g_k = q_k / max(q)``, "how expected" target ``k`` is (1 for the most expected).

Then the tick counts in ``d_e`` when some target is expected and the focus is known (with
``ignore_other``: in proportion ``1 - p_none``, the probability of looking at a target), and
in ``d_w`` by ``sum_k p_k g_k``, the expected graded with-me-ness. ``W = sum d_w / sum d_e``.

For binary expectations and a hard focus (``p`` one-hot on one target or *no target*) this is
Algorithm 1 tick for tick: ``g`` is the expected set's indicator, and ``sum_k p_k g_k`` is 1
exactly when the target in focus is expected (checked by the tests). A hard focus on several
targets at once (the cone's bitmask) has no one-hot form: use Algorithm 1 for it.

:func:`total_variation` gives a distance between the focus and the expected distribution per
tick, ``0.5 * sum |p - q|`` over the states (``q`` normalised, no mass on *no target*): 0 when
the person's focus is distributed as the task expects, 1 when they share no state.
:class:`OnlineExpectedWithmeness` gives the expected W online, over a trailing window, as
:class:`~withme.withmeness.hard.OnlineWithmeness` gives W. Only numpy.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from withme.attention.probabilistic import float_sum
from withme.defaults import MAX_HOLD
from withme.errors import WithmeError
from withme.withmeness.hard import OnlineUpdate, OnlineWithmeness

FloatArray = NDArray[np.float64]


def _check(prob: ArrayLike, expected: ArrayLike) -> tuple[FloatArray, FloatArray]:
    p = np.asarray(prob, dtype=np.float64)
    q = np.asarray(expected, dtype=np.float64)
    if p.ndim != 2 or q.ndim != 2 or p.shape[0] != q.shape[0] or p.shape[1] != q.shape[1] + 1:
        raise WithmeError(
            "Expected probabilities (ticks, targets + 1) and expectations (ticks, targets), "
            f"but got {p.shape} and {q.shape}."
        )
    if np.any(q < 0) or not np.all(np.isfinite(q)):
        raise WithmeError("Expected weights must be finite and not negative.")
    return p, q


def soft_indicators(
    prob: ArrayLike, expected: ArrayLike, ignore_other: bool = False
) -> tuple[FloatArray, FloatArray]:
    """Per tick: ``(counted, with_me)``, each in [0, 1] (see the module)."""
    p, q = _check(prob, expected)
    known = ~np.isnan(p).any(axis=1)
    top = q.max(axis=1) if q.shape[1] else np.zeros(q.shape[0])
    judged = known & (top > 0)
    counted = judged.astype(np.float64)
    with_me = np.zeros(p.shape[0])
    if judged.any():
        g = q[judged] / top[judged, None]
        with_me[judged] = np.einsum("ij,ij->i", p[judged, :-1], g)
        if ignore_other:
            counted[judged] = 1.0 - p[judged, -1]
    return counted, with_me


def expected_withmeness(
    prob: ArrayLike, expected: ArrayLike, ignore_other: bool = False
) -> float:
    """W over all the ticks given (NaN when nothing is judged)."""
    counted, with_me = soft_indicators(prob, expected, ignore_other)
    d_e = float(counted.sum())
    return float(with_me.sum()) / d_e if d_e > 0 else math.nan


def total_variation(prob: ArrayLike, expected: ArrayLike) -> FloatArray:
    """Per tick, the total variation distance (0 to 1) between the focus probabilities and
    the expected distribution; NaN where the focus is unknown or nothing is expected."""
    p, q = _check(prob, expected)
    total = q.sum(axis=1)
    out = np.full(p.shape[0], np.nan)
    ok = ~np.isnan(p).any(axis=1) & (total > 0)
    qq = np.zeros((int(ok.sum()), p.shape[1]))
    qq[:, :-1] = q[ok] / total[ok, None]
    out[ok] = 0.5 * np.abs(p[ok] - qq).sum(axis=1)
    return out


def one_hot(codes: ArrayLike, n_targets: int) -> FloatArray:
    """Probabilities (ticks, n + 1) of a hard single-target focus: focus codes as in
    :mod:`withme.data.timeline` (``-1`` unknown -> NaN row, ``0`` other -> *no target*,
    ``1 << k`` -> target ``k``). A code with several targets is an error."""
    c = np.asarray(codes, dtype=np.int64).reshape(-1)
    out = np.zeros((c.size, n_targets + 1))
    out[c < 0] = np.nan
    out[c == 0, -1] = 1.0
    pos = c > 0
    k = np.zeros(c.size, dtype=np.int64)
    k[pos] = np.log2(c[pos]).round().astype(np.int64)
    if np.any(pos & ((np.int64(1) << k) != c)) or np.any(k >= n_targets):
        raise WithmeError("one_hot needs a focus on at most one target per tick.")
    out[np.flatnonzero(pos), k[pos]] = 1.0
    return out


def hold_samples(
    times: ArrayLike, rows: ArrayLike, n_ticks: int, dt: float, start: float = 0.0,
    max_hold: float = MAX_HOLD,
) -> FloatArray:
    """Per tick ``start + i * dt`` of ``n_ticks``: the latest sample row at or before it, held
    at most ``max_hold`` seconds (else NaN: unknown), as :class:`OnlineExpectedWithmeness`
    and :meth:`withme.data.timeline.FocusTimeline.from_samples` hold samples. ``times`` (T,)
    sorted, ``rows`` (T, N) (a row of NaN: unknown)."""
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    r = np.asarray(rows, dtype=np.float64)
    ticks = start + np.arange(n_ticks) * dt
    k = np.searchsorted(t, ticks + 1e-9, side="right") - 1
    out = np.full((n_ticks, r.shape[1]), np.nan)
    ok = (k >= 0)
    ok[ok] = ticks[ok] - t[k[ok]] <= max_hold + 1e-9
    out[ok] = r[k[ok]]
    return out


class OnlineExpectedWithmeness(OnlineWithmeness):
    """Expected W in the moment, from focus probabilities, one sample at a time.

    The tick grid, sample-and-hold, phases and trailing window of
    :class:`~withme.withmeness.hard.OnlineWithmeness` (one
    :class:`~withme.withmeness.hard.TickAccumulator`); each tick counts as in
    :func:`soft_indicators` with the phase's expected targets (binary). Feed probabilities
    over the study targets by name, and ``"none"`` for no target, with
    :meth:`update_probabilities` (``None``: unknown), as an array (:meth:`update_vector`) or
    as plain floats (:meth:`update_parts`). The running sums are floats, so the result
    equals the offline series (:func:`hold_samples`, :func:`soft_indicators`, trailing sums)
    to rounding.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._expected_idx = {p: np.flatnonzero([(m >> k) & 1 for k in range(len(self.targets))])
                              for p, m in self._expected.items()}
        self._expected_list = {p: idx.tolist() for p, idx in self._expected_idx.items()}

    def _vector(self, probabilities: Mapping[str, float] | None) -> FloatArray | None:
        if probabilities is None:
            return None
        v = np.zeros(len(self.targets) + 1)
        for name, p in probabilities.items():
            k = self._index.get(name)
            v[-1 if k is None else k] += p  # "none" and names outside the study: no target
        return v

    def count(self, sample: Any, phase: str | None) -> tuple[float, float]:
        """One tick as :func:`soft_indicators` counts it: ``sample`` the probabilities (an
        array, or the ``(values, dest)`` of :meth:`update_parts`; ``None``: unknown)."""
        if sample is None or phase is None:
            return 0.0, 0.0
        idx = self._expected_idx.get(phase)
        if idx is None or not idx.size:
            return 0.0, 0.0
        if isinstance(sample, tuple):  # plain floats: np.bincount(dest, weights=values)
            values, dest = sample
            vector = [0.0] * (len(self.targets) + 1)
            for d, v in zip(dest, values, strict=True):
                vector[d] += v
            counted = 1.0 - vector[-1] if self.ignore_other else 1.0
            return counted, float_sum([vector[k] for k in self._expected_list[phase]])
        counted = 1.0 - float(sample[-1]) if self.ignore_other else 1.0
        return counted, float(sample[idx].sum())

    def update(self, t: float, targets: Iterable[str] | int | None) -> OnlineUpdate:
        raise WithmeError("OnlineExpectedWithmeness takes probabilities: update_probabilities.")

    def update_probabilities(
        self, t: float, probabilities: Mapping[str, float] | None
    ) -> OnlineUpdate:
        """Add the focus probabilities at time ``t`` (s); expected W over the window now."""
        return self.update_vector(t, self._vector(probabilities))

    def update_vector(self, t: float, probabilities: FloatArray | None) -> OnlineUpdate:
        """:meth:`update_probabilities` with the probabilities as an array: the study's
        targets in order, then no target (``None``: unknown)."""
        return self._update(t, probabilities)

    def update_parts(
        self, t: float, values: Sequence[float] | None, dest: Sequence[int] = ()
    ) -> OnlineUpdate:
        """:meth:`update_vector` with the probabilities as plain floats: ``values[j]`` goes
        to study target ``dest[j]`` (``len(targets)``: no target), added in order, as
        ``np.bincount(dest, weights=values)`` adds them; the same numbers to the last bit,
        without an array per sample (``values=None``: unknown)."""
        return self._update(t, None if values is None else (values, dest))

    def _update(self, t: float, sample: Any) -> OnlineUpdate:
        t = self._check_time(t)
        x = (t - self.start) / self.dt  # ticks as in withme.data.timeline.tick_of, in floats
        self._take(t, sample, math.ceil(x - 1e-6), math.floor(x + 1e-6) + 1)
        return self.current(t)
