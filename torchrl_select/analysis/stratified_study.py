"""The pre-registered analysis of a study across cells (algorithm × environment), such as
``docs/runs/sota_study``, whose ``design.yaml`` names ``algorithms``: :func:`stratified_section`
shows no more than the stage its runs reached (progress; the futility look; the verdict of the
stratified rank test of :mod:`.stratified`, a table per cell and the curves).

Examples:
    >>> design = StratifiedDesign(seeds=(200, 201), algorithms=("td3",), environments=("E",))
    >>> design.cells, design.n_jobs
    ([('td3', 'E')], 4)
"""

import dataclasses
from pathlib import Path

import numpy as np
import yaml

from .confirm import DESIGN, StudyDesign, area, compare, format_p, plot_groups, sayer, study_runs
from .model import Group, Run
from .report import markdown_table
from .stratified import pooled_poi_ci, stratified_rank_test

PUBLISHED = "published_baselines.csv"  # env,source,frames,mean,std,seeds
Cell = tuple[str, str]  # (algorithm, env id)
Runs = dict[tuple[str, str, str], dict[int, Run]]  # (algorithm, env, arm) -> seed -> run


@dataclasses.dataclass(frozen=True)
class StratifiedDesign(StudyDesign):
    """The pre-registered design of a study across cells. Defaults are the sota study's."""

    algorithms: tuple[str, ...] = ("td3", "sac")
    environments: tuple[str, ...] = ("HalfCheetah-v5", "Hopper-v5", "Walker2d-v5")
    seeds: tuple[int, ...] = tuple(range(200, 206))  # in the order the jobs run
    futility_seeds: int = 3
    futility_p: float = 0.7  # stop for futility if the two-sided p exceeds this
    alpha: float = 0.05  # two-sided
    assumed_poi: float = 0.70
    area_frames: tuple[int, int] = (25_000, 100_000)
    budget: int = 100_000

    @property
    def cells(self) -> list[Cell]:
        return [(a, e) for a in self.algorithms for e in self.environments]

    @property
    def n_jobs(self) -> int:
        return len(self.cells) * 2 * len(self.seeds)

    @property
    def keys(self) -> list[tuple[str, str, str]]:
        return [(*cell, arm) for cell in self.cells for arm in self.arms]

    def key_of(self, run: Run) -> tuple:
        return run.info.get("algorithm"), run.info.get("env"), run.info.get("arm")


def is_stratified(study_dir: Path | str) -> bool:
    """Whether ``study_dir``'s ``design.yaml`` describes a study across cells."""
    path = Path(study_dir) / DESIGN
    return path.is_file() and "algorithms" in (yaml.safe_load(path.read_text()) or {})


def _scores(runs: Runs, design: StratifiedDesign, seeds: tuple[int, ...], metric: str) -> list:
    """Per cell, (A's scores, B's scores) in seed order: ``area`` or ``return`` at the budget."""

    def score(run: Run) -> float:
        if metric == "area":
            return area(run, design.area_frames)
        return float(np.interp(design.budget, run.frames, run.returns))

    return [tuple(np.array([score(runs[(*cell, arm)][s]) for s in seeds]) for arm in design.arms)
            for cell in design.cells]  # fmt: skip


def _cell_table(runs: Runs, design: StratifiedDesign, seeds: tuple[int, ...], reps: int,
                seed: int) -> str:  # fmt: skip
    rows = []
    areas, finals = (_scores(runs, design, seeds, m) for m in ("area", "return"))
    for (algorithm, env), (a, b), (fa, fb) in zip(design.cells, areas, finals, strict=True):
        rows.append([f"{algorithm.upper()}, {env}", f"{len(a)}, {len(b)}",
                     *compare(a, b, reps=reps, seed=seed).effect,
                     f"{fa.mean():.0f} / {fb.mean():.0f}",
                     compare(fa, fb, reps=reps, seed=seed).effect[1]])  # fmt: skip
    header = ["cell", "seeds (A, B)", "P(A > B) on area [95% CI]",
              "mean difference in area [95% CI, Welch]",
              f"mean return at {design.budget:,}: {design.higher} / {design.lower}",
              "difference in return [95% CI, Welch]"]  # fmt: skip
    return markdown_table(header, rows)


