"""The sweep statistics on synthetic draws whose answer is known (no runs involved)."""

import math

import numpy as np
import pytest
from scipy import stats as sps

from torchrl_select.analysis.stats import (
    align_curves,
    frames_to_threshold,
    iqm,
    normalised_auc,
    probability_of_improvement,
    probability_of_improvement_ci,
    probability_of_improvement_test,
    smallest_p_value,
    stratified_bootstrap_ci,
)

# Population IQM of Exp(1): E[X | Q1 < X < Q3] with Q1 = ln(4/3), Q3 = ln 4, from the
# antiderivative -(x + 1) e^{-x} of x e^{-x}, divided by the 0.5 probability mass in between.
_Q1, _Q3 = np.log(4 / 3), np.log(4)
EXP_IQM = 2 * ((_Q1 + 1) * 0.75 - (_Q3 + 1) * 0.25)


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
        _, low, high = stratified_bootstrap_ci(draw(rng, n), statistic, reps=reps, rng=rng)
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


def test_narrower_confidence_covers_less():
    draw = lambda rng, n: rng.normal(size=n)  # noqa: E731
    rng = np.random.default_rng(0)
    widths = {}
    for conf in (0.5, 0.95):
        x = draw(rng, 30)
        _, low, high = stratified_bootstrap_ci(x, np.mean, reps=2000, confidence=conf, rng=1)
        widths[conf] = high - low
    assert widths[0.5] < widths[0.95]


def test_bootstrap_is_stratified_by_task():
    # Task 0 always scores 0 and task 1 always 100: resampling runs *within* each task keeps one
    # half of every replicate at 0 and the other at 100, so the mean over run x task never moves.
    scores = np.array([[0.0, 100.0]] * 5)
    est, low, high = stratified_bootstrap_ci(scores, np.mean, reps=500, rng=0)
    assert (est, low, high) == (50.0, 50.0, 50.0)


def test_bootstrap_is_reproducible_with_a_seed_and_checks_arguments():
    x = np.arange(10.0)
    first, again = (stratified_bootstrap_ci(x, reps=300, rng=7) for _ in range(2))
    assert first == again
    with pytest.raises(TypeError, match="reps must be an int"):
        stratified_bootstrap_ci(x, reps=10.0)
    with pytest.raises(ValueError, match="reps must be >= 1"):
        stratified_bootstrap_ci(x, reps=0)
    with pytest.raises(ValueError, match="confidence"):
        stratified_bootstrap_ci(x, reps=10, confidence=95)


def test_curve_band_resamples_whole_curves():
    rng = np.random.default_rng(0)
    curves = rng.normal(size=(8, 1, 50)).cumsum(axis=2)
    est, low, high = stratified_bootstrap_ci(curves, reps=500, rng=0)
    assert est.shape == low.shape == high.shape == (50,)
    np.testing.assert_allclose(est, iqm(curves[:, 0, :], axis=0))
    assert np.all(low <= est + 1e-12) and np.all(est <= high + 1e-12)
    assert np.all(low >= curves.min(axis=0)[0] - 1e-12)
    assert np.all(high <= curves.max(axis=0)[0] + 1e-12)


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


def test_probability_of_improvement_matches_mann_whitney_u():
    rng = np.random.default_rng(3)
    x, y = rng.integers(0, 5, size=9).astype(float), rng.integers(0, 5, size=7).astype(float)
    u = sps.mannwhitneyu(x, y, alternative="greater").statistic
    assert probability_of_improvement(x, y) == pytest.approx(u / (9 * 7))


@pytest.mark.parametrize(("n", "m"), [(2, 2), (3, 3), (5, 5), (4, 6)])
def test_rank_test_of_a_complete_separation_is_one_split_in_all(n, m):
    low, high = np.arange(m, dtype=float), 10.0 + np.arange(n)
    p = probability_of_improvement_test(high, low)
    assert p == pytest.approx(smallest_p_value(n, m)) == pytest.approx(1 / math.comb(n + m, n))
    assert probability_of_improvement_test(high, low, alternative="less") == pytest.approx(1.0)
    two_sided = probability_of_improvement_test(high, low, alternative="two-sided")
    assert two_sided == pytest.approx(smallest_p_value(n, m, "two-sided"))


@pytest.mark.parametrize("seed", range(4))
def test_rank_test_matches_exact_mann_whitney_without_ties(seed):
    rng = np.random.default_rng(seed)
    x, y = rng.normal(0.5, 1, size=6), rng.normal(0, 1, size=5)
    for alternative in ("greater", "less", "two-sided"):
        expected = sps.mannwhitneyu(x, y, alternative=alternative, method="exact").pvalue
        assert probability_of_improvement_test(x, y, alternative=alternative) == pytest.approx(
            expected
        )


def test_rank_test_under_the_null_rejects_at_its_level():
    rng = np.random.default_rng(0)
    p = [
        probability_of_improvement_test(rng.normal(size=5), rng.normal(size=5)) for _ in range(400)
    ]
    # Exact test, discrete statistic: P(p < 0.05) <= 0.05; binomial sd at 400 draws is ~0.011.
    assert np.mean(np.array(p) < 0.05) < 0.08


def test_rank_test_rejects_bad_input():
    with pytest.raises(ValueError, match="at least 2 scores"):
        probability_of_improvement_test([1.0], [0.0, 1.0])
    with pytest.raises(ValueError, match="alternative"):
        probability_of_improvement_test([1.0, 2.0], [0.0, 1.0], alternative="bigger")


def test_probability_of_improvement_averages_over_tasks():
    x = np.array([[1.0, 0.0], [1.0, 0.0]])
    y = np.array([[0.0, 1.0], [0.0, 1.0]])
    assert probability_of_improvement(x, y) == 0.5  # wins task 0, loses task 1
    with pytest.raises(ValueError, match="task axis"):
        probability_of_improvement(x, y[:, :1])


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
