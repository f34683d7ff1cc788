"""Statistics for per-tick series: t-test p-values, kappa and alpha, block bootstrap, and a
correlation test for autocorrelated series. NumPy only (imports in milliseconds).

* :func:`t_sf2` is the two-sided p-value of Student's t, from the regularised incomplete
  beta function (continued fraction, Numerical Recipes 6.4); it matches SciPy to 1e-12.
* :func:`cohen_kappa_labels` and :func:`krippendorff_alpha_nominal` are the agreement
  coefficients of two coders over one set of items (nominal categories); every kappa of
  withme is :func:`kappa_from_counts` (:func:`kappa_from_confusion` of a confusion matrix).
* :func:`politis_white_block` is the automatic block length of Politis & White (2004) with
  the correction of Patton, Politis & White (2009), for the circular block bootstrap.
* :func:`block_bootstrap_sums` draws circular block bootstrap resamples (Politis & Romano
  1992) of per-tick indicator columns, vectorised: one cumulative sum and one gather.
* :func:`effective_n` is the effective number of independent pairs of two autocorrelated
  series (Bartlett 1935; Pyper & Peterman 1998), for a correlation test that respects the
  overlap of sliding windows.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


# -- Student's t ----------------------------------------------------------------------------
def _betacf(a: float, b: float, x: float) -> float:
    """Continued fraction of the incomplete beta function (modified Lentz)."""
    tiny, eps = 1e-300, 1e-15
    qab, qap, qam = a + b, a + 1.0, a - 1.0
    c, d = 1.0, 1.0 - qab * x / qap
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 10_000):
        m2 = 2 * m
        aa = m * (b - m) * x / ((qam + m2) * (a + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + aa / c
        c = c if abs(c) > tiny else tiny
        h *= d * c
        aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + aa / c
        c = c if abs(c) > tiny else tiny
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < eps:
            break
    return h


def betainc(a: float, b: float, x: float) -> float:
    """Regularised incomplete beta function ``I_x(a, b)``, ``0 <= x <= 1``."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    ln = math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) \
        + b * math.log1p(-x)
    front = math.exp(ln)
    if x < (a + 1.0) / (a + b + 2.0):
        return front * _betacf(a, b, x) / a
    return 1.0 - front * _betacf(b, a, 1.0 - x) / b


def t_sf2(t: float, df: float) -> float:
    """Two-sided p-value ``P(|T| >= |t|)`` of Student's t with ``df`` degrees of freedom."""
    if not math.isfinite(t) or df <= 0:
        return 0.0 if math.isinf(t) and df > 0 else math.nan
    return betainc(df / 2.0, 0.5, df / (df + t * t))


def pearson_p(r: float, df: float) -> float:
    """Two-sided p-value of Pearson's r with ``df`` (= pairs - 2) degrees of freedom."""
    if not math.isfinite(r) or df <= 0:
        return math.nan
    if abs(r) >= 1.0:
        return 0.0
    return t_sf2(r * math.sqrt(df / (1.0 - r * r)), df)


# -- two coders -----------------------------------------------------------------------------
def _dense_pair(a: ArrayLike, b: ArrayLike) -> tuple[NDArray[np.int64], NDArray[np.int64], int]:
    x, y = np.asarray(a).ravel(), np.asarray(b).ravel()
    if x.shape != y.shape:
        raise ValueError(f"Expected two codings of one length, got {x.size} and {y.size}.")
    _, dense = np.unique(np.concatenate([x, y]), return_inverse=True)
    dense = dense.reshape(-1).astype(np.int64)
    k = int(dense.max()) + 1 if dense.size else 0
    return dense[: x.size], dense[x.size :], k


def confusion(a: ArrayLike, b: ArrayLike) -> tuple[NDArray[np.int64], NDArray[np.generic]]:
    """Confusion matrix of two codings (rows: ``a``, columns: ``b``) over their categories
    (sorted), and the categories."""
    x, y = np.asarray(a).ravel(), np.asarray(b).ravel()
    cats = np.unique(np.concatenate([x, y]))
    da, db, k = _dense_pair(x, y)
    m = np.bincount(da * k + db, minlength=k * k).reshape(k, k) if k else np.zeros((0, 0),
                                                                                 np.int64)
    return m.astype(np.int64), cats


def cohen_kappa_labels(a: ArrayLike, b: ArrayLike) -> float:
    """Cohen's kappa of two codings of the same items (NaN for no item; 1 when both use a
    single, identical category: perfect agreement, chance agreement undefined)."""
    return kappa_from_confusion(confusion(a, b)[0])