def _baseline_table(runs: Runs, design: StratifiedDesign, seeds: tuple[int, ...],
                    published: Path) -> str:  # fmt: skip
    """Our uniform arms beside published curves at the same frame counts (mean ± SD)."""
    rows = []
    for line in published.read_text().splitlines()[1:]:
        env, source, frames, mean, sd, n = line.split(",")
        rows.append([env, f"{source}, {n} seeds", frames, f"{float(mean):.0f} ± {float(sd):.0f}"])
    for algorithm, env in design.cells:
        members = [runs[(algorithm, env, design.lower)][s] for s in seeds]
        at = {f"{f}": [float(np.interp(f, r.frames, r.returns)) for r in members]
              for f in (50_000, design.budget)}  # fmt: skip
        at[f"area {design.area_frames[0]}-{design.area_frames[1]}"] = [
            area(r, design.area_frames) for r in members]  # fmt: skip
        for frames, values in at.items():
            source = f"ours, {algorithm.upper()} {design.lower}, {len(values)} seeds"
            spread = f"{np.mean(values):.0f} ± {np.std(values, ddof=1):.0f}"
            rows.append([env, source, frames, spread])
    rows.sort(key=lambda row: (row[0], row[2], row[1]))
    return markdown_table(["env", "source", "frames", "eval return, mean ± SD"], rows)


def stratified_section(
    study_dir: Path | str, out: Path | str, *, reps: int = 10_000, seed: int = 0
) -> list[str]:
    """The section's lines at its runs' stage, in the ``cells-*`` words of out/../template.md."""
    study_dir, out = Path(study_dir), Path(out)
    design = StratifiedDesign.load(study_dir / DESIGN)
    runs, n_skipped = study_runs(study_dir, design)
    first = design.seeds[: design.futility_seeds]
    say = sayer(study_dir, out, "cells", design, n_skipped, futility_last=first[-1],
                algorithms=" and ".join(a.upper() for a in design.algorithms),
                environments=", ".join(design.environments), n_cells=len(design.cells),
                n_done=sum(map(len, runs.values())), n_all=design.n_jobs)  # fmt: skip

    def complete(seeds: tuple[int, ...]) -> bool:
        return all(all(s in per_seed for s in seeds) for per_seed in runs.values())

    if not complete(first):
        return say("header", "before-futility", "reruns")
    look = stratified_rank_test(_scores(runs, design, first, "area"))
    futile = look.p_two_sided > design.futility_p
    lines = say("header", "futility", p=format_p(look.p_two_sided, 0.001), method=look.method,
                stopped="**stopped for futility**." if futile else "not stopped.")  # fmt: skip
    if not futile and not complete(design.seeds):
        return lines + say("before-final", "reruns")
    tested = first if futile else design.seeds
    cells = _scores(runs, design, tested, "area")
    result = stratified_rank_test(cells)
    low, high = pooled_poi_ci(cells, reps=reps, rng=seed)
    helps = "helps" if result.poi > 0.5 else "hurts"
    verdict = helps if result.p_two_sided <= design.alpha else "no difference detected"
    plot_groups([Group(key, [runs[key][s] for s in tested], f"{key[0].upper()} · {key[2]}")
                 for key in design.keys], None, out)  # fmt: skip
    published = study_dir / PUBLISHED
    baselines = _baseline_table(runs, design, tested, published) if published.is_file() else ""
    return lines + say("verdict", "final", "reruns", baselines=baselines, verdict=verdict,
                       n=len(tested), p=format_p(result.p_two_sided, 0.001), method=result.method,
                       poi=f"{result.poi:.2f}", poi_low=f"{low:.2f}", poi_high=f"{high:.2f}",
                       table=_cell_table(runs, design, tested, reps, seed))  # fmt: skip
