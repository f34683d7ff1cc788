"""A probabilistic focus: a probability per target and for "no target", smoothed over time.

States: the ``n`` targets of a person, then *no target* (index ``n``: an estimate, but no
target, i.e. withme's *other*).

**Likelihood** (:func:`likelihoods`). Target ``k`` is a Gaussian kernel of the angle ``e_k``
(degrees) by which the estimated gaze misses the target's sphere, with the target's angular
tolerance ``sigma_k`` (degrees, > 0): ``L_k = exp(-e_k^2 / (2 sigma_k^2))``. *No target* has
the constant likelihood of a target missed by ``unfocused_at`` tolerances,
``L_n = exp(-unfocused_at^2 / 2)``: with flat priors a single target wins over *no target*
exactly when ``e_k < unfocused_at * sigma_k``. The defaults follow Idiap's HMM for the
dynamic head reference model (``idiap/vfoa``, ``vfoa/methods/HMM.py``: head-pose standard
deviations of 12 and 13 degrees, the *unfocused* density set to the Gaussian's value one
standard deviation away in pan and in tilt, i.e. ``unfocused_at = sqrt(2)``); see
:data:`DEFAULT_TOLERANCE` for how the 12.5 degrees carry over to gaze angles.

**Prior** (optional, per sample): a weight per state, e.g. from the expected targets of the
task phase (:func:`phase_prior`); it multiplies the likelihood, as the conversational-state
priors of Sheikhi & Odobez (2015).

**Transition model** (between samples ``dt`` seconds apart): the focus stays with
probability ``exp(-dt / dwell)`` and otherwise jumps to a state drawn uniformly among all
states (itself included): ``A = p I + (1 - p) 11^T / N``. This is a continuous-time Markov
chain whose episodes last ``dwell`` seconds on average, whatever the frame rate. The default
``dwell`` of 0.5 s is the withme analysis' gaze-shift threshold (an episode shorter than
0.5 s is a glance on the way, not a focus; see the ``hri2016`` preset).

**Filtering**: :class:`FocusFilter` is the forward filter, one sample at a time;
:func:`forward` runs the same recursion over a whole table (identical numbers);
:func:`forward_backward` smooths offline with the future samples as well (not causal: its
probabilities at ``t`` use samples after ``t``, so they differ from the online ones). A sample
without an observation (no face) only predicts; its output is marked unknown (NaN).
The focus is the most probable state (:func:`decide`).
Only numpy.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from withme.defaults import DEFAULT_DWELL
from withme.errors import ConfigurationError

FloatArray = NDArray[np.float64]

#: Angular tolerance of a target in gaze degrees. Idiap's HMM uses head-pose deviations of
#: 12 (pan) and 13 (tilt) degrees around the head direction predicted for the target; we use
#: one isotropic tolerance of their mean, 12.5 degrees, on the gaze (after the eye-head model).
DEFAULT_TOLERANCE: float = 12.5
#: Tolerances by which a target is missed where *no target* becomes as likely (sqrt(2)).
DEFAULT_UNFOCUSED_AT: float = math.sqrt(2.0)


def check_positive(value: float, name: str) -> float:
    """``value`` as a float if it is finite and above 0."""
    message = f"Expected '{name}' to be a positive number, but got {value!r}."
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigurationError(message) from None
    if not (math.isfinite(v) and v > 0):
        raise ConfigurationError(message)
    return v


def likelihoods(
    miss: ArrayLike, tolerance: ArrayLike, unfocused_at: float = DEFAULT_UNFOCUSED_AT
) -> FloatArray:
    """Per state (the targets, then *no target*): the likelihood of one observation.

    ``miss``: per target, the angle (degrees) by which the gaze misses it (see
    :func:`withme.attention.eyehead.target_angles`); ``tolerance``: per target, degrees (> 0,
    checked by :func:`withme.attention.eyehead.check_tolerance`).
    """
    e = np.asarray(miss, dtype=np.float64)
    s = np.asarray(tolerance, dtype=np.float64)
    out = np.empty(e.size + 1)
    out[:-1] = np.exp(-0.5 * (e / s) ** 2)
    out[-1] = math.exp(-0.5 * unfocused_at * unfocused_at)
    return out


def phase_prior(n_targets: int, expected: Sequence[int], weight: float) -> FloatArray:
    """A prior over the ``n_targets + 1`` states: ``weight`` for the expected targets
    (indices), 1 for the others and for *no target*; normalised."""
    w = check_positive(weight, "prior weight")
    p = np.ones(n_targets + 1)
    p[list(expected)] = w
    return np.asarray(p / p.sum(), dtype=np.float64)


def _stay(dt: float, dwell: float) -> float:
    return math.exp(-max(dt, 0.0) / dwell)


class FocusFilter:
    """The forward filter of one person's focus, one sample at a time (see the module).

    ``n_targets``: targets of this person (the states are these and *no target*);
    ``dwell``: mean episode duration, seconds.
    """

    def __init__(self, n_targets: int, dwell: float = DEFAULT_DWELL) -> None:
        if n_targets < 0:
            raise ConfigurationError(f"Expected a number of targets >= 0, but got {n_targets}.")
        self.n_states = int(n_targets) + 1
        self.dwell = check_positive(dwell, "dwell")
        self._alpha = np.full(self.n_states, 1.0 / self.n_states)
        self._t: float | None = None

    @property
    def belief(self) -> FloatArray:
        """The current distribution over the states (a copy)."""
        return self._alpha.copy()

    @property
    def time(self) -> float | None:
        """Time (s) of the last sample, ``None`` before the first."""
        return self._t

    def restore(self, belief: ArrayLike, t: float | None) -> None:
        """Set the belief (a distribution over the states) as of time ``t`` (s)."""
        b = np.asarray(belief, dtype=np.float64).reshape(-1)
        if b.size != self.n_states or not np.isclose(b.sum(), 1.0) or np.any(b < 0):
            raise ConfigurationError(
                f"Expected a distribution over {self.n_states} states, but got {b!r}."
            )
        self._alpha = b.copy()
        self._t = t

    def _predict(self, t: float) -> None:
        if self._t is not None:
            if t < self._t:
                raise ConfigurationError(
                    f"Samples must come in time order, but got t={t} after t={self._t}."
                )
            p = _stay(t - self._t, self.dwell)
            self._alpha = p * self._alpha + (1.0 - p) / self.n_states
        self._t = t

    def update(
        self, t: float, likelihood: ArrayLike | None, prior: ArrayLike | None = None
    ) -> FloatArray | None:
        """Add the observation at time ``t`` (s): the posterior over the states, or ``None``
        when ``likelihood`` is ``None`` (no observation: the belief is only predicted)."""
        self._predict(float(t))
        if likelihood is None:
            return None
        post = self._alpha * np.asarray(likelihood, dtype=np.float64)
        if prior is not None:
            post = post * np.asarray(prior, dtype=np.float64)
        total = float(post.sum())
        if not (total > 0 and math.isfinite(total)):
            raise ConfigurationError(f"t={t}: the observation has no probability under the model.")
        self._alpha = post / total
        return self._alpha.copy()


def _check_table(times: ArrayLike, lik: ArrayLike) -> tuple[FloatArray, FloatArray]:
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    ll = np.asarray(lik, dtype=np.float64)
    if ll.ndim != 2 or ll.shape[0] != t.size:
        raise ConfigurationError(
            f"Expected one likelihood row per time, but got {ll.shape} for {t.size} times."
        )
    if t.size > 1 and np.any(np.diff(t) < 0):
        raise ConfigurationError("Samples must come in time order.")
    return t, ll


def forward(
    times: ArrayLike,
    lik: ArrayLike,
    dwell: float = DEFAULT_DWELL,
    prior: ArrayLike | None = None,
) -> FloatArray:
    """Filtered probabilities (T, N) of a table of likelihoods (T, N; a row of NaN = no
    observation, output NaN); ``prior`` (T, N) optional. Same numbers as :class:`FocusFilter`."""
    t, ll = _check_table(times, lik)
    pr = None if prior is None else np.asarray(prior, dtype=np.float64)
    filt = FocusFilter(ll.shape[1] - 1, dwell)
    out = np.full(ll.shape, np.nan)
    for i in range(t.size):
        row = None if np.isnan(ll[i]).any() else ll[i]
        post = filt.update(t[i], row, None if pr is None else pr[i])
        if post is not None:
            out[i] = post
    return out


def forward_backward(
    times: ArrayLike,
    lik: ArrayLike,
    dwell: float = DEFAULT_DWELL,
    prior: ArrayLike | None = None,
) -> FloatArray:
    """Smoothed probabilities (T, N): each uses all samples, before and after (offline)."""
    t, ll = _check_table(times, lik)
    n_t, n = ll.shape
    emis = np.where(np.isnan(ll), 1.0, ll)
    if prior is not None:
        emis = emis * np.asarray(prior, dtype=np.float64)
    known = ~np.isnan(ll).any(axis=1)
    stay = np.array([_stay(float(d), check_positive(dwell, "dwell")) for d in np.diff(t)])
    alpha = np.empty((n_t, n))
    a = np.full(n, 1.0 / n)
    for i in range(n_t):
        if i:
            a = stay[i - 1] * a + (1.0 - stay[i - 1]) / n
        a = a * emis[i]
        total = a.sum()
        if not total > 0:
            raise ConfigurationError(
                f"t={t[i]}: the observation has no probability under the model."
            )
        a = a / total
        alpha[i] = a
    out = np.empty((n_t, n))
    b = np.ones(n)
    out[-1] = alpha[-1]
    for i in range(n_t - 2, -1, -1):
        v = emis[i + 1] * b
        b = stay[i] * v + (1.0 - stay[i]) * v.mean()  # A is symmetric
        b = b / b.sum()
        g = alpha[i] * b
        out[i] = g / g.sum()
    out[~known] = np.nan
    return out


def decide(prob: ArrayLike) -> NDArray[np.int64]:
    """The most probable state per row (T, N) -> (T,); -1 where the row is unknown (NaN)."""
    p = np.asarray(prob, dtype=np.float64)
    if p.ndim == 1:
        p = p[None, :]
    known = ~np.isnan(p).any(axis=1)
    out = np.full(p.shape[0], -1, dtype=np.int64)
    out[known] = np.argmax(p[known], axis=1)
    return out


def float_sum(values: Sequence[float]) -> float:
    """The sum of plain floats in the order numpy sums a contiguous float64 array
    (``float(np.asarray(values).sum())``: pairwise, eight partial sums per block of up to
    128), so that a loop over plain floats gives the numbers of the array code to the last
    bit (checked against numpy by the tests)."""
    return _pairwise(values, 0, len(values))


def _pairwise(a: Sequence[float], lo: int, n: int) -> float:
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    if n <= 128:
        r = list(a[lo:lo + 8])
        i = 8
        stop = n - n % 8
        while i < stop:
            for j in range(8):
                r[j] += a[lo + i + j]
            i += 8
        res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
        while i < n:
            res += a[lo + i]
            i += 1
        return res
    half = n // 2
    half -= half % 8
    return _pairwise(a, lo, half) + _pairwise(a, lo + half, n - half)
