"""A study across cells (algorithm × environment) whose ``design.yaml`` names ``algorithms``
(``docs/runs/sota_study``). Its test sums the cells' Mann-Whitney U (pairs A wins, ties half):
P(A > B) = ΣU / Σ n·m (van Elteren's test with those weights), seeds relabelled within cells.
:func:`stratified_section` shows no more than the stage its runs reached.

Examples:
    >>> cells = [(np.array([3.0, 4.0, 5.0]), np.array([0.0, 1.0, 2.0]))] * 2
    >>> result = stratified_rank_test(cells)
    >>> result.poi, round(result.p_two_sided, 4), result.method
    (1.0, 0.005, 'exact')
"""

import dataclasses
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from scipy import stats

from .confirm import StudyDesign, area, compare, effect, format_p, plot_groups, sayer, study_runs
from .report import markdown_table
from .runs import Group, Run
from .stats import null_distribution

PUBLISHED = "published_baselines.csv"  # env,source,frames,mean,std,seeds
Cell = tuple[np.ndarray, np.ndarray]  # (arm A's scores, arm B's scores), one per seed
Runs = dict[tuple[str, str, str], dict[int, Run]]  # (algorithm, env, arm) -> seed -> run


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
    cells: Sequence[Cell], *, permutations: int = 100_000, rng: np.random.Generator | int | None = 0
) -> StratifiedResult:
    """Tests P(A > B) = 0.5 on ``cells`` (per cell, A's and B's scores), compared within cells:
    exact without ties, else Monte Carlo over ``permutations`` relabellings drawn from ``rng``."""
    cells = _check(cells)
    ranks = [stats.rankdata(np.concatenate(c)) for c in cells]
    shift = [len(a) * (len(a) + 1) / 2 for a, _ in cells]  # a rank sum minus this is U
    u = sum(float(r[: len(a)].sum() - c) for r, (a, _), c in zip(ranks, cells, shift, strict=True))
    pairs = sum(len(a) * len(b) for a, b in cells)
    if not any(len(np.unique(r)) < len(r) for r in ranks):  # no ties: ΣU's exact law
        law = null_distribution([(len(a), len(b)) for a, b in cells])
        values, method = np.arange(law.size), "exact"
        p = lambda hits: law[hits].sum()  # noqa: E731
    else:  # ΣU of random relabellings within cells, midranks kept
        values, rng = np.zeros(permutations), np.random.default_rng(rng)
        for r, (a, _), c in zip(ranks, cells, shift, strict=True):
            order = rng.random((permutations, len(r))).argsort(axis=1)[:, : len(a)]
            values += r[order].sum(axis=1) - c
        p = lambda hits: (1 + hits.sum()) / (1 + permutations)  # noqa: E731
        method = f"Monte Carlo, {permutations:,} relabellings"
    greater, less = p(values >= u - 1e-9), p(values <= u + 1e-9)
    two = p(np.abs(values - pairs / 2) >= abs(u - pairs / 2) - 1e-9)
    return StratifiedResult(u, pairs, u / pairs, float(min(1.0, two)), float(min(1.0, greater)),
                            float(min(1.0, less)), method)  # fmt: skip


def pooled_poi_ci(
    cells: Sequence[Cell], *, reps: int = 10_000, confidence: float = 0.95,
    rng: np.random.Generator | int | None = 0,
) -> tuple[float, float]:  # fmt: skip
    """Percentile interval of the pooled P(A > B), resampling seeds within each cell and arm."""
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
    def cells(self) -> list[tuple[str, str]]:
        return [(a, e) for a in self.algorithms for e in self.environments]

    @property
    def keys(self) -> list[tuple[str, str, str]]:
        return [(*cell, arm) for cell in self.cells for arm in self.arms]

    def key_of(self, run: Run) -> tuple:
        return run.info.get("algorithm"), run.info.get("env"), run.info.get("arm")


def _scores(runs: Runs, design: StratifiedDesign, seeds: tuple[int, ...], metric: str) -> list:
    """Per cell, (A's scores, B's scores) in seed order: ``area`` or ``return`` at the budget."""
    score = lambda r: (area(r, design.area_frames) if metric == "area"  # noqa: E731
                       else float(np.interp(design.budget, r.frames, r.returns)))  # fmt: skip
    return [tuple(np.array([score(runs[(*cell, arm)][s]) for s in seeds]) for arm in design.arms)
            for cell in design.cells]  # fmt: skip


