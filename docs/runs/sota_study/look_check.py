"""The futility look, cross-checked against the pinned code: the same cells (area scores of
seeds 200-202, per cell and arm) through ``stratified_rank_test`` of main and of the pinned
commit's worktree, which the pre-registration names. Both must print the same test.

    python docs/runs/sota_study/look_check.py [/work/sota]     # after jobs 0-35 are exported

It refuses to run before the look's 36 jobs are exported: until then the pre-registration
allows no p-value of this study.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import sys
from pathlib import Path

from torchrl_select.analysis import stratified

STUDY = Path(__file__).resolve().parent


def pinned_test(worktree: Path):
    """``stratified_rank_test`` of the pinned worktree's ``stratified.py``, loaded on its own
    (at that commit it imports only numpy and scipy)."""
    path = worktree / "torchrl_select" / "analysis" / "stratified.py"
    spec = importlib.util.spec_from_file_location("pinned_stratified", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up by name
    spec.loader.exec_module(module)
    return module.stratified_rank_test


def main() -> int:
    worktree = Path(sys.argv[1] if len(sys.argv) > 1 else "/work/sota")
    design, runs, _ = stratified.study_runs(STUDY, stratified.StratifiedDesign)
    first = design.seeds[: design.futility_seeds]
    missing = [(*key, s) for key, per_seed in runs.items() for s in first if s not in per_seed]
    if missing:
        print(f"the look's runs are not all exported: {len(missing)} missing, e.g. {missing[0]}")
        return 1
    cells = stratified._scores(runs, design, first, "area")
    ours, theirs = stratified.stratified_rank_test(cells), pinned_test(worktree)(cells)
    for name, result in (("main", ours), (f"pinned ({worktree})", theirs)):
        print(
            f"{name}: U = {result.u:g} of {result.pairs} pairs, P(A > B) = {result.poi:.4f}, "
            f"two-sided p = {result.p_two_sided:.6f} ({result.method})"
        )
    same = dataclasses.astuple(ours) == dataclasses.astuple(theirs)  # the same fields at both
    print("the same test" if same else "THE TWO DIFFER")
    return 0 if same else 2


if __name__ == "__main__":
    sys.exit(main())
