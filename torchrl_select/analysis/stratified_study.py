"""The pre-registered analysis of a study across cells (algorithm × environment), such as
``docs/runs/sota_study``: :func:`stratified_section` shows the stage its runs reached, never
more. Before the futility look: progress only. At the look: the pooled test on the first
seeds, and the stop if it is futile. At the end: the verdict of the stratified rank test
(:mod:`.stratified`), the pooled P(A > B), a table per cell and the curves.

A study is of this kind when its ``design.yaml`` names ``algorithms`` (:func:`is_stratified`).

Examples:
    >>> design = StratifiedDesign(seeds=(200, 201), algorithms=("td3",), environments=("E",))
    >>> design.cells, design.n_jobs
    ([('td3', 'E')], 4)
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import yaml
from scipy import stats

from . import stats as ours
from .model import Group, Run, Settings
from .report import markdown_table, plot_learning_curves, read_template
from .runs import load_runs
from .stratified import pooled_poi_ci, stratified_rank_test
from .sweep import summarise_group

DESIGN = "design.yaml"
PUBLISHED = "published_baselines.csv"  # env,source,frames,mean,std,seeds
Cell = tuple[str, str]  # (algorithm, env id)


@dataclasses.dataclass(frozen=True)
class StratifiedDesign:
    """The pre-registered design (``design.yaml``). Defaults are the sota study's."""

    higher: str = "topk2"  # arm A
    lower: str = "uniform"  # arm B
    algorithms: tuple[str, ...] = ("td3", "sac")
    environments: tuple[str, ...] = ("HalfCheetah-v5", "Hopper-v5", "Walker2d-v5")
    seeds: tuple[int, ...] = tuple(range(200, 206))  # in the order the jobs run
    futility_seeds: int = 3
    futility_p: float = 0.7  # stop for futility if the two-sided p exceeds this
    alpha: float = 0.05  # two-sided
    assumed_poi: float = 0.70
    area_frames: tuple[int, int] = (25_000, 100_000)
    budget: int = 100_000

    @classmethod
    def load(cls, path: Path | str) -> StratifiedDesign:
        """Reads ``design.yaml``; an unknown key is an error naming the allowed ones."""
        raw = yaml.safe_load(Path(path).read_text()) or {}
        allowed = {f.name for f in dataclasses.fields(cls)}
        if unknown := sorted(set(raw) - allowed):
            raise ValueError(f"{path}: unknown key(s) {unknown}; allowed: {sorted(allowed)}.")
        if isinstance(raw.get("seeds"), dict):  # {start: 200, stop: 206}
            raw["seeds"] = range(raw["seeds"]["start"], raw["seeds"]["stop"])
        for key in ("seeds", "area_frames", "algorithms", "environments"):
            if key in raw:
                raw[key] = tuple(raw[key])
        return cls(**raw)

    @property
    def arms(self) -> tuple[str, str]:
        return self.higher, self.lower

    @property
    def cells(self) -> list[Cell]:
        return [(a, e) for a in self.algorithms for e in self.environments]

    @property
    def n_jobs(self) -> int:
        return len(self.cells) * 2 * len(self.seeds)


def is_stratified(study_dir: Path | str) -> bool:
    """Whether ``study_dir``'s ``design.yaml`` describes a study across cells."""
    path = Path(study_dir) / DESIGN
    return path.is_file() and "algorithms" in (yaml.safe_load(path.read_text()) or {})


Runs = dict[tuple[str, str, str], dict[int, Run]]  # (algorithm, env, arm) -> seed -> run


def _by_cell(study_dir: Path, design: StratifiedDesign) -> tuple[Runs, int]:
    loaded, skipped = load_runs(study_dir)
    runs: Runs = {(*cell, arm): {} for cell in design.cells for arm in design.arms}
    for run in loaded:
        key = (run.info.get("algorithm"), run.info.get("env"), run.info.get("arm"))
        if key in runs and run.seed in design.seeds:
            runs[key][run.seed] = run
    return runs, len(skipped)


def _complete(runs: Runs, seeds: tuple[int, ...]) -> bool:
    return all(all(s in per_seed for s in seeds) for per_seed in runs.values())


def _area(run: Run, frames: tuple[int, int]) -> float:
    keep = (run.frames >= frames[0]) & (run.frames <= frames[1])
    got = run.frames[keep]
    if len(got) < 2 or got[0] != frames[0] or got[-1] != frames[1]:
        raise ValueError(f"{run.path}: eval frames do not cover {frames[0]:,}-{frames[1]:,}.")
    return ours.normalised_auc(got, run.returns[keep])


def _scores(runs: Runs, design: StratifiedDesign, seeds: tuple[int, ...], metric: str) -> list:
    """Per cell, (A's scores, B's scores) in seed order: ``area`` or ``return`` at the budget."""

    def score(run: Run) -> float:
        if metric == "area":
            return _area(run, design.area_frames)
        return float(np.interp(design.budget, run.frames, run.returns))

    return [tuple(np.array([score(runs[(*cell, arm)][s]) for s in seeds]) for arm in design.arms)
            for cell in design.cells]  # fmt: skip


def _fmt_p(p: float) -> str:
    return f"{p:.1e}" if p < 0.001 else f"{p:.3f}"