def kappa_from_confusion(matrix: ArrayLike) -> float:
    """Cohen's kappa of a square confusion matrix of counts (NaN when it is empty; 1 when
    both codings use one and the same category throughout): :func:`kappa_from_counts` of
    its trace and its row and column sums."""
    m = np.asarray(matrix, dtype=np.float64)
    n = m.sum()
    if n == 0:
        return math.nan
    return float(kappa_from_counts(np.trace(m), n, m.sum(axis=1), m.sum(axis=0)))


def kappa_from_counts(
    agreed: ArrayLike, total: ArrayLike, counts_a: ArrayLike, counts_b: ArrayLike
) -> FloatArray:
    """Cohen's kappa from counts, element-wise over any leading axes (e.g. bootstrap
    resamples): the one home of the formula.

    ``agreed`` items of ``total`` are coded alike; ``counts_a`` and ``counts_b`` (last axis:
    the categories) count each coder's items per category. ``kappa = (p_o - p_e) / (1 -
    p_e)`` with ``p_o = agreed / total`` and ``p_e = sum(counts_a * counts_b) / total^2``;
    NaN where ``total`` is 0; 1 where ``p_e`` is 1 and ``p_o`` too (both coders use one
    and the same category throughout), NaN where ``p_e`` is 1 and ``p_o`` is not.
    """
    a = np.asarray(agreed, dtype=np.float64)
    n = np.asarray(total, dtype=np.float64)
    ca = np.asarray(counts_a, dtype=np.float64)
    cb = np.asarray(counts_b, dtype=np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        p_o = a / n
        p_e = np.sum(ca * cb, axis=-1) / (n * n)
        kappa = np.where(p_e < 1.0, (p_o - p_e) / (1.0 - p_e),
                         np.where(p_o >= 1.0, 1.0, math.nan))
    return np.asarray(np.where(n == 0, math.nan, kappa), dtype=np.float64)


def krippendorff_alpha_nominal(a: ArrayLike, b: ArrayLike) -> float:
    """Krippendorff's alpha, nominal data, two coders, every item coded by both.

    ``alpha = 1 - D_o / D_e`` from the coincidence matrix (Krippendorff 2011, "Computing
    Krippendorff's alpha-reliability"): ``D_o`` the observed and ``D_e`` the expected
    disagreement. NaN for no item; 1 when every value is one category.
    """
    m, _ = confusion(a, b)
    n_items = int(m.sum())
    if n_items == 0:
        return math.nan
    coincidence = (m + m.T).astype(np.float64)  # each item gives both ordered pairs
    n = 2.0 * n_items
    n_c = coincidence.sum(axis=1)
    d_o = (n - np.trace(coincidence)) / n
    d_e = (n * n - float(n_c @ n_c)) / (n * (n - 1.0))
    if d_e <= 0:
        return 1.0
    return float(1.0 - d_o / d_e)


# -- block bootstrap --------------------------------------------------------------------------
def autocorrelation(x: ArrayLike, max_lag: int | None = None) -> FloatArray:
    """Sample autocorrelation (biased estimator, divided by n) for lags 0..max_lag (FFT)."""
    v = np.asarray(x, dtype=np.float64).ravel()
    n = v.size
    lags = n - 1 if max_lag is None else min(int(max_lag), n - 1)
    if n < 2:
        return np.ones(1)
    v = v - v.mean()
    size = 1 << int(2 * n - 1).bit_length()
    f = np.fft.rfft(v, size)
    acov = np.fft.irfft(f * np.conj(f), size)[: lags + 1]
    if acov[0] <= 0:
        out = np.zeros(lags + 1)
        out[0] = 1.0
        return out
    return np.asarray(acov / acov[0], dtype=np.float64)


def politis_white_block(x: ArrayLike) -> int:
    """Block length (ticks) for the circular block bootstrap of the mean of ``x``.

    Politis & White (2004), corrected by Patton, Politis & White (2009): the flat-top
    lag window's bandwidth ``M = 2 m`` where ``m`` is the first lag after which ``K_N =
    max(5, sqrt(log10 n))`` autocorrelations in a row are insignificant (``|rho| < 2
    sqrt(log10 n / n)``); then ``b = (2 G^2 / D)^(1/3) n^(1/3)`` with ``D = 4/3 g(0)^2``,
    capped at ``min(3 sqrt(n), n / 3)`` as in their code. At least 1.
    """
    v = np.asarray(x, dtype=np.float64).ravel()
    n = v.size
    if n < 4 or np.ptp(v) == 0:
        return 1
    b_max = math.ceil(min(3 * math.sqrt(n), n / 3))
    k_n = max(5, math.ceil(math.sqrt(math.log10(n))))
    m_max = math.ceil(math.sqrt(n)) + k_n
    m_max = min(m_max, n - 1)
    # lags up to 2 m_max (in case m reaches m_max): the autocovariances for the kernel sums
    rho = autocorrelation(v, min(2 * m_max + k_n, n - 1))
    c = 2.0 * math.sqrt(math.log10(n) / n)
    small = np.abs(rho[1:]) < c  # small[j-1]: lag j insignificant
    m_hat = None
    for m in range(1, m_max + 1):
        window = small[m : m + k_n]
        if window.size == k_n and bool(window.all()):
            m_hat = m
            break
    if m_hat is None:
        m_hat = m_max
    big_m = min(2 * m_hat, rho.size - 1)
    var = float(np.mean((v - v.mean()) ** 2))
    lags = np.arange(-big_m, big_m + 1)
    t = np.abs(lags) / big_m if big_m else np.zeros(1)
    kernel = np.where(t <= 0.5, 1.0, np.where(t <= 1.0, 2.0 * (1.0 - t), 0.0))
    acov = var * rho[np.abs(lags)]
    g = float(np.sum(kernel * np.abs(lags) * acov))
    g0 = float(np.sum(kernel * acov))
    d_cb = 4.0 / 3.0 * g0 * g0
    if d_cb <= 0 or g == 0:
        return 1
    b = (2.0 * g * g / d_cb) ** (1.0 / 3.0) * n ** (1.0 / 3.0)
    return int(max(1, min(round(b), b_max)))


def block_bootstrap_sums(
    columns: ArrayLike, block: int, resamples: int, rng: np.random.Generator
) -> FloatArray:
    """Column sums of ``resamples`` circular block bootstrap series, shape ``(resamples, m)``.

    ``columns`` is ``(n, m)``: per tick, the quantities whose sums make the statistic
    (e.g. ``d_w`` and ``d_e`` indicators). Each resample joins ``round(n / block)`` blocks
    of ``block`` consecutive ticks starting at uniform random ticks, wrapping at the end
    (Politis & Romano 1992). Vectorised: a cumulative sum of the doubled series, one gather.
    """
    x = np.asarray(columns, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    n, m = x.shape
    if n == 0:
        return np.zeros((resamples, m))
    block = int(min(max(block, 1), n))
    k = max(1, round(n / block))
    wrapped = np.concatenate([x, x[: block - 1]], axis=0)
    cum = np.concatenate([np.zeros((1, m)), np.cumsum(wrapped, axis=0)], axis=0)
    block_sums = cum[block : block + n] - cum[:n]  # (n, m): the block starting at each tick
    out: FloatArray = np.empty((resamples, m))
    # Many short blocks: count how often each start is drawn and multiply (BLAS) instead of
    # gathering k rows per resample. Either way in chunks of at most ~4 million numbers, so
    # that short blocks of a long session never ask for gigabytes at once.
    by_counts = k * m > n
    per_resample = n if by_counts else k * m
    chunk = max(1, min(resamples, 4_000_000 // max(1, per_resample)))
    for lo in range(0, resamples, chunk):
        hi = min(resamples, lo + chunk)
        starts = rng.integers(0, n, size=(hi - lo, k))
        if by_counts:
            rows = np.arange(hi - lo)[:, None] * n
            counts = np.bincount((starts + rows).ravel(), minlength=(hi - lo) * n)
            out[lo:hi] = counts.reshape(hi - lo, n).astype(np.float64) @ block_sums
        else:
            out[lo:hi] = block_sums[starts].sum(axis=1)
    return out


def percentile_interval(values: ArrayLike, level: float = 0.95) -> tuple[float, float]:
    """The percentile interval of bootstrap values (finite ones); NaNs if none."""
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return math.nan, math.nan
    lo, hi = np.quantile(v, [(1 - level) / 2, 1 - (1 - level) / 2])
    return float(lo), float(hi)


# -- correlation of autocorrelated series -----------------------------------------------------
def effective_n(x: ArrayLike, y: ArrayLike) -> float:
    """Effective number of independent pairs of two autocorrelated series.

    ``1 / N_eff = 1 / N + (2 / N) sum_{j=1}^{N/5} rho_x(j) rho_y(j)`` (Bartlett 1935's
    large-sample variance of r under independence; the lag limit N/5 of Pyper & Peterman
    1998), with the biased sample autocorrelations. Clipped to ``[3, N]``.
    """
    a = np.asarray(x, dtype=np.float64)
    b = np.asarray(y, dtype=np.float64)
    n = a.size
    if n < 3:
        return float(n)
    lags = max(1, n // 5)
    ra, rb = autocorrelation(a, lags), autocorrelation(b, lags)
    s = float(np.sum(ra[1:] * rb[1:]))
    inv = 1.0 / n + 2.0 * s / n
    if inv <= 0:
        return float(n)
    return float(min(max(1.0 / inv, 3.0), n))
