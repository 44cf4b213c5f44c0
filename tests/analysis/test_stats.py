"""Reporting statistics: IQM, Welch's t-test, bootstrap intervals, Wilson intervals."""

import numpy as np
import pytest

from marine_rl.analysis.stats import (
    bootstrap_ci,
    iqm,
    logistic_threshold,
    welch_t_test,
    wilson_interval,
)


def test_iqm_is_the_mean_of_the_middle_half():
    assert iqm([1, 2, 3, 4, 5, 6, 7, 8]) == pytest.approx(4.5)  # mean of 3, 4, 5, 6
    assert iqm([0, 0, 10, 10, 10, 100, 1000, -1000]) == pytest.approx(7.5)  # mean of 0, 10, 10, 10
    # n = 5: the middle half spans 1.25 samples on each side of the median
    assert iqm([1, 2, 3, 4, 100]) == pytest.approx((0.75 * 2 + 3 + 0.75 * 4) / 2.5)
    assert iqm([5.0]) == 5.0


def test_welch_t_test_matches_the_formula():
    a, b = np.array([19.0, 21.0, 20.5, 22.0, 18.5]), np.array([23.0, 24.5, 22.0, 26.0, 25.0, 24.0])
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    t = (a.mean() - b.mean()) / np.sqrt(va + vb)
    df = (va + vb) ** 2 / (va**2 / (a.size - 1) + vb**2 / (b.size - 1))
    res = welch_t_test(a, b)
    assert res["t"] == pytest.approx(t) and res["df"] == pytest.approx(df)
    assert res["p"] < 0.01
    assert welch_t_test(a, a + 1e-9)["p"] > 0.99


def test_bootstrap_interval_covers_the_true_mean_about_95_percent_of_the_time():
    # 300 samples of n = 40 from N(0, 1): a 95% interval covers 0 in ≈ 94–95% of them (the
    # percentile bootstrap undercovers slightly at this n); binomial sd sqrt(.95·.05/300) = 1.3%.
    rng = np.random.default_rng(0)
    covered = 0
    for k in range(300):
        low, high = bootstrap_ci(rng.normal(size=40), n_resamples=500, seed=k)
        covered += low <= 0.0 <= high
    assert 0.89 <= covered / 300 <= 0.99


def test_stratified_bootstrap_keeps_strata_sizes():
    # two strata with different means: stratified resampling keeps 10 of each, so the mean of
    # every resample lies between the strata means and its spread is the within-stratum one only
    values = np.r_[np.zeros(10), np.ones(10) * 10.0]
    low, high = bootstrap_ci(values, strata=np.r_[np.zeros(10), np.ones(10)])
    assert low == high == pytest.approx(5.0)
    low, high = bootstrap_ci(values)  # unstratified: the stratum counts vary
    assert low < 5.0 < high


def test_wilson_interval_known_value():
    low, high = wilson_interval(81, 263)  # Newcombe (1998) example: 0.2553–0.3662
    assert low == pytest.approx(0.2553, abs=1e-4) and high == pytest.approx(0.3662, abs=1e-4)


def test_logistic_threshold_recovers_a_known_crossing():
    rng = np.random.default_rng(1)
    x = rng.uniform(0, 50, 4000)
    p = 1 / (1 + np.exp(-(x - 23.7) / 2.0))  # crosses 1/2 at 23.7, slope 0.5 per unit
    fit = logistic_threshold(x, rng.uniform(size=x.size) < p)
    # 4000 samples: the MLE of the crossing point has an sd of ≈ 0.15 here
    assert fit["threshold"] == pytest.approx(23.7, abs=0.75)
    assert fit["b"] == pytest.approx(0.5, rel=0.2)
