"""Robust statistics and stratified bootstrap intervals (ippbench.statistics): numbers worked
out by hand in the comments, intervals checked against what the resampling must preserve."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.stats

from ippbench.aggregate import bootstrap_mean_ci
from ippbench.statistics import (
    interquartile_mean,
    paired_statistics,
    probability_of_improvement,
    stratified_bootstrap,
)

pytestmark = pytest.mark.unit


def mean(x):
    return x.mean(axis=-1)


def test_interquartile_mean_by_hand():
    # n = 8: cut ⌊8/4⌋ = 2 from each end of 1..8 -> mean(3, 4, 5, 6) = 4.5
    assert interquartile_mean(np.arange(1.0, 9.0)) == pytest.approx(4.5)
    # the outliers 10 and 100 fall in the cut tails: sorted 1 2 | 3 4 5 6 | 10 100 -> 4.5
    assert interquartile_mean(np.array([10, 1, 2, 3, 100, 4, 5, 6.0])) == pytest.approx(4.5)
    # n = 5: cut ⌊5/4⌋ = 1 from each end of 1 2 3 4 100 -> mean(2, 3, 4) = 3
    assert interquartile_mean(np.array([4, 100, 1, 3, 2.0])) == pytest.approx(3.0)
    # along the last axis of a 2-D array: one IQM per row
    rows = np.array([np.arange(1.0, 9.0), np.arange(1.0, 9.0) * 2])
    np.testing.assert_allclose(interquartile_mean(rows), [4.5, 9.0])


def test_probability_of_improvement_counts_ties_as_half():
    # 3 > 1 wins, 2 = 2 ties (½), 5 > 4 wins, 1 < 2 loses: (1 + ½ + 1 + 0) / 4 = 0.625
    a, b = np.array([3, 2, 5, 1.0]), np.array([1, 2, 4, 2.0])
    assert probability_of_improvement(a, b) == pytest.approx(0.625)
    assert probability_of_improvement(b, a) == pytest.approx(0.375)  # 1 − 0.625
    assert probability_of_improvement(a, a) == pytest.approx(0.5)
    with pytest.raises(ValueError, match="equal shapes"):
        probability_of_improvement(a, b[:3])


def test_interval_of_a_known_distribution_covers_its_mean():
    # 400 draws of N(2, 1): the percentile interval is close to the t interval of the mean
    # (x̄ ± 1.97·s/√400, about ± 0.098)
    x = np.random.default_rng(7).normal(2.0, 1.0, 400)
    est, lo, hi = stratified_bootstrap(x, mean, n_boot=4000, seed=1)
    assert est == pytest.approx(x.mean())
    t_lo, t_hi = scipy.stats.t.interval(0.95, len(x) - 1, loc=x.mean(), scale=scipy.stats.sem(x))
    assert lo == pytest.approx(t_lo, abs=0.01) and hi == pytest.approx(t_hi, abs=0.01)
    # and over 200 samples of 50 draws of Exp(1) (mean 1), the 95 % interval covers the
    # true mean about 95 % of the time (binomial sd 1.5 %; the percentile interval of a
    # skewed mean undercovers a little at n = 50)
    samples = np.random.default_rng(8).exponential(1.0, (200, 50))
    covered = [lo <= 1.0 <= hi for lo, hi in
               (stratified_bootstrap(s, mean, seed=i)[1:] for i, s in enumerate(samples))]
    assert 0.88 <= np.mean(covered) <= 0.99


def test_strata_keep_their_size():
    # stratum 0 holds five 0s, stratum 1 five 1s: every stratified resample holds five of
    # each, so its mean is exactly 0.5; one pooled stratum would mix them (a wide interval)
    x = np.array([0.0] * 5 + [1.0] * 5)
    strata = np.array([0] * 5 + [1] * 5)
    assert stratified_bootstrap(x, mean, strata, seed=3) == pytest.approx((0.5, 0.5, 0.5))
    _, lo, hi = stratified_bootstrap(x, mean, None, seed=3)
    assert lo < 0.3 and hi > 0.7


def test_paired_sides_are_resampled_together():
    # B = A + 0.1 on every mission while A varies widely: every paired resample has mean
    # difference exactly −0.1; resampling the sides apart would spread it by ~±0.3
    a = np.random.default_rng(0).uniform(0, 2, 30)
    pairs = np.stack([a, a + 0.1])
    est, lo, hi = stratified_bootstrap(pairs, lambda x: x[0].mean(-1) - x[1].mean(-1),
                                       seed=0)
    assert (est, lo, hi) == pytest.approx((-0.1, -0.1, -0.1))


def test_one_mission_strata_enter_every_resample_as_they_are():
    # strata {1, 2, 3} and {10}: a resample's mean is (three draws from 1..3 + 10) / 4, so
    # it lies in [(3·1 + 10)/4, (3·3 + 10)/4] = [3.25, 4.75]
    x = np.array([1.0, 2.0, 3.0, 10.0])
    est, lo, hi = stratified_bootstrap(x, mean, np.array([0, 0, 0, 1]), seed=0)
    assert est == pytest.approx(4.0)
    assert 3.25 <= lo < 4.0 < hi <= 4.75
    # nothing left to resample: the interval is the estimate
    assert stratified_bootstrap(x, mean, np.arange(4)) == pytest.approx((4.0, 4.0, 4.0))
    assert stratified_bootstrap(np.array([0.3]), mean) == pytest.approx((0.3, 0.3, 0.3))


def test_vector_statistic_gets_one_interval_per_point():
    # three curve points of 50 missions: point k is k + noise; each interval brackets k
    rng = np.random.default_rng(2)
    curves = np.arange(3.0)[:, None] + rng.normal(0, 0.1, (3, 50))
    est, lo, hi = stratified_bootstrap(curves, mean, np.repeat([0, 1], 25), seed=0)
    assert est.shape == lo.shape == hi.shape == (3,)
    assert np.all(lo < np.arange(3.0)) and np.all(np.arange(3.0) < hi)
    assert np.all(hi - lo < 0.1)  # ≈ 2·1.96·0.1/√50 = 0.055


def test_same_seed_same_interval_and_global_rng_untouched():
    x = np.random.default_rng(5).normal(size=40)
    state = np.random.get_state()[1].copy()  # noqa: NPY002 (the global state is what is checked)
    first = stratified_bootstrap(x, mean, seed=11)
    assert stratified_bootstrap(x, mean, seed=11) == first
    assert stratified_bootstrap(x, mean, seed=12) != first
    np.testing.assert_array_equal(np.random.get_state()[1], state)  # noqa: NPY002


def test_stratified_bootstrap_refuses_bad_shapes():
    with pytest.raises(ValueError, match="at least one mission"):
        stratified_bootstrap(np.zeros(0), mean)
    with pytest.raises(ValueError, match=r"strata must have shape \(3,\)"):
        stratified_bootstrap(np.zeros(3), mean, np.zeros(2))


def test_paired_statistics_by_hand():
    # A = 1..8, B = A − 1 except mission 7, where B = 9 (an outlier loss of A):
    # IQM A = mean(3..6) = 4.5; B sorted 0 1 | 2 3 4 5 | 6 9 -> 3.5; difference 1.0;
    # A beats B on 7 of 8 missions: P(A > B) = 0.875
    a = np.arange(1.0, 9.0)
    b = a - 1
    b[7] = 9.0
    res = paired_statistics(a, b, seed=0)
    assert res["iqm_a"] == pytest.approx(4.5) and res["iqm_b"] == pytest.approx(3.5)
    assert res["iqm_diff"] == pytest.approx(1.0)
    assert res["poi"] == pytest.approx(0.875)
    assert res["poi_lo"] <= 0.875 <= res["poi_hi"] <= 1.0
    assert res["iqm_lo"] <= 1.0 <= res["iqm_hi"]


def test_bootstrap_mean_ci_resamples_within_strata():
    # aggregate's interval (paired_difference, the calibration report) is the stratified
    # bootstrap: the same 0/1 strata as above pin the mean at 0.5
    d = np.array([0.0] * 4 + [1.0] * 4)
    assert bootstrap_mean_ci(d, strata=np.repeat([0, 1], 4)) == pytest.approx((0.5, 0.5))
    lo, hi = bootstrap_mean_ci(d)
    assert lo < 0.5 < hi
