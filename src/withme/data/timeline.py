"""The core data of withme: labels over time on a regular tick grid.

Every stream the method compares (the robot's estimate, a manual coding, the task phases)
is sampled on one grid: tick ``i`` stands for the time ``start + i * dt`` (seconds) and, by
convention, for the half-open interval ``[start + i*dt, start + (i+1)*dt)``. A tick belongs
to an annotation ``[a, b)`` when its time ``t_i`` satisfies ``a <= t_i < b``.

Focus of attention is stored per tick as an ``int64`` code over a vocabulary of targets:

* ``UNKNOWN`` (-1): no estimate at all (no face, lost track, not coded);
* ``OTHER`` (0): an estimate, but no target in focus (the empty set);
* any positive value: a bitmask, bit ``k`` set when ``targets[k]`` is in focus, so several
  targets can be in focus at once.

Phases are a categorical timeline (``-1`` = no phase). A phase-to-targets mapping turns it
into one expected mask per tick with a single array lookup (:meth:`PhaseTimeline.expected`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from withme.defaults import DEFAULT_TICK, GAZE_SHIFT_THRESHOLD, MAX_HOLD
from withme.errors import WithmeError

if TYPE_CHECKING:
    import pandas as pd

UNKNOWN: int = -1
OTHER: int = 0
#: At most this many targets fit in an int64 bitmask (the sign bit is reserved).
MAX_TARGETS: int = 62
#: Longest session the readers accept, seconds (7 days): a larger time is almost always a
#: clock in the wrong unit (epoch milliseconds), and would not fit in memory as ticks.
MAX_SESSION: float = 7 * 24 * 3600.0
#: Tolerance, in ticks, when a time falls on a tick boundary (absorbs float error).
_TICK_EPS = 1e-6

IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


def check_dt(dt: float, name: str = "dt") -> float:
    """Return ``dt`` as a float if it is a finite positive number of seconds."""
    value = float(dt)
    if not math.isfinite(value) or value <= 0:
        raise WithmeError(f"Expected '{name}' to be a positive number of seconds, but got {dt!r}.")
    return value


def check_targets(targets: Iterable[str]) -> tuple[str, ...]:
    """Return the target vocabulary as a tuple after checking names are unique and fit."""
    names = tuple(str(t) for t in targets)
    if len(names) > MAX_TARGETS:
        raise WithmeError(f"Expected at most {MAX_TARGETS} targets, but got {len(names)}.")
    seen: set[str] = set()
    for name in names:
        if not name or name != name.strip():
            raise WithmeError(f"Target names must be non-empty without outer spaces: {name!r}.")
        if name in seen:
            raise WithmeError(f"Target {name!r} appears twice in the vocabulary.")
        if name in {"?", "|"} or "|" in name:
            raise WithmeError(f"Target name {name!r} may not contain '|' or be '?'.")
        seen.add(name)
    return names


def tick_of(t: float | ArrayLike, start: float, dt: float) -> NDArray[np.int64]:
    """Index of the first tick whose time is at or after ``t`` (``ceil((t - start) / dt)``)."""
    with np.errstate(over="ignore"):  # 1e308 s / 0.1 s is inf, clipped below
        x = (np.asarray(t, dtype=np.float64) - start) / dt
    # clip far beyond any grid, so that huge or infinite times cannot overflow the int cast
    return np.ceil(np.clip(x, -1e15, 1e15) - _TICK_EPS).astype(np.int64)


def ticks_from_interval(
    t0: float, t1: float, start: float, dt: float, n: int | None = None
) -> tuple[int, int]:
    """Half-open tick range ``[i0, i1)`` of the ticks whose times lie in ``[t0, t1)``.

    Clipped to ``[0, n)`` when ``n`` is given.
    """
    i0, i1 = (int(v) for v in tick_of([t0, t1], start, dt))
    if n is not None:
        i0, i1 = min(max(i0, 0), n), min(max(i1, 0), n)
    return i0, max(i0, i1)


def tick_ranges(
    bounds: Sequence[tuple[float, float]], start: float, dt: float, n: int
) -> IntArray:
    """Half-open tick ranges of many intervals at once: an ``(m, 2)`` array clipped to
    ``[0, n]`` (what :func:`ticks_from_interval` gives for each)."""
    if not bounds:
        return np.zeros((0, 2), dtype=np.int64)
    ranges = np.clip(tick_of(np.asarray(bounds, dtype=np.float64), start, dt), 0, int(n))
    ranges[:, 1] = np.maximum(ranges[:, 0], ranges[:, 1])
    return ranges


def interval_from_ticks(i0: int, i1: int, start: float, dt: float) -> tuple[float, float]:
    """Time interval ``[t0, t1)`` (seconds) covered by the half-open tick range ``[i0, i1)``."""
    return start + i0 * dt, start + i1 * dt


def runs(values: ArrayLike) -> tuple[IntArray, IntArray, NDArray[np.generic]]:
    """Run-length encoding: ``(starts, ends, values)`` of maximal runs of equal values.

    Each run covers ticks ``[starts[k], ends[k])``.
    """
    v = np.asarray(values)
    if v.size == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty.copy(), v[:0]
    change = np.flatnonzero(v[1:] != v[:-1]) + 1
    starts = np.concatenate(([0], change)).astype(np.int64)
    ends = np.concatenate((change, [v.size])).astype(np.int64)
    return starts, ends, v[starts]


@dataclass(frozen=True, eq=False)
class FocusTimeline:
    """Targets in focus on a regular grid.

    Parameters
    ----------
    targets
        The vocabulary: bit ``k`` of a code stands for ``targets[k]``.
    codes
        One ``int64`` per tick: ``UNKNOWN`` (-1), ``OTHER`` (0) or a bitmask of targets.
    dt
        Tick duration, seconds.
    start
        Time of tick 0, seconds.
    """

    targets: tuple[str, ...]
    codes: IntArray
    dt: float = DEFAULT_TICK
    start: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "targets", check_targets(self.targets))
        object.__setattr__(self, "dt", check_dt(self.dt))
        start = float(self.start)
        if not math.isfinite(start):
            raise WithmeError(f"Expected a finite 'start' time, but got {self.start!r}.")
        object.__setattr__(self, "start", start)
        codes = np.asarray(self.codes)
        if codes.ndim != 1:
            raise WithmeError(f"Expected one code per tick (1-D), but got shape {codes.shape}.")
        if codes.size and not np.issubdtype(codes.dtype, np.integer):
            raise WithmeError(f"Expected integer focus codes, but got dtype {codes.dtype}.")
        codes = codes.astype(np.int64, copy=True)
        if codes.size:
            if codes.min() < UNKNOWN:
                raise WithmeError(f"Focus codes must be >= {UNKNOWN}, but got {codes.min()}.")
            allowed = (1 << len(self.targets)) - 1
            if codes.max() > allowed or np.any((codes > 0) & (codes & ~allowed) != 0):
                raise WithmeError(
                    f"A focus code names a target outside the vocabulary of "
                    f"{len(self.targets)} targets."
                )
        codes.setflags(write=False)
        object.__setattr__(self, "codes", codes)

    # -- construction -------------------------------------------------------------------
    @classmethod
    def from_intervals(
        cls,
        intervals: Iterable[tuple[float, float, Iterable[str] | None]],
        targets: Sequence[str],
        n: int,
        dt: float = DEFAULT_TICK,
        start: float = 0.0,
        fill: Literal["unknown", "other"] = "unknown",
    ) -> FocusTimeline:
        """Sample intervals ``(t0, t1, names)`` onto ``n`` ticks (half-open ``[t0, t1)``).

        ``names`` is a collection of target names (empty = other) or ``None`` (unknown).
        Ticks covered by no interval get ``fill``. Later intervals overwrite earlier ones.
        """
        vocab = check_targets(targets)
        dt = check_dt(dt)
        codes = np.full(int(n), UNKNOWN if fill == "unknown" else OTHER, dtype=np.int64)
        index = {name: k for k, name in enumerate(vocab)}
        items = list(intervals)
        ranges = tick_ranges([(t0, t1) for t0, t1, _ in items], start, dt, n)
        for (i0, i1), (_, _, names) in zip(ranges, items, strict=True):
            codes[i0:i1] = UNKNOWN if names is None else mask_from_names(names, index)
        return cls(vocab, codes, dt, start)

    @classmethod
    def from_labels(
        cls,
        labels: Sequence[Iterable[str] | None],
        targets: Sequence[str],
        dt: float = DEFAULT_TICK,
        start: float = 0.0,
    ) -> FocusTimeline:
        """One entry per tick: a collection of target names (empty = other) or ``None``."""
        vocab = check_targets(targets)
        index = {name: k for k, name in enumerate(vocab)}
        codes = np.array(
            [UNKNOWN if lab is None else mask_from_names(lab, index) for lab in labels],
            dtype=np.int64,
        )
        return cls(vocab, codes, dt, start)

    @classmethod
    def from_samples(
        cls,
        times: ArrayLike,
        codes: ArrayLike,
        targets: Sequence[str],
        n: int,
        dt: float = DEFAULT_TICK,
        start: float = 0.0,
        max_hold: float = MAX_HOLD,
    ) -> FocusTimeline:
        """Put irregular samples on the grid by sample-and-hold.

        Tick ``i`` takes the latest sample at or before its time ``t_i``, if that sample is
        at most ``max_hold`` seconds old; otherwise it is ``UNKNOWN``. ``times`` must be
        non-decreasing (seconds). This is the rule :class:`~withme.withmeness.hard.OnlineWithmeness`
        applies as samples arrive.
        """
        dt = check_dt(dt)
        t = np.asarray(times, dtype=np.float64).reshape(-1)
        c = np.asarray(codes, dtype=np.int64).reshape(-1)
        if t.shape != c.shape:
            raise WithmeError(f"Expected one code per sample, but got {c.size} for {t.size}.")
        if t.size > 1 and np.any(np.diff(t) < 0):
            raise WithmeError("Sample times must be non-decreasing.")
        tick_times = start + np.arange(int(n), dtype=np.float64) * dt
        # index of the latest sample with time <= t_i (a tolerance absorbs float error)
        idx = np.searchsorted(t, tick_times + 1e-9, side="right") - 1
        out = np.full(int(n), UNKNOWN, dtype=np.int64)
        ok = idx >= 0
        ok[ok] = tick_times[ok] - t[idx[ok]] <= max_hold + 1e-9
        out[ok] = c[idx[ok]]
        return cls(check_targets(targets), out, dt, start)

    # -- grid ----------------------------------------------------------------------------
    def __len__(self) -> int:
        return int(self.codes.size)

    @property
    def end(self) -> float:
        """End time of the last tick, seconds."""
        return self.start + len(self) * self.dt

    @property
    def times(self) -> NDArray[np.float64]:
        """Time of each tick, seconds."""
        return self.start + np.arange(len(self), dtype=np.float64) * self.dt

    def ticks(self, t0: float | None = None, t1: float | None = None) -> tuple[int, int]:
        """Half-open tick range of ``[t0, t1)``; ``None`` means the timeline's own bound."""
        lo = self.start if t0 is None else t0
        hi = self.end if t1 is None else t1
        return ticks_from_interval(lo, hi, self.start, self.dt, len(self))

    def with_codes(self, codes: ArrayLike) -> FocusTimeline:
        """The same grid and vocabulary with other codes."""
        return FocusTimeline(self.targets, np.asarray(codes), self.dt, self.start)

    # -- vocabulary -----------------------------------------------------------------------
    def mask(self, names: Iterable[str]) -> int:
        """Bitmask of a set of target names."""
        return mask_from_names(names, {name: k for k, name in enumerate(self.targets)})

    def names(self, code: int) -> tuple[str, ...] | None:
        """Target names of one code (``()`` for other, ``None`` for unknown)."""
        return names_from_mask(code, self.targets)

    def in_focus(self, target: str) -> BoolArray:
        """Per tick: is ``target`` in focus?"""
        if target not in self.targets:
            raise WithmeError(f"Unknown target {target!r}; expected one of {list(self.targets)}.")
        bit = 1 << self.targets.index(target)
        return np.asarray((self.codes > 0) & ((self.codes & bit) != 0))

    @property
    def known(self) -> BoolArray:
        """Per tick: is there an estimate (not ``UNKNOWN``)?"""
        return np.asarray(self.codes != UNKNOWN)

    def label(self, code: int) -> str:
        """Text of a code: ``?`` unknown, empty for other, ``a|b`` (as withme 0.1's focus log;
        the ``targets`` cell of today's tables is :func:`withme.data.cells.format_targets`)."""
        names = self.names(code)
        return "?" if names is None else "|".join(names)

    # -- conversions ---------------------------------------------------------------------
    def to_intervals(self) -> list[tuple[float, float, tuple[str, ...] | None]]:
        """Maximal runs as ``(t0, t1, names)`` with half-open times (``None`` = unknown)."""
        starts, ends, values = runs(self.codes)
        return [
            (*interval_from_ticks(int(a), int(b), self.start, self.dt), self.names(int(v)))
            for a, b, v in zip(starts, ends, values, strict=True)
        ]

    def to_dataframe(self) -> pd.DataFrame:
        """A DataFrame with columns ``t``, ``code``, ``targets`` and one boolean per target."""
        import pandas as pd

        data: dict[str, object] = {
            "t": self.times,
            "code": self.codes,
            "targets": self.labels(),
            "known": self.known,
        }
        for target in self.targets:
            data[target] = self.in_focus(target)
        return pd.DataFrame(data)

    def _label_table(self) -> dict[int, str]:
        return {int(c): self.label(int(c)) for c in np.unique(self.codes)}

    def labels(self) -> list[str]:
        """The label of every tick (see :meth:`label`)."""
        table = self._label_table()
        return [table[int(c)] for c in self.codes]


