"""A rank test of two arms pooled over cells (algorithm × environment), stratified by cell.

Scores are only compared within a cell (an area on Hopper says nothing against one on
HalfCheetah). In each cell, the Mann-Whitney count U is how many (A, B) pairs A wins, ties
counting half; the pooled statistic is P(A > B) = ΣU / Σ n·m over the cells. Under the null
hypothesis the arm labels are exchangeable within each cell, so the null distribution of ΣU
comes from relabelling seeds within cells. This is van Elteren's test with the weights that
make it a pooled P(A > B) (with equal cell sizes the two coincide); scipy has the per-cell
``mannwhitneyu`` but not the pooled one, so it is put together here from ``rankdata``:

- without ties the null distribution of ΣU is exact: the convolution of the cells' exact U
  distributions (each counted by the classic recursion);
- with ties, a Monte Carlo over random relabellings within cells (midranks kept).

Examples:
    >>> import numpy as np
    >>> cells = [(np.array([3.0, 4.0, 5.0]), np.array([0.0, 1.0, 2.0]))] * 2
    >>> result = stratified_rank_test(cells)
    >>> result.poi, round(result.p_two_sided, 4), result.method
    (1.0, 0.005, 'exact')
"""

from __future__ import annotations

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
        counts = u_counts(n, m)
        law = np.convolve(law, counts / counts.sum())
    return law


def _u(a: np.ndarray, b: np.ndarray) -> float:
    ranks = stats.rankdata(np.concatenate([a, b]))
    return float(ranks[: len(a)].sum() - len(a) * (len(a) + 1) / 2)


def _check(cells: Sequence[Cell]) -> list[Cell]:
    if not cells:
        raise ValueError("stratified_rank_test needs at least one cell, got none.")
    out = []
    for i, (a, b) in enumerate(cells):
        a, b = np.asarray(a, float).ravel(), np.asarray(b, float).ravel()
        if len(a) == 0 or len(b) == 0:
            raise ValueError(f"cell {i} has {len(a)} and {len(b)} scores; each arm needs one.")
        if not (np.isfinite(a).all() and np.isfinite(b).all()):
            raise ValueError(f"cell {i} holds a score that is not finite (NaN or inf).")
        out.append((a, b))
    return out


def _monte_carlo_u(cells: list[Cell], permutations: int, rng: np.random.Generator) -> np.ndarray:
    """ΣU of ``permutations`` random relabellings within cells (midranks, ties kept)."""
    total = np.zeros(permutations)
    for a, b in cells:
        ranks = stats.rankdata(np.concatenate([a, b]))
        order = rng.random((permutations, len(ranks))).argsort(axis=1)[:, : len(a)]
        total += ranks[order].sum(axis=1) - len(a) * (len(a) + 1) / 2
    return total


def stratified_rank_test(
    cells: Sequence[Cell], *, permutations: int = 100_000,
    rng: np.random.Generator | int | None = 0, method: str = "auto",
) -> StratifiedResult:  # fmt: skip
    """Tests P(A > B) = 0.5 with the arms compared only within cells, then pooled.

    Args:
        cells: per cell, arm A's and arm B's scores (one per seed; sizes may differ).
        permutations: relabellings of the Monte Carlo null when scores tie. Defaults to
            ``100_000``.
        rng: seed or generator of that Monte Carlo. Defaults to ``0``.
        method: ``"auto"`` (exact without ties, else Monte Carlo), ``"exact"`` (refused when
            scores tie) or ``"monte_carlo"``. Defaults to ``"auto"``.

    Returns:
        The pooled P(A > B), its one- and two-sided p values, and which null was used.

    Raises:
        ValueError: no cells, an empty arm, a score that is not finite, an unknown ``method``,
            or ``method="exact"`` with tied scores.
    """
    if method not in ("auto", "exact", "monte_carlo"):
        raise ValueError(f"method must be 'auto', 'exact' or 'monte_carlo', got {method!r}.")
    cells = _check(cells)
    u = sum(_u(a, b) for a, b in cells)
    pairs = sum(len(a) * len(b) for a, b in cells)
    centre = pairs / 2
    ties = any(len(np.unique(np.concatenate(c))) < len(np.concatenate(c)) for c in cells)
    if ties and method == "exact":
        raise ValueError("method='exact' needs scores without ties; use 'monte_carlo' or 'auto'.")
    if method == "exact" or (method == "auto" and not ties):
        law = null_distribution([(len(a), len(b)) for a, b in cells])
        k = np.arange(law.size)
        greater, less = law[k >= u - 1e-9].sum(), law[k <= u + 1e-9].sum()
        two = law[np.abs(k - centre) >= abs(u - centre) - 1e-9].sum()
        method = "exact"
    else:
        null = _monte_carlo_u(cells, permutations, np.random.default_rng(rng))

        def share(hits: np.ndarray) -> float:
            return (1 + hits.sum()) / (1 + permutations)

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
        >>> import numpy as np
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
