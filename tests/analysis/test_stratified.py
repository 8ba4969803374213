"""The stratified rank test of the sota study: exact null against brute force and scipy,
the Monte Carlo null (on ties) against brute force, its type-I error and the bootstrap interval."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy import stats

from torchrl_select.analysis.stratified import (
    null_distribution,
    pooled_poi_ci,
    stratified_rank_test,
)


def _brute_force_p(cells):
    """Two-sided p by enumerating every relabelling within every cell."""

    def u_values(a, b):
        pooled = np.concatenate([a, b])
        ranks = stats.rankdata(pooled)
        return [ranks[list(idx)].sum() - len(a) * (len(a) + 1) / 2
                for idx in itertools.combinations(range(len(pooled)), len(a))]  # fmt: skip

    laws = [u_values(a, b) for a, b in cells]
    observed = sum(stats.mannwhitneyu(a, b).statistic for a, b in cells)
    centre = sum(len(a) * len(b) for a, b in cells) / 2
    totals = np.array([sum(c) for c in itertools.product(*laws)])
    return np.mean(np.abs(totals - centre) >= abs(observed - centre) - 1e-9)


@pytest.mark.parametrize("sizes", [[(3, 3), (2, 4)], [(4, 4), (3, 3), (2, 2)]])
def test_exact_p_matches_enumerating_every_relabelling(sizes):
    rng = np.random.default_rng(1)
    cells = [(rng.normal(0.5, 1, n), rng.normal(0, 1, m)) for n, m in sizes]
    result = stratified_rank_test(cells)
    assert result.method == "exact"
    assert result.p_two_sided == pytest.approx(_brute_force_p(cells), abs=1e-12)


def test_one_cell_is_scipys_exact_mann_whitney():
    rng = np.random.default_rng(2)
    a, b = rng.normal(0.8, 1, 6), rng.normal(0, 1, 6)
    result = stratified_rank_test([(a, b)])
    scipy_two = stats.mannwhitneyu(a, b, method="exact").pvalue
    scipy_greater = stats.mannwhitneyu(a, b, method="exact", alternative="greater").pvalue
    assert result.p_two_sided == pytest.approx(scipy_two)
    assert result.p_greater == pytest.approx(scipy_greater)
    assert result.poi == stats.mannwhitneyu(a, b).statistic / 36


def test_null_distribution_sums_to_one_and_is_symmetric():
    law = null_distribution([(6, 6)] * 6)
    assert law.size == 6 * 36 + 1 and law.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(law, law[::-1], atol=1e-15)


def test_ties_count_half_and_go_to_the_monte_carlo_null():
    cells = [(np.array([1.0, 2.0, 2.0, 4.0]), np.array([2.0, 0.0, 3.0])),
             (np.array([5.0, 5.0, 6.0]), np.array([5.0, 1.0, 2.0]))]  # fmt: skip
    result = stratified_rank_test(cells, permutations=200_000)
    assert result.method.startswith("Monte Carlo")
    assert result.u == sum(stats.mannwhitneyu(a, b).statistic for a, b in cells)
    assert result.p_two_sided == pytest.approx(_brute_force_p(cells), abs=0.005)


def test_type_one_error_is_at_most_alpha():
    rng = np.random.default_rng(4)
    p = [stratified_rank_test([(rng.normal(size=6), rng.normal(size=6)) for _ in range(6)])
         .p_two_sided for _ in range(2000)]  # fmt: skip
    rate = np.mean(np.array(p) <= 0.05)
    print(f"rejections at alpha 0.05 under the null: {rate:.3f}")
    assert 0.03 < rate <= 0.06


def test_direction_and_pooled_poi():
    cells = [(np.array([5.0, 6.0]), np.array([1.0, 2.0])), (np.array([1.0]), np.array([2.0]))]
    result = stratified_rank_test(cells)
    assert result.u == 4 and result.pairs == 5 and result.poi == 0.8
    assert result.p_greater < result.p_less


def test_pooled_interval_covers_the_estimate():
    rng = np.random.default_rng(5)
    cells = [(rng.normal(0.5, 1, 6), rng.normal(0, 1, 6)) for _ in range(6)]
    low, high = pooled_poi_ci(cells, reps=4000)
    assert low < stratified_rank_test(cells).poi < high


@pytest.mark.parametrize(
    "cells, message",
    [([], "at least one cell"), ([(np.array([]), np.array([1.0]))], "each arm needs one"),
     ([(np.array([np.nan]), np.array([1.0]))], "not finite")],
)  # fmt: skip
def test_bad_input_is_refused_with_the_reason(cells, message):
    with pytest.raises(ValueError, match=message):
        stratified_rank_test(cells)
