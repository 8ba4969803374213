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

The simulation itself is torchrl_select.analysis.confirm.simulate_design (the results page
uses it for the achieved power); up to commit 006ed2b it was written out in this file,
and power_simulation.txt is byte for byte the same from both.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from torchrl_select.analysis.confirm import Design, simulate_design

REPLICATES = 20_000
SIZES = (20, 24, 28, 30, 32, 34, 36, 40)


def main() -> None:
    design = Design.load(Path(__file__).with_name("design.yaml"))
    rng = np.random.default_rng(20261216)
    print(
        f"{REPLICATES} replicates per row; interim p < {design.interim_p}, "
        f"final p <= {design.final_alpha}"
    )
    print("model    N/arm  P(A>B)  rejects  stops at interim  rejects (futility binding)")
    for model, spread_ratio in (("normal", 1.0), ("unequal", 2.0)):
        for n in SIZES:
            for poi in (0.5, design.assumed_poi):
                r = simulate_design(
                    design, n, poi, spread_ratio=spread_ratio, replicates=REPLICATES, rng=rng
                )
                print(
                    f"{model:8s} {n:5d}  {poi:6.2f}  {r['reject']:7.3f}  "
                    f"{r['stop_at_interim']:16.3f}  {r['reject_if_futility_binding']:.3f}"
                )


if __name__ == "__main__":
    main()
