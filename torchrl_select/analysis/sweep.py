"""From runs to numbers (no files). Per-seed scores: *final*, the return at the last frame
compared; *auc*, the mean return over them; *batch_median*, the median batch |reward|."""

import hashlib
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import stats
from .runs import Group, SkippedRun, default_threshold, group_runs, load_runs

Interval = tuple[float, float, float]  # (estimate, low, high)


class NoUsableRunsError(RuntimeError):
    """Raised when a directory holds no usable run."""


@dataclass(frozen=True)
class Settings:
    """Bootstrap replicates (tables, curve bands), interval size, and the generators' seed."""

    reps: int = 10_000
    curve_reps: int = 2_000
    confidence: float = 0.95
    seed: int = 0


@dataclass(frozen=True)
class Comparison:
    """Arm A against arm B on one per-seed score: :func:`compare`, or :func:`.confirm.compare`."""

    metric: str  # "final", "auc" or "batch_median" ("" in a pre-registered study)
    n: tuple[int, int]
    frames: tuple[int, int] | None  # the frames compared, for curve scores
    poi: Interval | None  # P(A > B) + P(A = B) / 2 and its bootstrap interval
    test: stats.RankTest | None  # the rank test of P(A > B) = 0.5, with 2 or more seeds a side
    same_seed_wins: tuple[int, int] | None = None  # (seeds where A beat B, seeds both ran once)
    welch: tuple[float, float, float, float] | None = None  # mean A - B, 95% CI, one-sided p


@dataclass(eq=False)
class GroupSummary:
    """The numbers of one group (:func:`summarise_group`)."""

    group: Group
    frames: np.ndarray
    matrix: np.ndarray  # (n_seeds, len(frames)) eval returns on the group's frame grid
    curve: tuple[np.ndarray, np.ndarray, np.ndarray]  # the IQM and its band at ``frames``
    final: Interval
    auc: Interval
    threshold: float | None
    frames_to_threshold: int | None  # where the IQM curve first reaches the threshold
    seeds_reached: int  # how many seeds' own curves reach it
    reference: "GroupSummary | None" = None  # the uniform group of its algorithm and env
    improvement: Comparison | None = None  # its final return against the reference's

    @property
    def n_seeds(self) -> int:
        return self.matrix.shape[0]


@dataclass
class Analysis:
    """What :func:`analyse` computed from the runs below ``root``, and how."""

    root: Path
    summaries: list[GroupSummary]
    skipped: list[SkippedRun]
    settings: Settings


def named_rng(seed: int, *names: str) -> np.random.Generator:
    """A generator of its own for what ``names`` measure: no interval depends on another's."""
    digest = hashlib.sha256("\x1f".join(names).encode()).digest()
    return np.random.default_rng([seed, int.from_bytes(digest[:8], "little")])


def summarise_group(group: Group, threshold: float | None, settings: Settings) -> GroupSummary:
    """A group's curves on one grid: IQM band, final return, AUC, frames to ``threshold``."""
    frames, matrix = stats.align_curves([(r.frames, r.returns) for r in group.runs])

    def ci(scores: np.ndarray, name: str, reps: int) -> tuple:
        rng = named_rng(settings.seed, *group.key, name)
        return stats.bootstrap_ci(scores, reps=reps, confidence=settings.confidence, rng=rng)

    curve = ci(matrix, "curve", settings.curve_reps)
    aucs = np.array([stats.normalised_auc(frames, row) for row in matrix])
    final, auc = ci(matrix[:, -1], "final", settings.reps), ci(aucs, "auc", settings.reps)
    reached, hits = None, 0
    if threshold is not None:
        reached = stats.frames_to_threshold(frames, curve[0], threshold)
        hits = sum(stats.frames_to_threshold(frames, r, threshold) is not None for r in matrix)
    return GroupSummary(group, frames, matrix, curve, final, auc, threshold, reached, hits)


