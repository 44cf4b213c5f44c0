"""Statistics for reporting results with honest intervals.

SciPy is imported by the two functions that use it, not here: every env imports
:func:`wilson_interval`, and SciPy would add about a second to each command's start.
"""

from __future__ import annotations

import math

import numpy as np


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (default 95%); (0, 1) when n = 0."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def iqm(values) -> float:
    """Interquartile mean: the mean of the middle 50% of ``values`` (Agarwal et al. 2021), with
    the boundary samples weighted fractionally so it is defined for any sample size."""
    x = np.sort(np.asarray(values, dtype=float).ravel())
    n = x.size
    if n == 0:
        raise ValueError("iqm of an empty sample")
    lo, hi = 0.25 * n, 0.75 * n
    edges = np.arange(n + 1)  # sample i covers [i, i + 1) of the sorted order
    weight = np.clip(np.minimum(edges[1:], hi) - np.maximum(edges[:-1], lo), 0.0, None)
    return float((weight * x).sum() / weight.sum())


def welch_t_test(a, b) -> dict[str, float]:
    """Welch's two-sample t-test (unequal variances): t, degrees of freedom, two-sided p."""
    import scipy.stats

    res = scipy.stats.ttest_ind(np.asarray(a, float), np.asarray(b, float), equal_var=False)
    return {"t": float(res.statistic), "df": float(res.df), "p": float(res.pvalue)}


def bootstrap_ci(
    values,
    statistic=np.mean,
    strata=None,
    n_resamples: int = 2000,
    confidence: float = 0.95,
    seed: int = 0,
) -> tuple[float, float]:
    """Percentile bootstrap interval of ``statistic(values)``.

    ``strata`` (same length as ``values``): resample with replacement within each stratum (e.g.
    per task or per encounter type), keeping the stratum sizes — the stratified bootstrap of
    rliable. ``statistic`` maps a 1-D sample to a number.
    """
    x = np.asarray(values, dtype=float).ravel()
    if x.size == 0:
        raise ValueError("bootstrap of an empty sample")
    labels = np.zeros(x.size, int) if strata is None else np.asarray(strata).ravel()
    rng = np.random.default_rng(seed)
    groups = [np.flatnonzero(labels == s) for s in np.unique(labels)]
    stats = np.empty(n_resamples)
    for i in range(n_resamples):
        idx = np.concatenate([rng.choice(g, size=g.size, replace=True) for g in groups])
        stats[i] = statistic(x[idx])
    alpha = (1.0 - confidence) / 2.0
    low, high = np.quantile(stats, [alpha, 1.0 - alpha])
    return float(low), float(high)


def logistic_threshold(x, y) -> dict[str, float]:
    """Fit P(y = 1 | x) = σ(a + b·x) by maximum likelihood; return a, b and the x where the
    probability crosses 1/2 (−a / b)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    scale = x.std() or 1.0

    def nll(w):
        z = w[0] + w[1] * x / scale
        return float(np.sum(np.logaddexp(0.0, z) - y * z))

    import scipy.optimize

    w = scipy.optimize.minimize(nll, np.zeros(2), method="BFGS").x
    a, b = float(w[0]), float(w[1] / scale)
    return {"a": a, "b": b, "threshold": -a / b if b else float("nan")}
