"""The sweep statistics on synthetic draws whose answer is known, and each against scipy's own
call on the same data (no runs involved)."""

import math

import numpy as np
import pytest
from scipy import stats as sps

from torchrl_select.analysis.stats import (
    align_curves,
    bootstrap_ci,
    frames_to_threshold,
    iqm,
    normalised_auc,
    probability_of_improvement,
    probability_of_improvement_ci,
    probability_of_improvement_test,
)
from torchrl_select.analysis.sweep import named_rng

# Population IQM of Exp(1): E[X | Q1 < X < Q3] with Q1 = ln(4/3), Q3 = ln 4, from the
# antiderivative -(x + 1) e^{-x} of x e^{-x}, divided by the 0.5 probability mass in between.
_Q1, _Q3 = np.log(4 / 3), np.log(4)
EXP_IQM = 2 * ((_Q1 + 1) * 0.75 - (_Q3 + 1) * 0.25)


def test_each_statistic_is_scipys_own_call_on_the_same_data():
    rng = np.random.default_rng(7)
    x, y = rng.normal(0.4, 1.0, 9), rng.normal(0.0, 1.0, 7)
    assert iqm(x) == sps.trim_mean(x, 0.25)
    trim = lambda s, axis: sps.trim_mean(s, 0.25, axis=axis)  # noqa: E731
    expected = sps.bootstrap((x,), trim, n_resamples=999, method="percentile", rng=3)
    assert bootstrap_ci(x, reps=999, rng=3)[1:] == tuple(expected.confidence_interval)
    u = sps.mannwhitneyu(x, y).statistic
    assert probability_of_improvement(x, y) == u / (9 * 7)

    def poi(a, b, axis):
        return sps.mannwhitneyu(a, b, axis=axis).statistic / (a.shape[axis] * b.shape[axis])

    expected = sps.bootstrap((x, y), poi, n_resamples=999, method="percentile", rng=3)
    # resampled by position and counted, not ranked: the same numbers to the bit
    assert probability_of_improvement_ci(x, y, reps=999, rng=3)[1:] == tuple(
        expected.confidence_interval
    )
    test = probability_of_improvement_test(x, y)
    for side, p in (("greater", test.p_greater), ("less", test.p_less)):
        assert p == sps.mannwhitneyu(x, y, alternative=side, method="exact").pvalue
    assert test.method == f"exact, {math.comb(16, 9):,} splits"
    tied_x, tied_y = np.round(x), np.round(y)  # ties: scipy's permutation method, exact here
    tied = probability_of_improvement_test(tied_x, tied_y, rng=0)
    method = sps.PermutationMethod(n_resamples=100_000, rng=0)
    expected = sps.mannwhitneyu(tied_x, tied_y, alternative="greater", method=method).pvalue
    assert tied.p_greater == expected
    assert tied.method == "exact, 11,440 splits"


@pytest.mark.parametrize(("n", "m", "decimals"), [(2, 3, None), (40, 30, 0), (300, 200, 1)])
def test_poi_interval_is_the_mann_whitney_bootstrap_bit_for_bit(n, m, decimals):
    rng = np.random.default_rng(n)
    x, y = rng.normal(0.2, 1.0, n), rng.normal(0.0, 1.0, m)
    if decimals is not None:  # ties within and across the arms
        x, y = np.round(x, decimals), np.round(y, decimals)

    def poi(a, b, axis):
        return sps.mannwhitneyu(a, b, axis=axis).statistic / (a.shape[axis] * b.shape[axis])

    expected = sps.bootstrap((x, y), poi, n_resamples=999, method="percentile", rng=5)
    got = probability_of_improvement_ci(x, y, reps=999, rng=5)
    assert got == (poi(x, y, -1), *expected.confidence_interval)


def test_the_rank_test_names_the_monte_carlo_test_when_the_splits_are_too_many():
    rng = np.random.default_rng(0)
    x, y = np.round(rng.normal(1, 1, 27)), np.round(rng.normal(0, 1, 27))  # tied, 27 against 27
    test = probability_of_improvement_test(x, y, permutations=2_000, rng=0)
    assert test.method == "Monte Carlo, 2,000 permutations"
    jitter = rng.normal(0, 1e-6, (2, 27))
    untied = probability_of_improvement_test(x + jitter[0], y + jitter[1], permutations=2_000)
    assert untied.method == f"exact, {math.comb(54, 27):,} splits"  # scipy's exact distribution


