"""Aggregate statistics across seeds: IQM, stratified bootstrap CIs, probability of improvement.

These follow rliable (Agarwal et al., 2021, "Deep RL at the Edge of the Statistical Precipice"):

- the **IQM** is the 25 %-trimmed mean of all run × task scores
  (``scipy.stats.trim_mean(x, 0.25)``);
- a **stratified bootstrap** resamples runs with replacement *within each task* (here a task is a
  column of the score matrix; a sweep on one environment has one), recomputes the statistic, and
  takes the **percentile** interval of the replicates (rliable's default ``method="percentile"``);
- the **probability of improvement** ``P(X > Y)`` is the Mann-Whitney U statistic over all seed
  pairs divided by ``n·m`` (ties count one half), averaged over tasks, with an independent
  stratified bootstrap of both groups for its interval;
- the **rank test** of ``P(X > Y) = 0.5`` (:func:`probability_of_improvement_test`) is the exact
  permutation test of that statistic (``scipy.stats.permutation_test``), i.e. a Mann-Whitney test
  that stays exact with ties. It is what keeps a verdict honest with few seeds: with 2 seeds per
  arm a complete separation has ``p = 1/6``, although every bootstrap replicate then gives
  ``P(X > Y) = 1`` and the percentile interval collapses to ``[1, 1]``.

Why not import ``rliable``: on numpy 2 it only imports with ``arch<8`` and ``pandas<3`` pinned, i.e.
two heavy dependencies (and a pin that will age) for what is a few lines of numpy. Everything here
is plain numpy, vectorised over bootstrap replicates; the tests check the IQM against
``scipy.stats.trim_mean``, the interval's coverage on synthetic draws whose answer is known, and
``P(X>Y)`` on identical and separated distributions.

Curve alignment (:func:`align_curves`) and the per-run summaries (:func:`normalised_auc`,
:func:`frames_to_threshold`) live here too: they are the numbers the table reports.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

__all__ = [
    "align_curves",
    "frames_to_threshold",
    "iqm",
    "normalised_auc",
    "probability_of_improvement",
    "probability_of_improvement_ci",
    "probability_of_improvement_test",
    "smallest_p_value",
    "stratified_bootstrap_ci",
]

Statistic = Callable[..., np.ndarray]

# Bootstrap replicates are drawn in chunks so that one chunk holds at most this many scores.
_CHUNK_ELEMENTS = 4_000_000


def iqm(scores: np.ndarray | Sequence[float], axis: int | None = None) -> np.ndarray | float:
    """Interquartile mean: the mean of the scores left after cutting 25 % from each end.

    The number cut from each end is ``int(0.25 * n)``, as in ``scipy.stats.trim_mean`` (which
    rliable calls), so with fewer than 4 scores nothing is cut and the IQM is the mean.

    Args:
        scores: the scores.
        axis: the axis to reduce. Defaults to ``None`` (all scores, flattened, as rliable does for
            a runs × tasks matrix).

    Returns:
        The IQM (a float when ``axis`` is ``None``, else an array without ``axis``).

    Examples:
        >>> float(iqm([1.0, 2.0, 3.0, 4.0]))  # cut 1 from each end: mean of 2 and 3
        2.5
        >>> float(iqm([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 1000.0]))  # the outlier is cut
        3.5
        >>> iqm(np.array([[1.0, 10.0], [2.0, 20.0], [3.0, 30.0], [4.0, 40.0]]), axis=0)
        array([ 2.5, 25. ])
    """
    x = np.asarray(scores, dtype=float)
    if axis is None:
        x, axis = x.reshape(-1), 0
    n = x.shape[axis]
    if n == 0:
        raise ValueError("iqm of an empty set of scores is undefined.")
    cut = int(0.25 * n)
    kept = np.sort(x, axis=axis).take(np.arange(cut, n - cut), axis=axis)
    out = kept.mean(axis=axis)
    return float(out) if out.ndim == 0 else out


def _as_runs_by_tasks(scores: np.ndarray | Sequence[float]) -> np.ndarray:
    x = np.asarray(scores, dtype=float)
    if x.ndim == 0:
        raise ValueError(f"scores must have a runs axis, got a scalar {x!r}.")
    if x.ndim == 1:
        x = x[:, None]
    if x.shape[0] == 0:
        raise ValueError("scores hold no runs.")
    return x


def _percentile_interval(
    replicates: np.ndarray, confidence: float
) -> tuple[np.ndarray, np.ndarray]:
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence}.")
    tail = 100.0 * (1.0 - confidence) / 2.0
    low, high = np.percentile(replicates, [tail, 100.0 - tail], axis=0)
    return low, high


def stratified_bootstrap_ci(
    scores: np.ndarray | Sequence[float],
    statistic: Statistic = iqm,
    *,
    reps: int = 10_000,
    confidence: float = 0.95,
    rng: np.random.Generator | int | None = None,
) -> tuple[np.ndarray | float, np.ndarray | float, np.ndarray | float]:
    """Point estimate and percentile interval of ``statistic`` under a stratified bootstrap.

    Each replicate redraws, for every task (column) separately, ``n_runs`` runs with replacement;
    the statistic is then computed over the replicate's runs × tasks scores (flattened), separately
    for every index of any trailing axes. A learning curve is a ``(n_runs, 1, n_frames)`` array:
    the same seeds are redrawn for all frames, so the band is that of whole curves.

    Args:
        scores: ``(n_runs,)``, ``(n_runs, n_tasks)`` or ``(n_runs, n_tasks, *extra)`` scores.
        statistic: called as ``statistic(x, axis=1)`` on ``(reps, n_runs * n_tasks, *extra)``
            arrays and as ``statistic(x, axis=0)`` for the point estimate. Defaults to :func:`iqm`.
        reps: number of bootstrap replicates. Defaults to ``10_000``.
        confidence: interval size. Defaults to ``0.95``.
        rng: a numpy ``Generator`` or a seed. Defaults to ``None`` (fresh entropy).

    Returns:
        ``(estimate, low, high)``; floats for scalar statistics, arrays shaped ``extra`` otherwise.

    Examples:
        >>> scores = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
        >>> est, low, high = stratified_bootstrap_ci(scores, reps=2000, rng=0)
        >>> float(est), bool(low < est < high), bool(1.0 <= low and high <= 6.0)
        (3.5, True, True)
        >>> curves = np.array([[0.0, 1.0], [0.0, 2.0], [0.0, 3.0]])[:, None, :]  # 3 runs, 2 frames
        >>> est, low, high = stratified_bootstrap_ci(curves, reps=500, rng=0)
        >>> est.tolist(), low.tolist()[0], high.tolist()[0]
        ([0.0, 2.0], 0.0, 0.0)
    """
    if not isinstance(reps, int) or isinstance(reps, bool):
        raise TypeError(f"reps must be an int, got {type(reps).__name__}.")
    if reps < 1:
        raise ValueError(f"reps must be >= 1, got {reps}.")
    x = _as_runs_by_tasks(scores)
    n_runs, n_tasks = x.shape[:2]
    extra = x.shape[2:]
    rng = np.random.default_rng(rng)
    estimate = np.asarray(statistic(x.reshape(n_runs * n_tasks, *extra), axis=0))
    per_rep = n_runs * n_tasks * int(np.prod(extra, dtype=int))
    chunk = max(1, _CHUNK_ELEMENTS // per_rep)
    replicates = []
    tasks = np.arange(n_tasks)
    for start in range(0, reps, chunk):
        size = min(chunk, reps - start)
        idx = rng.integers(0, n_runs, size=(size, n_runs, n_tasks))
        sample = x[idx, tasks]  # (size, n_runs, n_tasks, *extra)
        replicates.append(statistic(sample.reshape(size, n_runs * n_tasks, *extra), axis=1))
    low, high = _percentile_interval(np.concatenate(replicates, axis=0), confidence)
    if estimate.ndim == 0:
        return float(estimate), float(low), float(high)
    return estimate, low, high


def _poi(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``P(X > Y) + P(X = Y) / 2`` over all pairs, per task, averaged over tasks.

    ``x`` is ``(..., n, tasks)``, ``y`` is ``(..., m, tasks)``; returns ``(...)``.
    """
    xe, ye = x[..., :, None, :], y[..., None, :, :]
    wins = (xe > ye).mean(axis=(-3, -2)) + 0.5 * (xe == ye).mean(axis=(-3, -2))
    return wins.mean(axis=-1)


