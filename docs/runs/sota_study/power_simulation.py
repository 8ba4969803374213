"""Power and type-I error of the sota study's pre-registered design, by simulation.

    python docs/runs/sota_study/power_simulation.py            # about a minute on 2 cores

The design (PREREGISTRATION.md beside this file): 6 cells (TD3, SAC × HalfCheetah, Hopper,
Walker2d), N seeds per arm in each, unpaired. The primary test is the stratified rank test of
torchrl_select.analysis.stratified (per-cell Mann-Whitney counts summed, exact null by
convolution), two-sided, rejecting at p <= 0.05. A non-binding futility look once N/2 seeds
of every cell and arm have finished stops the study if its two-sided p > 0.5; being
non-binding, it cannot raise the type-I error, and the "binding" column shows the most
power it can cost.

Scores are simulated, not taken from runs: in each cell arm B ~ Normal(0, 1) and arm A is
normal, shifted so that P(A > B) in that cell has the value of the row. Models:
- "equal": the same P(A > B) in every cell, equal spreads;
- "unequal": the same, with arm A's spread twice arm B's (as in the DDPG pilot);
- "half the cells": the whole effect in three of the six cells (the others at 0.5), sized
  so that the pooled P(A > B) matches the row.
The test sees only ranks within cells, so units and cell means do not matter.
"""

from __future__ import annotations

import numpy as np
from scipy import stats

from torchrl_select.analysis.stratified import null_distribution

CELLS = 6
REPLICATES = 20_000
SIZES = (4, 5, 6, 7, 8)
EFFECTS = (0.5, 0.64, 0.70)
ALPHA = 0.05
FUTILITY_P = 0.7


def two_sided_p(u: np.ndarray, n: int) -> np.ndarray:
    """Exact two-sided p of each ΣU over CELLS cells of n against n seeds (no ties)."""
    law = null_distribution([(n, n)] * CELLS)
    distance = np.abs(np.arange(law.size) - CELLS * n * n / 2)
    p_of_u = np.array([law[distance >= d - 1e-9].sum() for d in distance])
    return p_of_u[np.rint(u).astype(int)]


def u_statistic(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """ΣU over the cells: a and b are (replicates, cells, n)."""
    return (a[..., :, None] > b[..., None, :]).sum(axis=(-1, -2, -3)).astype(float)


def shifts(model: str, poi: float) -> tuple[np.ndarray, float]:
    """Per-cell shift of arm A and its spread, for a pooled P(A > B) of ``poi``."""
    spread = 2.0 if model == "unequal" else 1.0
    if model == "half the cells":  # three cells at P(A > B) = 0.5 + 2 (poi - 0.5)
        s = np.hypot(1.0, spread) * stats.norm.ppf(0.5 + 2 * (poi - 0.5))
        return np.array([s, s, s, 0, 0, 0]), spread
    return np.full(CELLS, np.hypot(1.0, spread) * stats.norm.ppf(poi)), spread


def simulate(model: str, n: int, poi: float, rng: np.random.Generator) -> dict[str, float]:
    shift, spread = shifts(model, poi)
    b = rng.normal(0.0, 1.0, size=(REPLICATES, CELLS, n))
    a = rng.normal(shift[None, :, None], spread, size=(REPLICATES, CELLS, n))
    half = n // 2
    final = two_sided_p(u_statistic(a, b), n) <= ALPHA
    futile = two_sided_p(u_statistic(a[..., :half], b[..., :half]), half) > FUTILITY_P
    return {"reject": float(final.mean()), "futile": float(futile.mean()),
            "binding": float((final & ~futile).mean())}  # fmt: skip


def main() -> None:
    rng = np.random.default_rng(20261221)
    print(f"{REPLICATES} replicates per row; {CELLS} cells; two-sided exact stratified rank "
          f"test at p <= {ALPHA}; futility look at N/2 stops if p > {FUTILITY_P}")  # fmt: skip
    print("model          N/arm/cell  jobs  P(A>B)  rejects  futility stop  "
          "rejects (futility binding)")  # fmt: skip
    for model in ("equal", "unequal", "half the cells"):
        for n in SIZES:
            for poi in EFFECTS:
                r = simulate(model, n, poi, rng)
                print(f"{model:14s} {n:10d}  {2 * CELLS * n:4d}  {poi:6.2f}  "
                      f"{r['reject']:7.3f}  {r['futile']:13.3f}  {r['binding']:.3f}")  # fmt: skip


if __name__ == "__main__":
    main()
