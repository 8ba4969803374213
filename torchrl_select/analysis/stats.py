"""Statistics across seeds on ``scipy.stats`` (rliable's definitions, one task). Two seeds a side
that separate completely give P(A > B) = 1 in every bootstrap, but rank-test p = 1/6."""

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

Scores = np.ndarray | Sequence[float]
Rng = np.random.Generator | int | None
BATCH_VALUES = 4_000_000  # resampled values a bootstrap holds at once, above it in batches
EXACT_MAX = 2_500  # n·m above which the rank test is the normal approximation


def _bootstrap(data: tuple, statistic: Callable, reps: int, confidence: float, rng: Rng):
    per_rep = sum(np.size(x) for x in data)
    batch = None if reps * per_rep <= BATCH_VALUES else max(1, BATCH_VALUES // per_rep)
    options = dict(n_resamples=reps, confidence_level=confidence, method="percentile", batch=batch)
    return stats.bootstrap(data, statistic, rng=rng, **options).confidence_interval


def iqm(scores: Scores, axis: int | None = None) -> np.ndarray | float:
    """Interquartile mean: ``scipy.stats.trim_mean(scores, 0.25, axis)``.

    Examples:
        >>> iqm([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 1000.0])  # the outlier is cut
        3.5
    """
    if np.size(scores) == 0:
        raise ValueError("iqm of an empty set of scores is undefined.")
    out = stats.trim_mean(np.asarray(scores, dtype=float), 0.25, axis=axis)
    return float(out) if np.ndim(out) == 0 else out


def bootstrap_ci(
    scores: Scores, statistic: Callable = iqm, *, reps: int = 10_000, confidence: float = 0.95,
    rng: Rng = None,
) -> tuple:  # fmt: skip
    """``(estimate, low, high)``: percentile bootstrap over the seeds (rows) of scores or curves."""
    x = np.asarray(scores, dtype=float)
    estimate = statistic(x, axis=0)
    if len(x) < 2:
        return estimate, estimate, estimate
    ci = _bootstrap((x,), statistic, reps, confidence, rng)
    if np.ndim(estimate):
        return estimate, ci.low, ci.high
    return float(estimate), float(ci.low), float(ci.high)


def probability_of_improvement(x: Scores, y: Scores) -> float:
    """P(X > Y) + P(X = Y) / 2 over all pairs of scores: Mann-Whitney's U over ``n·m``."""
    return float(stats.mannwhitneyu(x, y, method="asymptotic").statistic / (len(x) * len(y)))


def _counted_share(i: np.ndarray, j: np.ndarray, axis: int = -1) -> np.ndarray:
    """:func:`probability_of_improvement` of resamples coded as ranks among the pooled scores,
    counted without sorting (faster)."""
    n, m, k = i.shape[-1], j.shape[-1], int(max(i.max(), j.max())) + 1
    rows, j2 = i.reshape(-1, n), j.reshape(-1, m)
    counts = np.bincount((j2 + k * np.arange(len(j2))[:, None]).ravel(), minlength=k * len(j2))
    counts = counts.reshape(-1, k)
    below = counts.cumsum(axis=1) - 0.5 * counts  # B's scores below each code, ties half
    u = np.take_along_axis(below, rows, axis=1).sum(axis=1)
    return (u / (n * m)).reshape(i.shape[:-1])


def probability_of_improvement_ci(
    x: Scores, y: Scores, *, reps: int = 10_000, confidence: float = 0.95, rng: Rng = None
) -> tuple[float, float, float]:
    """P(X > Y) with the percentile interval of bootstrapping the two arms independently."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    estimate = probability_of_improvement(x, y)
    if min(len(x), len(y)) < 2 or np.isnan(np.concatenate([x, y])).any():
        return estimate, estimate, estimate
    pooled = np.unique(np.concatenate([x, y]))
    codes = np.searchsorted(pooled, x), np.searchsorted(pooled, y)
    ci = _bootstrap(codes, _counted_share, reps, confidence, rng)
    return estimate, float(ci.low), float(ci.high)


@dataclass(frozen=True)
class RankTest:
    """The one-sided p-values of the rank test of P(X > Y) = 0.5, and which test ran."""

    p_greater: float
    p_less: float
    method: str  # "exact, 252 splits" or "Monte Carlo, 100,000 permutations"


def probability_of_improvement_test(
    x: Scores, y: Scores, *, permutations: int = 100_000, rng: Rng = None
) -> RankTest:
    """Mann-Whitney's test of P(X > Y) = 0.5 both ways: exact, Monte Carlo on ties (``rng``), or
    the normal approximation above ``n·m`` = :data:`EXACT_MAX`.

    Examples:
        >>> probability_of_improvement_test([5.0, 6.0, 7.0], [1.0, 2.0, 3.0])  # 1 split in 20
        RankTest(p_greater=0.05, p_less=1.0, method='exact, 20 splits')
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.ndim != 1 or y.ndim != 1 or min(x.size, y.size) < 2:
        raise ValueError(f"x and y need 2 or more scores each, got shapes {x.shape}, {y.shape}.")
    splits = math.comb(x.size + y.size, x.size)
    tied = np.unique(np.concatenate([x, y])).size < x.size + y.size
    method = stats.PermutationMethod(n_resamples=permutations, rng=rng) if tied else "exact"
    if x.size * y.size > EXACT_MAX:
        method, label = "asymptotic", f"normal approximation, {x.size}x{y.size}"
    elif not tied or splits <= permutations:
        label = f"exact, {splits:,} splits"
    else:
        label = f"Monte Carlo, {permutations:,} permutations"
    p = [stats.mannwhitneyu(x, y, alternative=side, method=method).pvalue
         for side in ("greater", "less")]  # fmt: skip
    return RankTest(float(p[0]), float(p[1]), label)


@functools.cache
def u_counts(n: int, m: int) -> np.ndarray:
    """How many of the C(n+m, n) labellings give U = 0, 1, ..., n·m (no ties)."""
    if n == 0 or m == 0:
        return np.ones(1)
    # The largest value is in A (it beats all m of B: U shifts by m) or in B (no shift).
    counts = np.zeros(n * m + 1)
    counts[m:] += u_counts(n - 1, m)
    counts[: n * (m - 1) + 1] += u_counts(n, m - 1)
    return counts


def null_distribution(sizes: Sequence[tuple[int, int]]) -> np.ndarray:
    """P(ΣU = k) for k = 0 ... Σ n·m when no score ties: the convolution of the cells' U laws.

    Examples:
        >>> null_distribution([(1, 1), (1, 1)]).tolist()
        [0.25, 0.5, 0.25]
    """
    law = np.ones(1)
    for n, m in sizes:
        law = np.convolve(law, u_counts(n, m) / u_counts(n, m).sum())
    return law


def align_curves(curves: Sequence[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, ...]:
    """``(grid, values)``: curves interpolated on the union of their frames where all overlap."""
    start, stop = max(f[0] for f, _ in curves), min(f[-1] for f, _ in curves)
    if start > stop:
        raise ValueError(f"curves share no frame range (latest start {start} > end {stop}).")
    union = np.unique(np.concatenate([f for f, _ in curves]))
    grid = union[(union >= start) & (union <= stop)]
    return grid, np.stack([np.interp(grid, f, v) for f, v in curves])


def normalised_auc(frames: np.ndarray, values: np.ndarray) -> float:
    """Area under a curve (trapezoids) over its frame span: the mean return over training."""
    if len(frames) == 1:
        return float(values[0])
    return float(np.trapezoid(values, frames) / (frames[-1] - frames[0]))


def frames_to_threshold(frames: np.ndarray, values: np.ndarray, threshold: float) -> int | None:
    """The first frame whose value reaches ``threshold``, or ``None``."""
    hits = np.flatnonzero(np.asarray(values) >= threshold)
    return int(frames[hits[0]]) if hits.size else None
