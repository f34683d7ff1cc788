"""With-me-ness: how much of the time the focus is where the task expects it.

The paper's Algorithm 1, per tick of the grid:

* the tick counts in ``d_e`` when a non-empty set of targets is expected (a mapped phase is
  active) and the focus is known (not ``UNKNOWN``); with ``ignore_other`` ticks whose focus
  is ``OTHER`` are left out of ``d_e`` too (the paper's "ignoring Other" variant);
* it counts in ``d_w`` when, in addition, a target in focus is one of the expected targets
  (with several targets in focus, one expected target is enough).

``W = d_w / d_e`` over any window; ``NaN`` when ``d_e`` is zero (nothing to judge).
With the per-tick indicators, a window is two sums and a sliding series two cumulative
sums, so every series below is O(n). :class:`OnlineWithmeness` gives the same numbers one
sample at a time, in constant time per tick, for a robot controller; its machinery (tick
grid, sample-and-hold, phases, trailing sums), :class:`TickAccumulator`, is the one every
online W uses (the expected W of :mod:`withme.withmeness.expected` too).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from withme.defaults import DEFAULT_STEP, DEFAULT_TICK, DEFAULT_WINDOW, MAX_HOLD
from withme.errors import WithmeError

if TYPE_CHECKING:
    import pandas as pd
from withme.data.timeline import (
    OTHER,
    UNKNOWN,
    FocusTimeline,
    IntArray,
    check_dt,
    check_targets,
    mask_from_names,
    tick_of,
)

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Withmeness:
    """With-me-ness over one window: ``w = d_w / d_e`` (``NaN`` if ``d_e == 0``).

    ``d_w`` and ``d_e`` are durations in seconds.
    """

    w: float
    d_w: float
    d_e: float

    @property
    def percent(self) -> float:
        return 100.0 * self.w


@dataclass(frozen=True)
class SlidingWithmeness:
    """W over windows ``[t, t + window)``: ``t`` (window starts, s) and ``w`` (NaN = undefined)."""

    t: FloatArray
    w: FloatArray
    window: float
    step: float

    def __len__(self) -> int:
        return int(self.t.size)

    def to_dataframe(self) -> pd.DataFrame:
        """Columns ``t`` (window start, s), ``t_center`` (s) and ``w`` (NaN = undefined)."""
        import pandas as pd

        return pd.DataFrame({"t": self.t, "t_center": self.t + self.window / 2, "w": self.w})


def tick_indicators(
    focus: ArrayLike, expected: ArrayLike, ignore_other: bool = False
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Per-tick ``(counted, with_me)`` of Algorithm 1 from focus codes and expected masks."""
    f = np.asarray(focus, dtype=np.int64)
    e = np.asarray(expected, dtype=np.int64)
    if f.shape != e.shape:
        raise WithmeError(
            f"Focus and expected targets must cover the same ticks, but got {f.size} and {e.size}."
        )
    counted = (e > 0) & (f != UNKNOWN)
    if ignore_other:
        counted &= f != OTHER
    with_me = counted & (f > 0) & ((f & e) != 0)
    return counted, with_me


def _as_codes(focus: FocusTimeline | ArrayLike) -> IntArray:
    if isinstance(focus, FocusTimeline):
        return focus.codes
    return np.asarray(focus, dtype=np.int64)


def compute_withmeness(
    focus: FocusTimeline,
    expected: ArrayLike,
    t0: float | None = None,
    t1: float | None = None,
    ignore_other: bool = False,
) -> Withmeness:
    """With-me-ness over ``[t0, t1)`` (seconds; default: the whole timeline).

    ``expected`` holds the expected-target mask of every tick of ``focus`` (see
    :meth:`withme.data.timeline.PhaseTimeline.expected`).
    """
    counted, with_me = tick_indicators(focus.codes, expected, ignore_other)
    if t0 is not None and t1 is not None and t1 < t0:
        raise WithmeError(f"Expected t0 <= t1, but got [{t0}, {t1}).")
    i0, i1 = focus.ticks(t0, t1)
    d_e = float(np.count_nonzero(counted[i0:i1])) * focus.dt
    d_w = float(np.count_nonzero(with_me[i0:i1])) * focus.dt
    return Withmeness(d_w / d_e if d_e > 0 else math.nan, d_w, d_e)