def stratified_section(
    study_dir: Path, out: Path, *, reps: int = 10_000, seed: int = 0, loaded: tuple | None = None
) -> list[str]:
    """The section's lines at its runs' stage, in the ``cells-*`` words of out/../template.md."""
    design, runs, n_skipped = study_runs(study_dir, StratifiedDesign, loaded)
    first = design.seeds[: design.futility_seeds]
    say = sayer(study_dir, out, "cells", design, runs, n_skipped, futility_last=first[-1],
                algorithms=" and ".join(a.upper() for a in design.algorithms),
                environments=", ".join(design.environments), n_cells=len(design.cells))  # fmt: skip
    complete = lambda seeds: all(s in per_seed for per_seed in runs.values() for s in seeds)  # noqa: E731
    if not complete(first):
        return say("header", "before-futility", "reruns")
    look = stratified_rank_test(_scores(runs, design, first, "area"))
    futile = look.p_two_sided > design.futility_p
    lines = say("header", "futility", p=format_p(look.p_two_sided, 0.001), method=look.method,
                stopped="**stopped for futility**." if futile else "not stopped.")  # fmt: skip
    if not futile and not complete(design.seeds):
        return lines + say("before-final", "reruns")
    tested = first if futile else design.seeds
    cells, finals = (_scores(runs, design, tested, m) for m in ("area", "return"))
    result = stratified_rank_test(cells)
    low, high = pooled_poi_ci(cells, reps=reps, rng=seed)
    helps = "helps" if result.poi > 0.5 else "hurts"
    verdict = helps if result.p_two_sided <= design.alpha else "no difference detected"
    plot_groups([Group(key, [runs[key][s] for s in tested], f"{key[0].upper()} · {key[2]}")
                 for key in design.keys], None, out)  # fmt: skip
    rows = [[f"{algorithm.upper()}, {env}", f"{len(a)}, {len(b)}",
             *effect(compare(a, b, reps=reps, seed=seed)), f"{fa.mean():.0f} / {fb.mean():.0f}",
             effect(compare(fa, fb, reps=reps, seed=seed))[1]]
            for (algorithm, env), (a, b), (fa, fb) in zip(design.cells, cells, finals, strict=True)
            ]  # fmt: skip
    table = markdown_table(["cell", "seeds (A, B)", "P(A > B) on area [95% CI]",
                            "mean difference in area [95% CI, Welch]",
                            f"mean return at {design.budget:,}: {design.higher} / {design.lower}",
                            "difference in return [95% CI, Welch]"], rows)  # fmt: skip
    baselines = ""
    if (published := study_dir / PUBLISHED).is_file():  # our uniform arms beside published curves
        csv = (line.split(",") for line in published.read_text().splitlines()[1:])
        rows = [[env, f"{source}, {n} seeds", frames, f"{float(mean):.0f} ± {float(sd):.0f}"]
                for env, source, frames, mean, sd, n in csv]  # fmt: skip
        for algorithm, env in design.cells:
            members = [runs[(algorithm, env, design.lower)][s] for s in tested]
            at = {f"{f}": [float(np.interp(f, r.frames, r.returns)) for r in members]
                  for f in (50_000, design.budget)}  # fmt: skip
            at[f"area {design.area_frames[0]}-{design.area_frames[1]}"] = [
                area(r, design.area_frames) for r in members]  # fmt: skip
            rows += [[env, f"ours, {algorithm.upper()} {design.lower}, {len(v)} seeds", frames,
                      f"{np.mean(v):.0f} ± {np.std(v, ddof=1):.0f}"]
                     for frames, v in at.items()]  # fmt: skip
        rows.sort(key=lambda row: (row[0], row[2], row[1]))
        baselines = markdown_table(["env", "source", "frames", "eval return, mean ± SD"], rows)
    return lines + say("verdict", "final", "reruns", baselines=baselines, verdict=verdict,
                       n=len(tested), p=format_p(result.p_two_sided, 0.001), method=result.method,
                       poi=f"{result.poi:.2f}", poi_low=f"{low:.2f}", poi_high=f"{high:.2f}",
                       table=table)  # fmt: skip