def mask_from_names(names: Iterable[str], index: Mapping[str, int]) -> int:
    """Bitmask of target names given their bit indices; unknown names are an error."""
    mask = 0
    for name in names:
        if name not in index:
            raise WithmeError(f"Unknown target {name!r}; expected one of {list(index)}.")
        mask |= 1 << index[name]
    return mask


def names_from_mask(code: int, targets: Sequence[str]) -> tuple[str, ...] | None:
    """Target names of a code: ``None`` for unknown, ``()`` for other."""
    if code == UNKNOWN:
        return None
    return tuple(name for k, name in enumerate(targets) if code >> k & 1)


@dataclass(frozen=True, eq=False)
class PhaseTimeline:
    """Task phase per tick: ``codes[i]`` indexes ``phases``, ``-1`` = no phase."""

    phases: tuple[str, ...]
    codes: IntArray
    dt: float = DEFAULT_TICK
    start: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "phases", tuple(str(p) for p in self.phases))
        if len(set(self.phases)) != len(self.phases):
            raise WithmeError(f"Phase names must be unique, but got {list(self.phases)}.")
        object.__setattr__(self, "dt", check_dt(self.dt))
        object.__setattr__(self, "start", float(self.start))
        codes = np.asarray(self.codes)
        if codes.ndim != 1 or (codes.size and not np.issubdtype(codes.dtype, np.integer)):
            raise WithmeError("Expected one integer phase code per tick.")
        codes = codes.astype(np.int64, copy=True)
        if codes.size and (codes.min() < -1 or codes.max() >= len(self.phases)):
            raise WithmeError("A phase code is outside the list of phases.")
        codes.setflags(write=False)
        object.__setattr__(self, "codes", codes)

    @classmethod
    def from_intervals(
        cls,
        intervals: Iterable[tuple[float, float, str]],
        n: int,
        dt: float = DEFAULT_TICK,
        start: float = 0.0,
        phases: Sequence[str] | None = None,
    ) -> PhaseTimeline:
        """Sample ``(t0, t1, phase)`` intervals onto ``n`` ticks (half-open)."""
        items = list(intervals)
        names = list(phases) if phases is not None else []
        for _, _, p in items:
            if p not in names:
                names.append(p)
        index = {p: k for k, p in enumerate(names)}
        codes = np.full(int(n), -1, dtype=np.int64)
        ranges = tick_ranges([(t0, t1) for t0, t1, _ in items], start, dt, n)
        for (i0, i1), (_, _, p) in zip(ranges, items, strict=True):
            codes[i0:i1] = index[p]
        return cls(tuple(names), codes, dt, start)

    def __len__(self) -> int:
        return int(self.codes.size)

    @property
    def times(self) -> NDArray[np.float64]:
        return self.start + np.arange(len(self), dtype=np.float64) * self.dt

    def expected(self, mapping: Mapping[str, Iterable[str]], targets: Sequence[str]) -> IntArray:
        """Expected-target bitmask per tick (0 where nothing is expected).

        Phases absent from ``mapping`` expect nothing.
        """
        index = {name: k for k, name in enumerate(check_targets(targets))}
        lut = np.zeros(len(self.phases) + 1, dtype=np.int64)  # last slot: no phase
        for k, phase in enumerate(self.phases):
            if phase in mapping:
                lut[k] = mask_from_names(mapping[phase], index)
        return np.asarray(lut[self.codes], dtype=np.int64)  # -1 picks the last slot

    def to_intervals(self) -> list[tuple[float, float, str | None]]:
        """Maximal runs as ``(t0, t1, phase)``; ``None`` where no phase is active."""
        starts, ends, values = runs(self.codes)
        return [
            (
                *interval_from_ticks(int(a), int(b), self.start, self.dt),
                None if v < 0 else self.phases[int(v)],
            )
            for a, b, v in zip(starts, ends, values, strict=True)
        ]

    def labels(self) -> list[str]:
        """Phase name per tick (empty string where none)."""
        table = [*self.phases, ""]
        return [table[int(c)] for c in self.codes]