class TrailingSums:
    """The running sums of the last ``window`` ticks' (counted, with-me) values: the
    denominator and numerator of the trailing W, in ticks (booleans for the focus, floats
    for expected values). One tick in, the oldest out once there are more than ``window``."""

    __slots__ = ("buffer", "counted", "window", "with_me")

    def __init__(self, window: int) -> None:
        self.window = window
        self.buffer: deque[tuple[float, float]] = deque()
        self.counted: float = 0
        self.with_me: float = 0

    def push(self, counted: float, with_me: float) -> None:
        self.buffer.append((counted, with_me))
        self.counted += counted
        self.with_me += with_me
        if len(self.buffer) > self.window:
            old_e, old_w = self.buffer.popleft()
            self.counted -= old_e
            self.with_me -= old_w


def _window_ticks(value: float, dt: float, name: str) -> int:
    ticks = value / dt
    k = round(ticks)
    if value <= 0 or k < 1 or abs(ticks - k) > 1e-6:
        raise WithmeError(
            f"Expected '{name}' to be a positive multiple of the tick ({dt} s), but got {value}."
        )
    return int(k)


def sliding_withmeness(
    focus: FocusTimeline,
    expected: ArrayLike,
    window: float = DEFAULT_WINDOW,
    step: float = DEFAULT_STEP,
    ignore_other: bool = False,
) -> SlidingWithmeness:
    """W over the windows ``[start + k*step, start + k*step + window)`` that fit the timeline.

    The series has ``floor((duration - window) / step) + 1`` values (none if the session is
    shorter than one window); ``NaN`` where ``d_e`` is zero. O(n) via cumulative sums.
    """
    counted, with_me = tick_indicators(focus.codes, expected, ignore_other)
    wt = _window_ticks(window, focus.dt, "window")
    st = _window_ticks(step, focus.dt, "step")
    n = len(focus)
    if n < wt:
        empty = np.zeros(0, dtype=np.float64)
        return SlidingWithmeness(empty, empty.copy(), window, step)
    c_e = np.concatenate(([0], np.cumsum(counted, dtype=np.int64)))
    c_w = np.concatenate(([0], np.cumsum(with_me, dtype=np.int64)))
    first = np.arange(0, n - wt + 1, st, dtype=np.int64)
    d_e = c_e[first + wt] - c_e[first]
    d_w = c_w[first + wt] - c_w[first]
    with np.errstate(invalid="ignore", divide="ignore"):
        w = np.where(d_e > 0, d_w / np.maximum(d_e, 1), np.nan)
    t = np.asarray(focus.start + first * focus.dt, dtype=np.float64)
    return SlidingWithmeness(t, w.astype(np.float64), window, step)