def _verdict(p: float, poi: float, design: StratifiedDesign) -> str:
    if p <= design.alpha:
        return "helps" if poi > 0.5 else "hurts"
    return "no difference detected"


def _difference(a: np.ndarray, b: np.ndarray) -> str:
    """Mean of ``a`` minus mean of ``b`` with its 95 % Welch interval."""
    ci = stats.ttest_ind(a, b, equal_var=False).confidence_interval(0.95)
    return f"{a.mean() - b.mean():+.0f} [{ci.low:+.0f}, {ci.high:+.0f}]"


def _cell_table(runs: Runs, design: StratifiedDesign, seeds: tuple[int, ...], reps: int,
                seed: int) -> str:  # fmt: skip
    rows = []
    areas, finals = (_scores(runs, design, seeds, m) for m in ("area", "return"))
    for (algorithm, env), (a, b), (fa, fb) in zip(design.cells, areas, finals, strict=True):
        poi, low, high = ours.probability_of_improvement_ci(a, b, reps=reps, rng=seed)
        rows.append([f"{algorithm.upper()}, {env}", f"{len(a)}, {len(b)}",
                     f"{poi:.2f} [{low:.2f}, {high:.2f}]", _difference(a, b),
                     f"{fa.mean():.0f} / {fb.mean():.0f}", _difference(fa, fb)])  # fmt: skip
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
            _area(r, design.area_frames) for r in members]  # fmt: skip
        for frames, values in at.items():
            source = f"ours, {algorithm.upper()} {design.lower}, {len(values)} seeds"
            spread = f"{np.mean(values):.0f} ± {np.std(values, ddof=1):.0f}"
            rows.append([env, source, frames, spread])
    rows.sort(key=lambda row: (row[0], row[2], row[1]))
    return markdown_table(["env", "source", "frames", "eval return, mean ± SD"], rows)


def _curves(runs: Runs, design: StratifiedDesign, seeds: tuple[int, ...], out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    summaries = []
    for algorithm, env in design.cells:
        for arm in design.arms:
            members = [runs[(algorithm, env, arm)][s] for s in seeds]
            label = f"{algorithm.upper()} · {arm}"
            summaries.append(summarise_group(Group((algorithm, env, arm), members, label), None,
                                             Settings(reps=200)))  # fmt: skip
    plot_learning_curves(summaries, out / "learning_curves.png")


def stratified_section(
    study_dir: Path | str, out: Path | str, *, reps: int = 10_000, seed: int = 0
) -> list[str]:
    """The section's lines at its runs' stage, in the ``cells-*`` words of out/../template.md."""
    study_dir, out = Path(study_dir), Path(out)
    design = StratifiedDesign.load(study_dir / DESIGN)
    snippets = read_template(out.parent / "template.md")
    runs, n_skipped = _by_cell(study_dir, design)
    runs_md = (study_dir / "RUNS.md").read_text() if (study_dir / "RUNS.md").is_file() else ""
    reruns = runs_md.partition("## Reruns")[2].split("\n## ")[0].strip() or "(none)"
    first = design.seeds[: design.futility_seeds]
    common = {**dataclasses.asdict(design), "study": study_dir.name,
              "algorithms": " and ".join(a.upper() for a in design.algorithms),
              "environments": ", ".join(design.environments), "n_cells": len(design.cells),
              "n_seeds": len(design.seeds), "first_seed": design.seeds[0],
              "last_seed": design.seeds[-1], "futility_last": first[-1],
              "area_start": f"{design.area_frames[0]:,}", "area_stop": f"{design.area_frames[1]:,}",
              "n_done": sum(map(len, runs.values())), "n_all": design.n_jobs,
              "unusable": f"; {n_skipped} run(s) unusable." if n_skipped else ".",
              "reruns": reruns}  # fmt: skip

    def say(*names: str, **values: object) -> list[str]:
        texts = (snippets[f"cells-{name}"].substitute(common, **values) for name in names)
        return [line for text in texts for line in text.split("\n")]

    if not _complete(runs, first):
        return say("header", "before-futility", "reruns")
    look = stratified_rank_test(_scores(runs, design, first, "area"))
    futile = look.p_two_sided > design.futility_p
    lines = say("header", "futility", p=_fmt_p(look.p_two_sided), method=look.method,
                stopped="**stopped for futility**." if futile else "not stopped.")  # fmt: skip
    if not futile and not _complete(runs, design.seeds):
        return lines + say("before-final", "reruns")
    tested = first if futile else design.seeds
    cells = _scores(runs, design, tested, "area")
    result = stratified_rank_test(cells)
    low, high = pooled_poi_ci(cells, reps=reps, rng=seed)
    verdict = _verdict(result.p_two_sided, result.poi, design)
    _curves(runs, design, tested, out)
    published = study_dir / PUBLISHED
    baselines = _baseline_table(runs, design, tested, published) if published.is_file() else ""
    return lines + say("verdict", "final", "reruns", baselines=baselines, verdict=verdict,
                       n=len(tested),
                       p=_fmt_p(result.p_two_sided), method=result.method,
                       poi=f"{result.poi:.2f}", poi_low=f"{low:.2f}", poi_high=f"{high:.2f}",
                       table=_cell_table(runs, design, tested, reps, seed))  # fmt: skip
