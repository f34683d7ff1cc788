"""Comparing a focus table with a per-frame manual coding: agreement, kappa, confusion.

Both sides are focus codes over the targets of a study configuration (see
:mod:`withme.data.timeline`: ``-1`` unknown, ``0`` other, else a bitmask of targets). A frame is
compared when both are known; two frames agree when they hold the same set of targets.
Cohen's kappa is that of the confusion matrix,
:func:`~withme.evaluation.statistics.kappa_from_confusion`. Names resolve through the
configuration's labels; a label with ``*``, ``?`` or ``[`` is a pattern (:mod:`fnmatch`), so
that e.g. ``"person_*"`` stands for every person target of a focus table. Only numpy.
"""

from __future__ import annotations

import fnmatch
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from withme._moved import renamed
from withme.data.config import StudyConfig
from withme.data.timeline import OTHER, UNKNOWN, mask_from_names
from withme.errors import WithmeError
from withme.evaluation.statistics import kappa_from_confusion

IntArray = NDArray[np.int64]


def resolve(config: StudyConfig, name: str) -> tuple[str, ...] | None:
    """The targets a name or label means (``()`` other, ``None`` unknown); ``KeyError`` when
    the configuration does not know it, not even as a pattern."""
    if config.knows(name):
        return config.resolve(name)
    key = name.strip().casefold()
    for target, labels in config.aliases.items():
        for label in labels:
            if any(c in label for c in "*?[") and fnmatch.fnmatchcase(key, label.casefold()):
                return (target,)
    raise KeyError(name)


def code_of(config: StudyConfig, names: Iterable[str] | None) -> int:
    """The focus code of a set of names (``None`` = unknown); ``KeyError`` for an unknown name."""
    if names is None:
        return UNKNOWN
    targets: list[str] = []
    for name in names:
        meaning = resolve(config, name)
        if meaning is None:
            return UNKNOWN
        targets.extend(meaning)
    index = {t: k for k, t in enumerate(config.targets)}
    return mask_from_names(targets, index) if targets else OTHER


def match_times(reference: ArrayLike, estimate: ArrayLike, tolerance: float) -> IntArray:
    """Per reference time, the index of the nearest estimate time within ``tolerance``
    seconds, or -1. ``estimate`` must be sorted."""
    r = np.asarray(reference, dtype=np.float64).reshape(-1)
    e = np.asarray(estimate, dtype=np.float64).reshape(-1)
    if e.size == 0:
        return np.full(r.size, -1, dtype=np.int64)
    hi = np.clip(np.searchsorted(e, r), 1, max(e.size - 1, 1))
    lo = hi - 1
    if e.size == 1:
        lo = hi = np.zeros(r.size, dtype=np.int64)
    best = np.where(np.abs(e[lo] - r) <= np.abs(e[hi] - r), lo, hi)
    return np.where(np.abs(e[best] - r) <= tolerance + 1e-12, best, -1).astype(np.int64)


def category_name(code: int, targets: Sequence[str]) -> str:
    """A readable name of a focus code: the targets joined by ``|``, or ``other``."""
    if code == UNKNOWN:
        return "unknown"
    if code == OTHER:
        return "other"
    return "|".join(t for k, t in enumerate(targets) if code >> k & 1)


@dataclass(frozen=True)
class FocusComparison:
    """One person's focus against a coding: ``confusion[i, j]`` counts frames coded
    ``categories[i]`` and estimated ``categories[j]`` (compared frames only)."""

    person: str
    categories: tuple[str, ...]
    confusion: IntArray
    unknown: int  # coded frames not compared (either side unknown)

    @property
    def compared(self) -> int:
        return int(self.confusion.sum())

    @property
    def agreement(self) -> float:
        n = self.compared
        return float(np.trace(self.confusion)) / n if n else math.nan

    @property
    def kappa(self) -> float:
        return kappa_from_confusion(self.confusion)


def compare_codes(
    person: str, reference: ArrayLike, estimate: ArrayLike, targets: Sequence[str]
) -> FocusComparison:
    """Compare per-frame codes (same length): the coding ``reference`` and an ``estimate``."""
    ref = np.asarray(reference, dtype=np.int64).reshape(-1)
    est = np.asarray(estimate, dtype=np.int64).reshape(-1)
    if ref.shape != est.shape:
        raise WithmeError(f"Expected codes of one length, but got {ref.size} and {est.size}.")
    both = (ref != UNKNOWN) & (est != UNKNOWN)
    codes = np.unique(np.concatenate([ref[both], est[both]]))
    codes = np.concatenate([codes[codes > 0], codes[codes == OTHER]])  # targets, then other
    where = {int(c): k for k, c in enumerate(codes)}
    m = np.zeros((codes.size, codes.size), dtype=np.int64)
    for a, b in zip(ref[both].tolist(), est[both].tolist(), strict=True):
        m[where[a], where[b]] += 1
    names = tuple(category_name(int(c), targets) for c in codes)
    return FocusComparison(person, names, m, int(np.count_nonzero(~both)))


def format_comparison(c: FocusComparison) -> str:
    """A plain-text block: agreement, kappa and the confusion matrix of one person."""
    lines = [
        f"person {c.person}: {c.compared} frames compared ({c.unknown} not: unknown), "
        f"agreement {c.agreement:.3f}, Cohen's kappa {c.kappa:.3f}",
        "  confusion (rows: coding, columns: estimate)",
    ]
    width = max([len(n) for n in c.categories] + [6])
    lines.append("  " + " " * width + "".join(f" {n:>{width}}" for n in c.categories))
    for name, row in zip(c.categories, c.confusion.tolist(), strict=True):
        lines.append(f"  {name:>{width}}" + "".join(f" {v:>{width}d}" for v in row))
    return "\n".join(lines)


# withme 0.1's withme.focuseval.kappa_of: the one kappa of a confusion matrix (withme._moved)
__getattr__ = renamed(__name__, {"kappa_of": "withme.evaluation.statistics:kappa_from_confusion"})