def trailing_withmeness(
    focus: FocusTimeline | ArrayLike,
    expected: ArrayLike,
    window_ticks: int,
    ignore_other: bool = False,
    dt: float | None = None,
) -> FloatArray:
    """W at every tick ``i`` over the last ``window_ticks`` ticks ``(i - window_ticks, i]``.

    At the start of a session the window holds the ticks seen so far. This is what
    :class:`OnlineWithmeness` reports, computed offline in O(n). With the tick ``dt``
    (seconds) the tick counts are divided as the online W divides them, as durations
    ``(d_w dt) / (d_e dt)``, so that the series equals the online W to the last bit.
    """
    counted, with_me = tick_indicators(_as_codes(focus), expected, ignore_other)
    if window_ticks < 1:
        raise WithmeError(f"Expected a window of at least 1 tick, but got {window_ticks}.")
    c_e = np.concatenate(([0], np.cumsum(counted, dtype=np.int64)))
    c_w = np.concatenate(([0], np.cumsum(with_me, dtype=np.int64)))
    hi = np.arange(1, counted.size + 1)
    lo = np.maximum(hi - window_ticks, 0)
    d_e = c_e[hi] - c_e[lo]
    d_w = c_w[hi] - c_w[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        if dt is not None:
            return np.where(d_e > 0, (d_w * dt) / (d_e * dt), np.nan).astype(np.float64)
        return np.where(d_e > 0, d_w / np.maximum(d_e, 1), np.nan).astype(np.float64)


@dataclass(frozen=True)
class OnlineUpdate:
    """What :meth:`OnlineWithmeness.update` reports: W over the trailing window at ``t``."""

    t: float
    tick: int
    phase: str | None
    w: float
    d_w: float
    d_e: float


class TickAccumulator:
    """The trailing W of one person, one sample at a time: the machinery every online W
    shares (:class:`OnlineWithmeness`, and
    :class:`~withme.withmeness.expected.OnlineExpectedWithmeness`).

    Samples are put on the tick grid ``start + i * dt`` (seconds) by sample-and-hold: a tick
    takes the latest sample at or before its time, for at most ``max_hold`` seconds (after
    that it holds ``None``: unknown). A phase holds from the first tick not yet final at or
    after the time it is set. What a tick counts, from the sample it holds and its phase, is
    :meth:`count`'s, which a subclass defines; the last ``window_ticks`` ticks' counts are
    kept in running sums (:class:`TrailingSums`), so each tick takes constant time.
    """

    def __init__(
        self, window_ticks: int, dt: float, start: float = 0.0, max_hold: float = MAX_HOLD
    ) -> None:
        self.dt = check_dt(dt)
        self.start = float(start)
        self.window_ticks = int(window_ticks)
        if self.window_ticks < 1:
            raise WithmeError(f"Expected a window of at least 1 tick, but got {window_ticks}.")
        self.max_hold = float(max_hold)
        self._next_tick = 0  # first tick not yet final
        self._last_t = -math.inf
        self._sample_t = -math.inf
        self._sample: Any = None
        self._phase_changes: deque[tuple[int, str | None]] = deque()
        self._tick_phase: str | None = None
        self._sums = TrailingSums(self.window_ticks)

    def count(self, sample: Any, phase: str | None) -> tuple[float, float]:
        """What one tick adds to the sums, ``(counted, with_me)`` in ticks (booleans or
        numbers in [0, 1]), from the sample it holds (``None``: unknown) and its phase
        (``None``: no phase)."""
        raise NotImplementedError

    def _check_time(self, t: float) -> float:
        t = float(t)
        if not math.isfinite(t):
            raise WithmeError(f"Expected a finite time, but got {t!r}.")
        if t < self._last_t:
            raise WithmeError(
                f"Samples must come in time order, but got t={t} after t={self._last_t}."
            )
        self._last_t = t
        return t

    def set_phase(self, t: float, phase: str | None) -> float:
        """The task phase from time ``t`` on (``None``: no phase).

        It takes effect on the first tick at or after ``t`` that is not yet final (a change
        that arrives late cannot rewrite the past); returns that tick's time, seconds, which
        is where an offline record of the change must start to give the same W.
        """
        t = self._check_time(t)
        tick = max(int(tick_of(t, self.start, self.dt)), self._next_tick)
        self._phase_changes.append((tick, phase))
        return self.start + tick * self.dt

    def _advance(self, until: int) -> None:
        """Finalise ticks ``[next_tick, until)`` with the current sample."""
        for i in range(self._next_tick, until):
            while self._phase_changes and self._phase_changes[0][0] <= i:
                self._tick_phase = self._phase_changes.popleft()[1]
            t_i = self.start + i * self.dt
            held = self._sample_t <= t_i + 1e-9 and t_i - self._sample_t <= self.max_hold + 1e-9
            counted, with_me = self.count(self._sample if held else None, self._tick_phase)
            self._sums.push(counted, with_me)
        self._next_tick = max(self._next_tick, until)

    def _take(self, t: float, sample: Any, before: int, until: int) -> None:
        """Sample ``sample`` at time ``t`` (checked already): ticks ``[next_tick, before)``
        take the previous sample, then this one holds, and ticks up to ``until`` (excluded)
        are final."""
        self._advance(before)
        self._sample_t, self._sample = t, sample
        self._advance(until)

    def current(self, t: float | None = None) -> OnlineUpdate:
        """W over the trailing window of the ticks made final so far."""
        d_e = self._sums.counted * self.dt
        d_w = self._sums.with_me * self.dt
        w = d_w / d_e if self._sums.counted > 1e-12 else math.nan
        when = self._last_t if t is None else t
        return OnlineUpdate(when, self._next_tick - 1, self._tick_phase, w, d_w, d_e)


class OnlineWithmeness(TickAccumulator):
    """With-me-ness in the moment, over a trailing window, one sample at a time.

    Feed timestamped focus samples (:meth:`update`) and phase changes (:meth:`set_phase`)
    in time order, from any source. Samples are put on the tick grid ``start + i * dt``
    by sample-and-hold: a tick takes the latest sample at or before its time, for at most
    ``max_hold`` seconds (default :data:`~withme.data.timeline.MAX_HOLD`; after that the focus is
    unknown). A phase holds from the time it
    is set. Each tick then counts exactly as in the offline Algorithm 1, and W over the
    last ``window`` seconds is kept with running sums: constant time per tick
    (:class:`TickAccumulator`).

    On the same data the result equals :func:`trailing_withmeness` tick for tick.
    """

    def __init__(
        self,
        targets: Sequence[str],
        expected: Mapping[str, Iterable[str]],
        window: float = DEFAULT_WINDOW,
        dt: float = DEFAULT_TICK,
        start: float = 0.0,
        max_hold: float = MAX_HOLD,
        ignore_other: bool = False,
    ) -> None:
        targets = check_targets(targets)
        dt = check_dt(dt)
        super().__init__(_window_ticks(window, dt, "window"), dt, start, max_hold)
        self.targets = targets
        index = {name: k for k, name in enumerate(self.targets)}
        self._expected = {p: mask_from_names(ts, index) for p, ts in expected.items()}
        self._index = index
        self.ignore_other = ignore_other

    def code(self, targets: Iterable[str] | None) -> int:
        """Focus code of a set of target names (``None`` = unknown)."""
        return UNKNOWN if targets is None else mask_from_names(targets, self._index)

    def count(self, sample: int | None, phase: str | None) -> tuple[float, float]:
        """Algorithm 1 for one tick: ``sample`` its focus code (``None``: unknown)."""
        f = UNKNOWN if sample is None else sample
        e = self._expected.get(phase, 0) if phase is not None else 0
        counted = e > 0 and f != UNKNOWN and not (self.ignore_other and f == OTHER)
        with_me = counted and f > 0 and (f & e) != 0
        return counted, with_me

    def update(self, t: float, targets: Iterable[str] | int | None) -> OnlineUpdate:
        """Add the focus at time ``t`` (names, a code, or ``None`` = unknown); W now."""
        t = self._check_time(t)
        code = targets if isinstance(targets, int) else self.code(targets)
        # ticks strictly before t take the previous sample; then this sample takes over;
        # ticks at or before t are final once this sample is in
        last = int(np.floor((t - self.start) / self.dt + 1e-6))
        self._take(t, int(code), int(tick_of(t, self.start, self.dt)), last + 1)
        return self.current(t)
