"""Comparing an estimate of the focus with a reference (e.g. a manual video coding).

All measures work per tick on two :class:`~withme.data.timeline.FocusTimeline` of one grid, over
the ticks where both are known. Two ticks agree when they hold exactly the same set of
targets (*other* = the empty set). Statistics in NumPy (:mod:`withme.evaluation.statistics`),
checked
against scikit-learn and SciPy in the tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from withme.data.timeline import FocusTimeline, PhaseTimeline
from withme.errors import WithmeError


def _check_same_grid(a: FocusTimeline, b: FocusTimeline) -> None:
    if len(a) != len(b) or abs(a.dt - b.dt) > 1e-12 or abs(a.start - b.start) > 1e-9:
        raise WithmeError(
            f"Timelines must share one grid, but got {len(a)} ticks of {a.dt} s from {a.start} s "
            f"and {len(b)} ticks of {b.dt} s from {b.start} s."
        )
    if a.targets != b.targets:
        raise WithmeError(f"Timelines must share targets: {a.targets} vs {b.targets}.")


def tracking_rate(focus: FocusTimeline) -> float:
    """Fraction of ticks with an estimate (not unknown); NaN for an empty timeline."""
    return float(np.mean(focus.known)) if len(focus) else math.nan


def compared_ticks(estimate: FocusTimeline, reference: FocusTimeline) -> np.ndarray:
    """Boolean mask of the ticks where both timelines are known."""
    _check_same_grid(estimate, reference)
    return np.asarray(estimate.known & reference.known)


#: Per-tick agreement states of :func:`tick_agreement`.
AGREE, DISAGREE, NOT_COMPARED = 1, 0, -1


def tick_agreement(estimate: FocusTimeline, reference: FocusTimeline) -> np.ndarray:
    """Per tick: ``AGREE`` (1), ``DISAGREE`` (0), or ``NOT_COMPARED`` (-1: either unknown).

    Compared where both are known; agreed where both hold the same set of targets.
    """
    both = compared_ticks(estimate, reference)
    out = np.full(len(estimate), NOT_COMPARED, dtype=np.int64)
    out[both] = np.where(estimate.codes[both] == reference.codes[both], AGREE, DISAGREE)
    return out


def agreement(estimate: FocusTimeline, reference: FocusTimeline) -> float:
    """Fraction of the compared ticks where both hold the same targets (NaN if none)."""
    states = tick_agreement(estimate, reference)
    compared = states != NOT_COMPARED
    if not compared.any():
        return math.nan
    return float(np.mean(states[compared] == AGREE))


def cohen_kappa(estimate: FocusTimeline, reference: FocusTimeline) -> float:
    """Cohen's kappa between the two codings over the compared ticks (NaN if none; 1 when
    both hold one and the same category throughout). Equal to scikit-learn's
    ``cohen_kappa_score`` (tested), computed here from the confusion matrix with NumPy."""
    from withme.evaluation.statistics import cohen_kappa_labels

    both = compared_ticks(estimate, reference)
    return cohen_kappa_labels(estimate.codes[both], reference.codes[both])


@dataclass(frozen=True)
class AgreementRow:
    """Two codings over one scope (``all``, a ``target``, or a ``phase``) named ``name``:
    compared ticks, raw agreement (fraction), Cohen's kappa, Krippendorff's alpha (nominal);
    NaN where no tick is compared. See :func:`compare_codings`."""

    scope: str
    name: str
    ticks: int
    agreement: float
    kappa: float
    alpha: float


def compare_codings(
    a: FocusTimeline, b: FocusTimeline, phases: PhaseTimeline | None
) -> list[AgreementRow]:
    """Agreement of two codings of one grid (e.g. two coders), per tick where both are
    known: overall (``all``), per target (in focus or not) and per phase of ``phases``
    (a phase without a compared tick has no row)."""
    from withme.evaluation.statistics import cohen_kappa_labels, krippendorff_alpha_nominal

    both = compared_ticks(a, b)

    def row(scope: str, name: str, x: np.ndarray, y: np.ndarray) -> AgreementRow:
        n = int(x.size)
        agree = float(np.mean(x == y)) if n else math.nan
        return AgreementRow(scope, name, n, agree, cohen_kappa_labels(x, y),
                            krippendorff_alpha_nominal(x, y))

    rows = [row("all", "all", a.codes[both], b.codes[both])]
    for target in a.targets:
        rows.append(row("target", target, a.in_focus(target)[both], b.in_focus(target)[both]))
    if phases is not None:
        for k, phase in enumerate(phases.phases):
            m = both & (phases.codes == k)
            if m.any():
                rows.append(row("phase", phase, a.codes[m], b.codes[m]))
    return rows


@dataclass(frozen=True)
class Correlation:
    """Pearson's r with its degrees of freedom (n - 2) and two-sided p-value."""

    r: float
    df: int
    p: float

    def __str__(self) -> str:
        if math.isnan(self.r):
            return f"r({self.df}) = n/a"
        p = "p < .001" if self.p < 0.001 else f"p = {self.p:.3f}"
        return f"r({self.df}) = {self.r:.2f}, {p}"


def pearson(x: ArrayLike, y: ArrayLike) -> Correlation:
    """Pearson correlation over the pairs where both values are finite; the p-value from
    Student's t with n - 2 df (as ``scipy.stats.pearsonr``, to 1e-12; NumPy only)."""
    from withme.evaluation.statistics import pearson_p

    a = np.asarray(x, dtype=np.float64)
    b = np.asarray(y, dtype=np.float64)
    if a.shape != b.shape:
        raise WithmeError(f"Expected two series of one length, but got {a.size} and {b.size}.")
    ok = np.isfinite(a) & np.isfinite(b)
    n = int(ok.sum())
    if n < 3 or np.ptp(a[ok]) == 0 or np.ptp(b[ok]) == 0:
        return Correlation(math.nan, max(n - 2, 0), math.nan)
    u, v = a[ok] - a[ok].mean(), b[ok] - b[ok].mean()
    r = float(np.dot(u, v) / math.sqrt(float(np.dot(u, u)) * float(np.dot(v, v))))
    r = max(-1.0, min(1.0, r))
    return Correlation(r, n - 2, pearson_p(r, n - 2))


def mean_sd(values: ArrayLike) -> tuple[float, float]:
    """Mean and sample standard deviation (ddof = 1) of the finite values."""
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return math.nan, math.nan
    return float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else math.nan
