"""Power and type-I error of the confirmatory study's pre-registered design, by simulation.

    python docs/runs/confirm_study/power_simulation.py            # about 10 s on 2 cores

The design (PREREGISTRATION.md beside this file): two arms of N seeds each, unpaired; one
interim look once the first N/2 seeds of both arms have finished, which stops for efficacy if
the exact one-sided Mann-Whitney p < 0.0056 (O'Brien-Fleming for one look at half the
information); otherwise the final test on all N seeds per arm rejects at p <= 0.045. The
futility rule is non-binding, so it is ignored here (that can only overstate type-I error and
understate power).

Scores are simulated, not taken from runs: arm A = arm B shifted so that P(A > B) equals the
assumed effect. "normal": both arms normal with equal spread. "unequal": normal, arm A's
spread twice arm B's, as in the pilot (SD 577 against 291 on area), with the shift chosen for
the same P(A > B). The rank test only sees ranks, so units do not matter.
"""

from __future__ import annotations

import numpy as np
from scipy import stats

INTERIM_P = 0.0056
FINAL_ALPHA = 0.045
PILOT_POI = 0.68  # the pilot's P(top-k T=2 > uniform) on area under the curve, 5 against 5
REPLICATES = 20_000
SIZES = (20, 24, 28, 30, 32, 34, 36, 40)


def one_sided_p(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Exact one-sided Mann-Whitney p-values of ``a`` above ``b``, one per row."""
    return stats.mannwhitneyu(a, b, alternative="greater", method="exact", axis=1).pvalue


def shift_for(poi: float, sd_a: float, sd_b: float) -> float:
    """The mean shift of A over B (normal arms) that gives P(A > B) = ``poi``."""
    return float(np.hypot(sd_a, sd_b) * stats.norm.ppf(poi))


def design(n: int, poi: float, sd_a: float, rng: np.random.Generator) -> dict[str, float]:
    """Rejection rates of the pre-registered design at ``n`` seeds per arm."""
    b = rng.normal(0.0, 1.0, size=(REPLICATES, n))
    a = rng.normal(shift_for(poi, sd_a, 1.0), sd_a, size=(REPLICATES, n))
    half = n // 2
    interim = one_sided_p(a[:, :half], b[:, :half]) < INTERIM_P
    final = one_sided_p(a, b) <= FINAL_ALPHA
    futile = a[:, :half].mean(1) - b[:, :half].mean(1) <= 0
    return {
        "reject": float(np.mean(interim | final)),
        "stop_at_interim": float(np.mean(interim)),
        "reject_if_futility_binding": float(np.mean(interim | (final & ~futile))),
    }


def main() -> None:
    rng = np.random.default_rng(20261216)
    print(f"{REPLICATES} replicates per row; interim p < {INTERIM_P}, final p <= {FINAL_ALPHA}")
    print("model    N/arm  P(A>B)  rejects  stops at interim  rejects (futility binding)")
    for model, sd_a in (("normal", 1.0), ("unequal", 2.0)):
        for n in SIZES:
            for poi in (0.5, PILOT_POI):
                r = design(n, poi, sd_a, rng)
                print(
                    f"{model:8s} {n:5d}  {poi:6.2f}  {r['reject']:7.3f}  "
                    f"{r['stop_at_interim']:16.3f}  {r['reject_if_futility_binding']:.3f}"
                )


if __name__ == "__main__":
    main()
