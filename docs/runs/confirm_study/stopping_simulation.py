"""What the confirmatory study's stop at its interim look can tell, by simulation.

    python docs/runs/confirm_study/stopping_simulation.py \
        > docs/runs/confirm_study/stopping_simulation.txt          # about 5 s on 2 cores

Written on 2026-12-21, after the interim look had stopped the study (PREREGISTRATION.md beside
this file, "Deviations"); it changes no verdict. The study stopped for efficacy at its one
interim look, 17 seeds against 17, when the exact one-sided Mann-Whitney p fell below 0.0056.
Only samples that happen to lead by enough stop a trial there, so a stopped trial overstates
its effect. This prints:

- the stopping margin: the observed U of the committed runs' areas (seeds 100-116) and the
  smallest U that stops, from the exact null distribution of U;
- the inflation: trials of 17 against 17 normal scores, simulated with the observed spreads of
  the two arms, for a range of true mean differences (none, fractions of the observed one, and
  the effect the study was sized for); for the trials that stop, the mean of their mean
  difference and of their P(A > B). Each row draws from its own seeded generator.

The functions are torchrl_select.analysis.stopping's; the results command prints the same
figures in docs/RESULTS.md's confirmatory section from the same runs and seeds.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from torchrl_select.analysis import stopping
from torchrl_select.analysis.confirm import Design, interim_areas


def main() -> None:
    study = Path(__file__).parent
    design = Design.load(study / "design.yaml")
    a, b = interim_areas(study)
    m = stopping.margin(a, b, design.interim_p)
    n = design.interim_seeds
    print(f"interim look: {n} against {n}, {design.higher} (A) against {design.lower} (B), area")
    print(
        f"observed U = {m.u:g} of {m.pairs} (P(A > B) = {m.u / m.pairs:.3f}), exact p = {m.p:.5f}"
    )
    print(f"smallest U that stops (p < {design.interim_p}): {m.u_stop}, p = {m.p_stop:.5f}; "
          f"U = {m.u_stop - 1}: p = {m.p_below:.5f}")  # fmt: skip
    print(
        f"observed mean difference {np.mean(a) - np.mean(b):+.1f}; "
        f"SD {np.std(a, ddof=1):.1f} (A), {np.std(b, ddof=1):.1f} (B)"
    )
    print(f"{stopping.REPLICATES:,} simulated trials per row, seed {stopping.SEED}")
    rows = stopping.inflation(a, b, level=design.interim_p, assumed_poi=design.assumed_poi)
    print(stopping.inflation_table(rows))


if __name__ == "__main__":
    main()
