"""Statistics against SciPy, scikit-learn, krippendorff and arch; bootstrap coverage and the
false-positive rate of the overlap-aware sliding-correlation test on generated sessions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from withme.data.config import StudyConfig
from withme.data.session import SessionData
from withme.data.timeline import FocusTimeline, PhaseTimeline
from withme.evaluation.statistics import (
    block_bootstrap_sums,
    cohen_kappa_labels,
    effective_n,
    kappa_from_confusion,
    kappa_from_counts,
    krippendorff_alpha_nominal,
    pearson_p,
    politis_white_block,
    t_sf2,
)
from withme.evaluation.study import analyze_session

CFG = StudyConfig(name="g", targets=("Robot", "Tablet"), phases={"task": ("Robot",)})
MEAN_IN, MEAN_OUT = 30, 15  # mean run lengths (ticks) on / off the expected target
P_TRUE = MEAN_IN / (MEAN_IN + MEAN_OUT)  # the process's W


def alternating(rng: np.random.Generator, n: int) -> np.ndarray:
    """Runs of Robot (expected) and Tablet with geometric lengths: a stationary two-state
    Markov chain whose long-run share of Robot is ``P_TRUE``."""
    out = np.empty(n, dtype=np.int64)
    state = bool(rng.random() < P_TRUE)
    i = 0
    while i < n:
        length = int(rng.geometric(1 / (MEAN_IN if state else MEAN_OUT)))
        out[i : i + length] = 1 if state else 2
        i += length
        state = not state
    return out


def one_phase(n: int) -> PhaseTimeline:
    return PhaseTimeline(("task",), np.zeros(n, dtype=np.int64), 0.1)


def test_t_and_pearson_p_match_scipy() -> None:
    from scipy import stats

    for df in (1, 2, 5, 30, 973, 41.7):
        for t in (0.0, 0.3, 1.0, 2.2, 6.0, 40.0):
            assert t_sf2(t, df) == pytest.approx(2 * stats.t.sf(t, df), rel=1e-10, abs=1e-300)
    rng = np.random.default_rng(0)
    x = rng.normal(size=50)
    y = 0.3 * x + rng.normal(size=50)
    res = stats.pearsonr(x, y)
    assert pearson_p(float(res.statistic), 48) == pytest.approx(res.pvalue, rel=1e-9)


def test_kappa_and_alpha_match_scikit_learn_and_krippendorff() -> None:
    krippendorff = pytest.importorskip("krippendorff")
    from sklearn.metrics import cohen_kappa_score

    rng = np.random.default_rng(1)
    for k in (2, 3, 6):
        a = rng.integers(0, k, 400)
        b = np.where(rng.random(400) < 0.6, a, rng.integers(0, k, 400))
        assert cohen_kappa_labels(a, b) == pytest.approx(cohen_kappa_score(a, b), abs=1e-12)
        ref = krippendorff.alpha(reliability_data=np.vstack([a, b]).astype(float),
                                 level_of_measurement="nominal")
        assert krippendorff_alpha_nominal(a, b) == pytest.approx(ref, abs=1e-12)


def test_kappa_and_alpha_by_hand() -> None:
    # 10 items; coders agree on 8: a = 5 x 0, 5 x 1; b flips one of each.
    a = [0, 0, 0, 0, 0, 1, 1, 1, 1, 1]
    b = [0, 0, 0, 0, 1, 1, 1, 1, 1, 0]
    # p_o = 0.8, p_e = 0.5: kappa = 0.6
    assert cohen_kappa_labels(a, b) == pytest.approx(0.6)
    # coincidences: n = 20, n_0 = n_1 = 10, D_o = 4/20, D_e = (400 - 200) / (20 * 19)
    assert krippendorff_alpha_nominal(a, b) == pytest.approx(1 - 0.2 / (200 / 380))
    assert cohen_kappa_labels(a, a) == 1.0 and krippendorff_alpha_nominal(a, a) == 1.0
    assert math.isnan(cohen_kappa_labels([], []))


def test_kappa_from_counts_is_the_kappa_of_each_confusion_matrix() -> None:
    # resamples of a bootstrap: one kappa per row of counts, each equal to the matrix's
    rng = np.random.default_rng(3)
    matrices = [rng.integers(0, 9, (3, 3)) for _ in range(50)]
    matrices += [np.array([[7, 0], [0, 0]]), np.zeros((2, 2), np.int64), np.eye(2) * 4]
    agreed = [np.trace(m) for m in matrices]
    total = [m.sum() for m in matrices]
    rows = [np.pad(m.sum(axis=1), (0, 3 - len(m))) for m in matrices]
    cols = [np.pad(m.sum(axis=0), (0, 3 - len(m))) for m in matrices]
    got = kappa_from_counts(agreed, total, rows, cols)
    want = [kappa_from_confusion(m) for m in matrices]
    np.testing.assert_array_equal(got, want)  # bit for bit, NaN where empty
    assert got[-3] == 1.0 and math.isnan(got[-2]) and got[-1] == 1.0
    assert kappa_from_confusion([[3, 1], [1, 5]]) == pytest.approx(
        (0.8 - (4 * 4 + 6 * 6) / 100) / (1 - (4 * 4 + 6 * 6) / 100))


def test_kappa_of_of_withme_0_1_is_kappa_from_confusion() -> None:
    import withme.evaluation.frames as frames

    with pytest.warns(DeprecationWarning, match="kappa_from_confusion"):
        assert frames.kappa_of is kappa_from_confusion
    with pytest.raises(AttributeError):
        frames.no_such_name  # noqa: B018


def test_block_length_matches_arch() -> None:
    arch = pytest.importorskip("arch.bootstrap")
    rng = np.random.default_rng(2)
    e = rng.normal(size=5000)
    ar = np.zeros_like(e)
    for i in range(1, e.size):
        ar[i] = 0.8 * ar[i - 1] + e[i]
    runs = np.repeat(rng.random(250) < 0.5, 20).astype(float)
    for x in (ar, runs, rng.normal(size=3000)):
        ref = float(arch.optimal_block_length(x)["circular"].iloc[0])
        b_max = math.ceil(min(3 * math.sqrt(x.size), x.size / 3))
        # within one tick (arch rounds its autocovariances' lags differently)
        assert abs(politis_white_block(x) - max(1.0, min(ref, b_max))) <= 1.0


def test_block_bootstrap_sums_are_sums_of_whole_blocks() -> None:
    x = np.arange(10, dtype=float)
    sums = block_bootstrap_sums(x, 10, 3, np.random.default_rng(0))
    # one block of the whole (circular) series: every resample sums to 45
    assert sums.shape == (3, 1) and np.allclose(sums, 45.0)
    sums = block_bootstrap_sums(np.ones((100, 2)), 7, 50, np.random.default_rng(0))
    assert np.allclose(sums, 7 * round(100 / 7))
    # many short blocks take the counting path: still whole blocks, and the iid bootstrap
    # of a mean when the block is one tick (mean of the resampled sums -> n * mean)
    x = np.arange(1000, dtype=float)
    sums = block_bootstrap_sums(np.stack([x, np.ones(1000)], axis=1), 1, 2000,
                                np.random.default_rng(1))
    assert np.allclose(sums[:, 1], 1000)
    assert sums[:, 0].mean() == pytest.approx(x.sum(), rel=0.01)
    assert sums[:, 0].std() == pytest.approx(x.std() * math.sqrt(1000), rel=0.05)


def test_bootstrap_interval_covers_the_known_w_in_about_95_percent() -> None:
    # 200 generated 20-minute sessions (12,000 ticks) whose process has W = 2/3
    rng = np.random.default_rng(123)
    n, reps, covered = 12_000, 200, 0
    for k in range(reps):
        focus = FocusTimeline(CFG.targets, alternating(rng, n), 0.1)
        result = analyze_session(SessionData("g", focus, one_phase(n)), CFG, seed=k)
        ci = result.interval("withmeness_robot")
        covered += ci.lo <= P_TRUE <= ci.hi
    # measured: 0.915 here, 0.934 over 500 sessions (block bootstrap percentile intervals
    # are known to cover slightly less than nominal at this effective sample size)
    assert 0.90 <= covered / reps <= 0.985


def test_overlap_aware_sliding_test_holds_its_false_positive_rate() -> None:
    # two independent focus series: the sliding W series are uncorrelated by construction
    rng = np.random.default_rng(7)
    n, reps = 6000, 300
    rejected = naive = 0
    for _ in range(reps):
        a = FocusTimeline(CFG.targets, alternating(rng, n), 0.1)
        b = FocusTimeline(CFG.targets, alternating(rng, n), 0.1)
        r = analyze_session(SessionData("g", a, one_phase(n), b), CFG, resamples=0)
        rejected += r.sliding_test.p < 0.05
        naive += r.sliding_r.p < 0.05
    assert 0.02 <= rejected / reps <= 0.08
    assert naive / reps > 0.4  # the 571 windows taken as independent: far too many


def test_effective_n_of_white_noise_is_close_to_n() -> None:
    rng = np.random.default_rng(3)
    assert effective_n(rng.normal(size=2000), rng.normal(size=2000)) > 1500