def probability_of_improvement(
    x: np.ndarray | Sequence[float], y: np.ndarray | Sequence[float]
) -> float:
    """Probability that a random run of X scores above a random run of Y (ties count half).

    This is rliable's ``probability_of_improvement``: per task, the Mann-Whitney U statistic of
    X over Y divided by ``n·m``; then the mean over tasks.

    Args:
        x: ``(n,)`` or ``(n, n_tasks)`` scores of the candidate.
        y: ``(m,)`` or ``(m, n_tasks)`` scores of the reference (same tasks, in the same order).

    Returns:
        A probability in ``[0, 1]``; ``0.5`` when X and Y are exchangeable.

    Examples:
        >>> probability_of_improvement([3.0, 4.0], [1.0, 2.0])
        1.0
        >>> probability_of_improvement([1.0, 2.0], [1.0, 2.0])
        0.5
        >>> probability_of_improvement([1.0, 3.0], [2.0])
        0.5
    """
    xa, ya = _as_runs_by_tasks(x), _as_runs_by_tasks(y)
    if xa.shape[1:] != ya.shape[1:]:
        raise ValueError(f"x and y must share their task axis, got {xa.shape} and {ya.shape}.")
    return float(_poi(xa, ya))


def probability_of_improvement_ci(
    x: np.ndarray | Sequence[float],
    y: np.ndarray | Sequence[float],
    *,
    reps: int = 10_000,
    confidence: float = 0.95,
    rng: np.random.Generator | int | None = None,
) -> tuple[float, float, float]:
    """``P(X > Y)`` with a percentile interval from independent stratified bootstraps of X and Y.

    Args:
        x: ``(n,)`` or ``(n, n_tasks)`` scores of the candidate.
        y: ``(m,)`` or ``(m, n_tasks)`` scores of the reference.
        reps: bootstrap replicates. Defaults to ``10_000``.
        confidence: interval size. Defaults to ``0.95``.
        rng: a numpy ``Generator`` or a seed. Defaults to ``None``.

    Returns:
        ``(estimate, low, high)``.

    Examples:
        >>> est, low, high = probability_of_improvement_ci([5.0, 6.0, 7.0], [1.0, 2.0, 3.0], rng=0)
        >>> est, low, high
        (1.0, 1.0, 1.0)
    """
    xa, ya = _as_runs_by_tasks(x), _as_runs_by_tasks(y)
    estimate = probability_of_improvement(xa, ya)
    rng = np.random.default_rng(rng)
    (n, n_tasks), m = xa.shape, ya.shape[0]
    chunk = max(1, _CHUNK_ELEMENTS // (n * m * n_tasks))
    tasks = np.arange(n_tasks)
    replicates = []
    for start in range(0, reps, chunk):
        size = min(chunk, reps - start)
        xs = xa[rng.integers(0, n, size=(size, n, n_tasks)), tasks]
        ys = ya[rng.integers(0, m, size=(size, m, n_tasks)), tasks]
        replicates.append(_poi(xs, ys))
    low, high = _percentile_interval(np.concatenate(replicates), confidence)
    return estimate, float(low), float(high)


def align_curves(
    curves: Sequence[tuple[np.ndarray, np.ndarray]],
) -> tuple[np.ndarray, np.ndarray]:
    """Put learning curves whose eval frames differ slightly on one frame grid.

    The grid is the union of all runs' eval frames restricted to the range every run covers
    (from the latest first frame to the earliest last frame); each run is linearly interpolated
    onto it. Nothing is extrapolated, so every grid point holds a value of every seed; when the
    runs share their eval frames (the usual case) the grid is exactly those frames and nothing is
    interpolated.

    Args:
        curves: ``(frames, values)`` pairs, frames strictly increasing.

    Returns:
        ``(grid, matrix)`` with ``matrix`` of shape ``(n_runs, len(grid))``.

    Raises:
        ValueError: if there are no curves or their frame ranges do not overlap.

    Examples:
        >>> grid, m = align_curves([(np.array([0, 10, 20]), np.array([0.0, 1.0, 2.0])),
        ...                         (np.array([0, 11, 21]), np.array([0.0, 2.2, 4.2]))])
        >>> grid.tolist()
        [0, 10, 11, 20]
        >>> m.round(2).tolist()
        [[0.0, 1.0, 1.1, 2.0], [0.0, 2.0, 2.2, 4.0]]
    """
    if not curves:
        raise ValueError("no curves to align.")
    start = max(f[0] for f, _ in curves)
    stop = min(f[-1] for f, _ in curves)
    if start > stop:
        raise ValueError(
            f"curves share no frame range (latest start {start} > earliest end {stop})."
        )
    union = np.unique(np.concatenate([np.asarray(f) for f, _ in curves]))
    grid = union[(union >= start) & (union <= stop)]
    matrix = np.stack([np.interp(grid, f, v) for f, v in curves])
    return grid, matrix


def normalised_auc(frames: np.ndarray, values: np.ndarray) -> float:
    """Area under a curve (trapezoids) divided by its frame span: the mean return over training.

    Args:
        frames: increasing frames.
        values: the curve's values at ``frames``.

    Returns:
        The normalised area (the single value when there is only one point).

    Examples:
        >>> normalised_auc(np.array([0, 10, 20]), np.array([0.0, 10.0, 10.0]))
        7.5
    """
    frames, values = np.asarray(frames, dtype=float), np.asarray(values, dtype=float)
    if frames.size == 1:
        return float(values[0])
    return float(np.trapezoid(values, frames) / (frames[-1] - frames[0]))


def frames_to_threshold(frames: np.ndarray, values: np.ndarray, threshold: float) -> int | None:
    """First eval frame whose value is at least ``threshold``; ``None`` if it is never reached.

    Args:
        frames: increasing frames.
        values: the curve's values at ``frames``.
        threshold: the return to reach.

    Returns:
        The frame, or ``None``.

    Examples:
        >>> frames_to_threshold(np.array([0, 10, 20]), np.array([-5.0, 1.0, 3.0]), 1.0)
        10
        >>> frames_to_threshold(np.array([0, 10, 20]), np.array([-5.0, 1.0, 3.0]), 4.0) is None
        True
    """
    hits = np.flatnonzero(np.asarray(values) >= threshold)
    return int(np.asarray(frames)[hits[0]]) if hits.size else None


def _poi_along(x: np.ndarray, y: np.ndarray, axis: int = -1) -> np.ndarray:
    """:func:`_poi` of one task, runs along ``axis`` (scipy's vectorised-statistic shape)."""
    return _poi(np.moveaxis(x, axis, -1)[..., None], np.moveaxis(y, axis, -1)[..., None])


def probability_of_improvement_test(
    x: np.ndarray | Sequence[float],
    y: np.ndarray | Sequence[float],
    *,
    alternative: str = "greater",
    max_exact: int = 100_000,
    rng: np.random.Generator | int | None = None,
) -> float:
    """p-value of the permutation test of ``P(X > Y) = 0.5`` against ``alternative``.

    Under the null hypothesis the ``n + m`` scores are exchangeable, so every split of them into
    groups of ``n`` and ``m`` is equally likely; the p-value is the share of splits whose
    ``P(X > Y)`` is at least as extreme as the observed one. All splits are enumerated when there
    are at most ``max_exact`` of them (exact), else ``max_exact`` random ones are drawn.

    Args:
        x: ``(n,)`` scores of the candidate (one task), ``n >= 2``.
        y: ``(m,)`` scores of the reference, ``m >= 2``.
        alternative: ``"greater"`` (X tends to score higher), ``"less"`` or ``"two-sided"``.
            Defaults to ``"greater"``.
        max_exact: the largest number of splits enumerated. Defaults to ``100_000``.
        rng: a numpy ``Generator`` or a seed, used only when not enumerating. Defaults to ``None``.

    Returns:
        The p-value, in ``(0, 1]``.

    Examples:
        >>> round(probability_of_improvement_test([5.0, 6.0], [1.0, 2.0]), 4)  # 1 of 6 splits
        0.1667
        >>> round(probability_of_improvement_test([5.0, 6.0, 7.0], [1.0, 2.0, 3.0]), 4)
        0.05
    """
    xa, ya = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if xa.ndim != 1 or ya.ndim != 1 or xa.size < 2 or ya.size < 2:
        raise ValueError(
            f"x and y must be 1-D with at least 2 scores each, got {xa.shape} and {ya.shape}."
        )
    if alternative not in ("greater", "less", "two-sided"):
        raise ValueError(f"alternative must be greater, less or two-sided, got {alternative!r}.")
    from scipy.stats import permutation_test  # only the claims need scipy

    splits = math.comb(xa.size + ya.size, xa.size)
    result = permutation_test(
        (xa, ya),
        _poi_along,
        permutation_type="independent",
        vectorized=True,
        n_resamples=np.inf if splits <= max_exact else max_exact,
        alternative=alternative,
        rng=np.random.default_rng(rng),
    )
    return float(result.pvalue)


def smallest_p_value(n: int, m: int, alternative: str = "greater") -> float:
    """The smallest p-value :func:`probability_of_improvement_test` can give with ``n`` and ``m``
    scores: one split in ``C(n + m, n)`` (two for ``"two-sided"``). When it is not below the
    test's level, no outcome of that many seeds can decide the question.

    Examples:
        >>> smallest_p_value(2, 2), smallest_p_value(3, 3), round(smallest_p_value(5, 5), 4)
        (0.16666666666666666, 0.05, 0.004)
    """
    return (2.0 if alternative == "two-sided" else 1.0) / math.comb(n + m, n)