@pytest.mark.parametrize("n", range(1, 13))
def test_iqm_matches_scipy_trim_mean(n):
    x = np.random.default_rng(n).normal(size=n)
    assert iqm(x) == pytest.approx(sps.trim_mean(x, 0.25))


@pytest.mark.parametrize(
    "scores, expected",
    [
        ([5.0], 5.0),
        ([1.0, 3.0], 2.0),  # fewer than 4 scores: nothing cut
        ([1.0, 2.0, 3.0, 4.0], 2.5),
        ([-1e9, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 1e9], 3.5),  # the outliers are cut
        (list(range(100)), 49.5),
    ],
)
def test_iqm_of_known_arrays(scores, expected):
    assert iqm(scores) == pytest.approx(expected)


def test_iqm_along_axis_and_empty():
    m = np.array([[4.0, 0.0], [1.0, 10.0], [3.0, 20.0], [2.0, 30.0]])
    np.testing.assert_allclose(iqm(m, axis=0), [2.5, 15.0])
    with pytest.raises(ValueError, match="empty"):
        iqm([])


def test_exp_iqm_constant_is_the_population_iqm():
    x = np.random.default_rng(0).exponential(size=2_000_000)
    assert iqm(x) == pytest.approx(EXP_IQM, abs=2e-3)


def _coverage(draw, truth, statistic, experiments=400, n=30, reps=1000):
    rng = np.random.default_rng(12345)
    hits = 0
    for _ in range(experiments):
        _, low, high = bootstrap_ci(draw(rng, n), statistic, reps=reps, rng=rng)
        hits += low <= truth <= high
    return hits / experiments


# Tolerance: 400 experiments give a binomial s.e. of about 0.011 around the true coverage, and the
# percentile bootstrap undercovers a little at n = 30 (about 0.93-0.94 for the mean of a normal).
# [0.89, 0.98] is ~4 s.e. either side of that; a broken interval (e.g. no resampling, or the
# standard deviation of the data instead of that of the estimate) lands far outside it.
COVERAGE_RANGE = (0.89, 0.98)


def test_bootstrap_ci_covers_true_iqm_about_95_percent():
    coverage = _coverage(lambda rng, n: rng.exponential(size=n), EXP_IQM, iqm)
    print(f"IQM of Exp(1), n=30: 95% CI coverage {coverage:.3f}")
    assert COVERAGE_RANGE[0] <= coverage <= COVERAGE_RANGE[1]


def test_bootstrap_ci_covers_true_mean_about_95_percent():
    coverage = _coverage(lambda rng, n: rng.normal(1.0, 2.0, size=n), 1.0, np.mean)
    print(f"mean of N(1, 2^2), n=30: 95% CI coverage {coverage:.3f}")
    assert COVERAGE_RANGE[0] <= coverage <= COVERAGE_RANGE[1]


def test_narrower_confidence_covers_less_and_one_seed_has_no_interval():
    x = np.random.default_rng(0).normal(size=30)
    widths = {}
    for conf in (0.5, 0.95):
        _, low, high = bootstrap_ci(x, np.mean, reps=2000, confidence=conf, rng=1)
        widths[conf] = high - low
    assert widths[0.5] < widths[0.95]
    assert bootstrap_ci([3.0]) == (3.0, 3.0, 3.0)


def test_bootstrap_is_reproducible_with_a_seed():
    x = np.arange(10.0)
    assert bootstrap_ci(x, reps=300, rng=7) == bootstrap_ci(x, reps=300, rng=7)


def test_curve_band_resamples_whole_curves():
    curves = np.random.default_rng(0).normal(size=(8, 50)).cumsum(axis=1)
    est, low, high = bootstrap_ci(curves, reps=500, rng=0)
    assert est.shape == low.shape == high.shape == (50,)
    np.testing.assert_allclose(est, iqm(curves, axis=0))
    assert np.all(low <= est + 1e-12) and np.all(est <= high + 1e-12)
    assert np.all(low >= curves.min(axis=0) - 1e-12)
    assert np.all(high <= curves.max(axis=0) + 1e-12)


