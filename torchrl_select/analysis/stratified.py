"""A rank test of two arms pooled over cells (algorithm × environment), stratified by cell: the
per-cell Mann-Whitney U (pairs A wins, ties half) summed, P(A > B) = ΣU / Σ n·m (van Elteren's
test with those weights). The null relabels seeds within cells: exact (the convolution of the
cells' U laws) without ties, else Monte Carlo with midranks.

Examples:
    >>> cells = [(np.array([3.0, 4.0, 5.0]), np.array([0.0, 1.0, 2.0]))] * 2
    >>> result = stratified_rank_test(cells)
    >>> result.poi, round(result.p_two_sided, 4), result.method
    (1.0, 0.005, 'exact')
"""

import dataclasses
import functools
from collections.abc import Sequence

import numpy as np
from scipy import stats

Cell = tuple[np.ndarray, np.ndarray]  # (arm A's scores, arm B's scores), one per seed


@dataclasses.dataclass(frozen=True)
class StratifiedResult:
    """The pooled comparison of A against B."""

    u: float  # ΣU: pairs within cells that A wins, ties half
    pairs: int  # Σ n·m
    poi: float  # pooled P(A > B) = u / pairs
    p_two_sided: float
    p_greater: float  # one-sided, A above B
    p_less: float  # one-sided, A below B
    method: str  # "exact" or "Monte Carlo, 100,000 relabellings"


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


def _check(cells: Sequence[Cell]) -> list[Cell]:
    if not cells:
        raise ValueError("stratified_rank_test needs at least one cell, got none.")
    out = [(np.asarray(a, float).ravel(), np.asarray(b, float).ravel()) for a, b in cells]
    for i, (a, b) in enumerate(out):
        if len(a) == 0 or len(b) == 0:
            raise ValueError(f"cell {i} has {len(a)} and {len(b)} scores; each arm needs one.")
        if not (np.isfinite(a).all() and np.isfinite(b).all()):
            raise ValueError(f"cell {i} holds a score that is not finite (NaN or inf).")
    return out


def stratified_rank_test(
    cells: Sequence[Cell], *, permutations: int = 100_000,
    rng: np.random.Generator | int | None = 0, method: str = "auto",
) -> StratifiedResult:  # fmt: skip
    """Tests P(A > B) = 0.5 on ``cells`` (per cell, A's and B's scores), compared within cells.

    ``method``: ``"auto"`` (exact without ties, else Monte Carlo over ``permutations``
    relabellings drawn from ``rng``), ``"exact"`` (refused on ties) or ``"monte_carlo"``.
    """
    if method not in ("auto", "exact", "monte_carlo"):
        raise ValueError(f"method must be 'auto', 'exact' or 'monte_carlo', got {method!r}.")
    cells = _check(cells)
    ranks = [stats.rankdata(np.concatenate(c)) for c in cells]
    shift = [len(a) * (len(a) + 1) / 2 for a, _ in cells]  # a rank sum minus this is U
    u = sum(float(r[: len(a)].sum() - c) for r, (a, _), c in zip(ranks, cells, shift, strict=True))
    pairs = sum(len(a) * len(b) for a, b in cells)
    centre = pairs / 2
    ties = any(len(np.unique(r)) < len(r) for r in ranks)
    if ties and method == "exact":
        raise ValueError("method='exact' needs scores without ties; use 'monte_carlo' or 'auto'.")
    if method == "exact" or (method == "auto" and not ties):
        law = null_distribution([(len(a), len(b)) for a, b in cells])
        k = np.arange(law.size)
        greater, less = law[k >= u - 1e-9].sum(), law[k <= u + 1e-9].sum()
        two = law[np.abs(k - centre) >= abs(u - centre) - 1e-9].sum()
        method = "exact"
    else:  # ΣU of random relabellings within cells, midranks kept
        null, rng = np.zeros(permutations), np.random.default_rng(rng)
        for r, (a, _) in zip(ranks, cells, strict=True):
            order = rng.random((permutations, len(r))).argsort(axis=1)[:, : len(a)]
            null += r[order].sum(axis=1) - len(a) * (len(a) + 1) / 2
        share = lambda hits: (1 + hits.sum()) / (1 + permutations)  # noqa: E731
        greater, less = share(null >= u - 1e-9), share(null <= u + 1e-9)
        two = share(np.abs(null - centre) >= abs(u - centre) - 1e-9)
        method = f"Monte Carlo, {permutations:,} relabellings"
    return StratifiedResult(u, pairs, u / pairs, float(min(1.0, two)), float(min(1.0, greater)),
                            float(min(1.0, less)), method)  # fmt: skip


def pooled_poi_ci(
    cells: Sequence[Cell], *, reps: int = 10_000, confidence: float = 0.95,
    rng: np.random.Generator | int | None = 0,
) -> tuple[float, float]:  # fmt: skip
    """Percentile interval of the pooled P(A > B), resampling seeds within each cell and arm.

    Examples:
        >>> cells = [(np.arange(5.0) + 1, np.arange(5.0))] * 3
        >>> low, high = pooled_poi_ci(cells, reps=2000)
        >>> 0.3 < low < 0.6 < high <= 1.0
        True
    """
    cells, rng = _check(cells), np.random.default_rng(rng)
    wins, pairs = np.zeros(reps), 0
    for a, b in cells:
        ra = a[rng.integers(0, len(a), (reps, len(a)))]
        rb = b[rng.integers(0, len(b), (reps, len(b)))]
        diff = ra[:, :, None] - rb[:, None, :]
        wins += (diff > 0).sum(axis=(1, 2)) + 0.5 * (diff == 0).sum(axis=(1, 2))
        pairs += len(a) * len(b)
    tail = (1 - confidence) / 2 * 100
    low, high = np.percentile(wins / pairs, [tail, 100 - tail])
    return float(low), float(high)