def compare(a: GroupSummary, b: GroupSummary, metric: str, settings: Settings) -> Comparison:
    """Arm A against arm B on per-seed ``metric`` scores (curves over the frames both cover),
    with a generator seeded from the names compared: the same numbers wherever they are shown."""

    def per_seed(s: GroupSummary) -> list[tuple]:  # (seed, score) of each run with the score
        if metric == "batch_median":
            runs = [r for r in s.group.runs if r.batch_rewards is not None]
            finite = [(r.seed, r.batch_rewards[np.isfinite(r.batch_rewards)]) for r in runs]
            return [(seed, float(np.median(np.abs(values)))) for seed, values in finite]
        rows = [np.interp(grid, s.frames, row) for row in s.matrix]
        scores = [row[-1] if metric == "final" else stats.normalised_auc(grid, row) for row in rows]
        return [(r.seed, float(v)) for r, v in zip(s.group.runs, scores, strict=True)]

    grid = frames = None
    if metric != "batch_median":
        lo, hi = max(a.frames[0], b.frames[0]), min(a.frames[-1], b.frames[-1])
        grid = np.union1d(a.frames, b.frames)
        if not (grid := grid[(grid >= lo) & (grid <= hi)]).size:
            return Comparison(metric, (0, 0), None, None, None, None)
        frames = (int(grid[0]), int(grid[-1]))
    by_seed = per_seed(a), per_seed(b)
    x, y = (np.array([v for _, v in scores]) for scores in by_seed)
    rng = named_rng(settings.seed, *a.group.key, *b.group.key, metric)
    poi = test = None
    if x.size and y.size:
        ci = {"reps": settings.reps, "confidence": settings.confidence, "rng": rng}
        poi = stats.probability_of_improvement_ci(x, y, **ci)
    if min(x.size, y.size) >= 2:
        test = stats.probability_of_improvement_test(x, y, rng=rng)
    # same seed: the same starting weights; seeds run once in each arm, where A beat B
    once = [{k: v for k, v in scores if k is not None and n[k] == 1}
            for scores, n in ((s, Counter(k for k, _ in s)) for s in by_seed)]  # fmt: skip
    shared = [k for k in once[0] if k in once[1]]
    wins = sum(once[0][k] > once[1][k] for k in shared), len(shared)
    return Comparison(metric, (x.size, y.size), frames, poi, test, wins)


def analyse(
    root: Path | str, *, threshold: float | None = None, reps: int = 10_000,
    curve_reps: int = 2_000, confidence: float = 0.95, seed: int = 0,
) -> Analysis:  # fmt: skip
    """Loads, groups and summarises every run below ``root`` (a sweep, or any tree of runs) and
    compares each arm with uniform; ``threshold`` defaults to each environment's own."""
    root, settings = Path(root), Settings(reps, curve_reps, confidence, seed)
    if not 0.0 < confidence < 1.0 or min(reps, curve_reps) < 1:
        raise ValueError(f"confidence must lie in (0, 1) and replicates be >= 1: {settings}.")
    if not root.is_dir():
        raise FileNotFoundError(f"{root} is not a directory.")
    runs, skipped = load_runs(root)
    if not runs:
        found = f"{len(skipped)} run directories, none usable" if skipped else "no run directories"
        details = "".join(f"\n  {s.path}: {s.reason}" for s in skipped)
        raise NoUsableRunsError(f"{root}: {found} (a run holds run.json or .hydra/).{details}")
    summaries = []
    for group in group_runs(runs):
        level = default_threshold(group.key[1]) if threshold is None else threshold
        try:
            summaries.append(summarise_group(group, level, settings))
        except ValueError as err:  # e.g. seeds whose eval frames do not overlap
            why, kind = f"group {group.label}: {err}", "no common frames"
            skipped += [SkippedRun(why, kind, r.path) for r in group.runs]
    if not summaries:
        raise NoUsableRunsError(f"{root}: no group could be summarised: {skipped[-1].reason}")
    uniform = {s.group.key[:2]: s for s in summaries if s.group.is_uniform}
    for s in summaries:
        if not s.group.is_uniform and (ref := uniform.get(s.group.key[:2])) is not None:
            s.reference, s.improvement = ref, compare(s, ref, "final", settings)
    return Analysis(root, summaries, skipped, settings)