def test_probability_of_improvement_identical_distributions_is_half():
    x = np.random.default_rng(0).normal(size=20)
    assert probability_of_improvement(x, x) == 0.5
    rng = np.random.default_rng(1)
    a, b = rng.normal(size=400), rng.normal(size=400)
    poi, low, high = probability_of_improvement_ci(a, b, reps=500, rng=2)
    print(f"P(X>Y), X and Y ~ N(0,1): {poi:.3f} [{low:.3f}, {high:.3f}]")
    assert poi == pytest.approx(0.5, abs=0.05)
    assert low < 0.5 < high


def test_probability_of_improvement_separated_distributions_is_one():
    rng = np.random.default_rng(0)
    a, b = rng.normal(10.0, 1.0, size=10), rng.normal(0.0, 1.0, size=10)
    assert probability_of_improvement_ci(a, b, reps=500, rng=0) == (1.0, 1.0, 1.0)
    assert probability_of_improvement(b, a) == 0.0


@pytest.mark.parametrize(("n", "m"), [(2, 2), (3, 3), (5, 5), (4, 6)])
def test_rank_test_of_a_complete_separation_is_one_split_in_all(n, m):
    low, high = np.arange(m, dtype=float), 10.0 + np.arange(n)
    test = probability_of_improvement_test(high, low)
    assert test.p_greater == pytest.approx(1 / math.comb(n + m, n))
    assert test.p_less == pytest.approx(1.0)


def test_rank_test_under_the_null_rejects_at_its_level():
    rng = np.random.default_rng(0)
    p = [probability_of_improvement_test(rng.normal(size=5), rng.normal(size=5)).p_greater
         for _ in range(400)]  # fmt: skip
    # Exact test, discrete statistic: P(p < 0.05) <= 0.05; binomial sd at 400 draws is ~0.011.
    assert np.mean(np.array(p) < 0.05) < 0.08


def test_rank_test_rejects_bad_input():
    with pytest.raises(ValueError, match="2 or more scores"):
        probability_of_improvement_test([1.0], [0.0, 1.0])


def test_each_comparison_has_its_own_generator():
    assert named_rng(0, "a", "b").random() == named_rng(0, "a", "b").random()
    assert named_rng(0, "a", "b").random() != named_rng(0, "b", "a").random()
    assert named_rng(0, "a", "b").random() != named_rng(1, "a", "b").random()


def test_align_curves_on_shared_frames_is_the_identity():
    f = np.array([0, 100, 200])
    grid, m = align_curves([(f, np.array([1.0, 2.0, 3.0])), (f, np.array([4.0, 5.0, 6.0]))])
    np.testing.assert_array_equal(grid, f)
    np.testing.assert_array_equal(m, [[1, 2, 3], [4, 5, 6]])


def test_align_curves_clips_to_the_common_range_without_extrapolating():
    a = (np.array([0, 100, 200, 300]), np.array([0.0, 1.0, 2.0, 3.0]))
    b = (np.array([10, 110, 210]), np.array([0.0, 10.0, 20.0]))
    grid, m = align_curves([a, b])
    np.testing.assert_array_equal(grid, [10, 100, 110, 200, 210])
    np.testing.assert_allclose(m[0], [0.1, 1.0, 1.1, 2.0, 2.1])
    np.testing.assert_allclose(m[1], [0.0, 9.0, 10.0, 19.0, 20.0])
    with pytest.raises(ValueError, match="share no frame range"):
        align_curves([a, (np.array([400, 500]), np.array([0.0, 1.0]))])


def test_auc_and_frames_to_threshold():
    f = np.array([0, 50, 100])
    assert normalised_auc(f, np.array([2.0, 2.0, 2.0])) == 2.0
    assert normalised_auc(f, np.array([0.0, 0.0, 10.0])) == 2.5
    assert normalised_auc(np.array([7]), np.array([3.0])) == 3.0
    assert frames_to_threshold(f, np.array([0.0, 5.0, 10.0]), 5.0) == 50
    assert frames_to_threshold(f, np.array([0.0, 5.0, 10.0]), 10.5) is None