GazeShiftRule = Literal["other", "any"]


def filter_gaze_shifts(
    focus: FocusTimeline, threshold: float = GAZE_SHIFT_THRESHOLD, rule: GazeShiftRule = "other"
) -> FocusTimeline:
    """Remove short gaze shifts, as the HRI 2016 analysis did.

    A run shorter than ``threshold`` seconds whose neighbours on both sides are targets
    (not other, not unknown) takes the value of the run before it.

    * ``rule="other"`` (the paper): only runs of ``OTHER`` are filled.
    * ``rule="any"``: any short episode between two targets is filled, where an episode
      is a maximal sequence of consecutive short runs of targets or other (never unknown):
      a burst of quick glances between two targets joins the target before it.

    "Shorter than" is strict: with 0.1 s ticks and 0.5 s, runs of 1 to 4 ticks are filled.
    """
    if rule not in ("other", "any"):
        raise WithmeError(f"Expected gaze-shift rule 'other' or 'any', but got {rule!r}.")
    threshold = float(threshold)
    if not math.isfinite(threshold) or threshold < 0:
        raise WithmeError(f"Expected a gaze-shift threshold >= 0 s, but got {threshold!r}.")
    max_ticks = math.ceil(threshold / focus.dt - _TICK_EPS) - 1  # longest run still filled
    if max_ticks < 1 or len(focus) < 3:
        return focus
    starts, ends, values = runs(focus.codes)
    values = values.astype(np.int64)
    short = (ends - starts) <= max_ticks
    fillable = short & (values == OTHER if rule == "other" else values != UNKNOWN)
    codes = focus.codes.copy()
    k, n_runs = 0, len(values)
    while k < n_runs:
        if not fillable[k]:
            k += 1
            continue
        last = k
        if rule == "any":  # the whole burst of short runs
            while last + 1 < n_runs and fillable[last + 1]:
                last += 1
        if 0 < k and last + 1 < n_runs and values[k - 1] > 0 and values[last + 1] > 0:
            codes[starts[k] : ends[last]] = values[k - 1]
        k = last + 1
    return focus.with_codes(codes)
