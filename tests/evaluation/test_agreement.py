"""Agreement, Cohen's kappa, tracking rate and correlations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from withme.data.timeline import OTHER, UNKNOWN, FocusTimeline, PhaseTimeline
from withme.errors import WithmeError
from withme.evaluation.agreement import (
    AgreementRow,
    agreement,
    cohen_kappa,
    compare_codings,
    mean_sd,
    pearson,
    tracking_rate,
)
from withme.evaluation.statistics import cohen_kappa_labels, krippendorff_alpha_nominal

TARGETS = ("A", "B", "C")
A, B, C = 1, 2, 4


def tl(codes: list[int]) -> FocusTimeline:
    return FocusTimeline(TARGETS, np.array(codes, dtype=np.int64), 0.1)


def test_identical_codings_give_kappa_one_and_full_agreement() -> None:
    coding = tl([A, A, B, OTHER, C, C, A | B, B])
    assert agreement(coding, coding) == 1.0
    assert cohen_kappa(coding, coding) == pytest.approx(1.0)


def test_kappa_hand_computed() -> None:
    # 10 ticks, two raters, categories A and B:
    #   both A: 4, both B: 2, est A / ref B: 3, est B / ref A: 1
    est = tl([A] * 4 + [B] * 2 + [A] * 3 + [B] * 1)
    ref = tl([A] * 4 + [B] * 2 + [B] * 3 + [A] * 1)
    p_o = 6 / 10
    p_e = (7 / 10) * (5 / 10) + (3 / 10) * (5 / 10)
    assert agreement(est, ref) == pytest.approx(p_o)
    assert cohen_kappa(est, ref) == pytest.approx((p_o - p_e) / (1 - p_e))


def test_two_codings_overall_per_target_and_per_phase() -> None:
    # 8 ticks; tick 7 unknown for b: 7 compared. Phases: p on 0-3, q on 4-6, r on 7 only.
    a = tl([A, A, B, B, OTHER, C, A | B, A])
    b = tl([A, B, B, B, OTHER, A, A | B, UNKNOWN])
    phases = PhaseTimeline(("p", "q", "r"), np.array([0, 0, 0, 0, 1, 1, 1, 2]), 0.1)
    rows = compare_codings(a, b, phases)
    assert [(r.scope, r.name, r.ticks) for r in rows] == [
        ("all", "all", 7), ("target", "A", 7), ("target", "B", 7), ("target", "C", 7),
        ("phase", "p", 4), ("phase", "q", 3)]  # r: nothing compared, no row
    x, y = a.codes[:7], b.codes[:7]
    assert rows[0] == AgreementRow("all", "all", 7, 5 / 7, cohen_kappa_labels(x, y),
                                   krippendorff_alpha_nominal(x, y))
    assert rows[0].kappa == cohen_kappa(a, b)
    # A in focus: a 1 1 0 0 0 0 1, b 1 0 0 0 0 1 1: agree on 5 of 7
    in_a = [True, True, False, False, False, False, True]
    in_b = [True, False, False, False, False, True, True]
    assert rows[1].agreement == pytest.approx(5 / 7)
    assert rows[1].kappa == cohen_kappa_labels(in_a, in_b)
    assert rows[3].agreement == pytest.approx(6 / 7)  # C: only tick 5 differs
    assert rows[4].agreement == pytest.approx(3 / 4) and rows[5].agreement == pytest.approx(2 / 3)
    assert [r.scope for r in compare_codings(a, b, None)] == ["all", "target", "target", "target"]
    none = compare_codings(tl([UNKNOWN, A]), tl([B, UNKNOWN]), None)[0]
    assert none.ticks == 0 and math.isnan(none.agreement) and math.isnan(none.kappa)


def test_unknown_ticks_are_not_compared() -> None:
    est = tl([A, UNKNOWN, B, B, UNKNOWN])
    ref = tl([A, A, UNKNOWN, C, UNKNOWN])
    # compared: ticks 0 (agree) and 3 (disagree)
    assert agreement(est, ref) == 0.5
    assert math.isnan(agreement(tl([UNKNOWN, A]), tl([B, UNKNOWN])))


def test_other_is_a_category_like_any_target() -> None:
    assert agreement(tl([OTHER, OTHER, A]), tl([OTHER, A, A])) == pytest.approx(2 / 3)


def test_tracking_rate() -> None:
    assert tracking_rate(tl([A, UNKNOWN, OTHER, UNKNOWN])) == 0.5


def test_grids_must_match() -> None:
    with pytest.raises(WithmeError, match="must share one grid"):
        agreement(tl([A, A]), tl([A, A, A]))
    other_vocab = FocusTimeline(("A", "B", "D"), np.zeros(2, dtype=np.int64))
    with pytest.raises(WithmeError, match="must share targets"):
        agreement(tl([A, A]), other_vocab)


def test_pearson_matches_scipy_ignoring_undefined_values() -> None:
    rng = np.random.default_rng(1)
    x = rng.normal(size=50)
    y = 0.5 * x + rng.normal(size=50)
    x_nan = x.copy()
    x_nan[[3, 7]] = np.nan
    ref = stats.pearsonr(np.delete(x, [3, 7]), np.delete(y, [3, 7]))
    got = pearson(x_nan, y)
    assert got.df == 46
    assert got.r == pytest.approx(ref.statistic) and got.p == pytest.approx(ref.pvalue)
    assert str(pearson([1, 2, 3, 4], [1, 2, 3, 5])).startswith("r(2) = 0.98")
    assert math.isnan(pearson([1, 1, 1], [1, 2, 3]).r)


def test_mean_and_sample_sd() -> None:
    m, s = mean_sd([1.0, 2.0, 3.0, float("nan")])
    assert m == 2.0 and s == pytest.approx(1.0)
