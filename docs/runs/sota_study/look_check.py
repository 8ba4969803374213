"""The study's tests, cross-checked against the pinned code: the same cells (area scores per
cell and arm) through ``stratified_rank_test`` (and, for the final test, ``pooled_poi_ci``) of
main and of the pinned commit's worktree, which the pre-registration names. Both must print
the same figures.

    python docs/runs/sota_study/look_check.py [/work/sota]          # the look: seeds 200-202
    python docs/runs/sota_study/look_check.py --final [/work/sota]  # the final test: all seeds

It refuses to run before the test's jobs are exported (jobs 0-35 for the look, all 72 for the
final test): until then the pre-registration allows no p-value of that stage.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import sys
from pathlib import Path

from torchrl_select.analysis import stratified

STUDY = Path(__file__).resolve().parent


def pinned_module(worktree: Path):
    """The pinned worktree's ``stratified.py``, loaded on its own (at that commit it imports
    only numpy and scipy)."""
    path = worktree / "torchrl_select" / "analysis" / "stratified.py"
    spec = importlib.util.spec_from_file_location("pinned_stratified", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up by name
    spec.loader.exec_module(module)
    return module


def main(argv: list[str]) -> int:
    final = "--final" in argv
    rest = [a for a in argv if a != "--final"]
    worktree = Path(rest[0] if rest else "/work/sota")
    design, runs, _ = stratified.study_runs(STUDY, stratified.StratifiedDesign)
    seeds = design.seeds if final else design.seeds[: design.futility_seeds]
    stage = "final test" if final else "look"
    missing = [(*key, s) for key in design.keys for s in seeds if s not in runs.get(key, {})]
    if missing:
        print(f"the {stage}'s runs are not all exported: {len(missing)} missing, e.g. {missing[0]}")
        return 1
    cells = stratified._scores(runs, design, seeds, "area")
    pinned = pinned_module(worktree)
    same = True
    results = [stratified.stratified_rank_test(cells), pinned.stratified_rank_test(cells)]
    for name, result in zip(("main", f"pinned ({worktree})"), results, strict=True):
        print(
            f"{name}: U = {result.u:g} of {result.pairs} pairs, P(A > B) = {result.poi:.4f}, "
            f"two-sided p = {result.p_two_sided:.6f} ({result.method})"
        )
    same &= dataclasses.astuple(results[0]) == dataclasses.astuple(results[1])  # every field
    if final:
        intervals = [stratified.pooled_poi_ci(cells), pinned.pooled_poi_ci(cells)]
        for name, (low, high) in zip(("main", "pinned"), intervals, strict=True):
            print(f"{name}: pooled P(A > B) 95 % bootstrap interval {low:.4f} to {high:.4f}")
        same &= intervals[0] == intervals[1]
    agreed = "the same test and interval" if final else "the same test"
    print(agreed if same else "THE TWO DIFFER")
    return 0 if same else 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
