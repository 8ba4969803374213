"""The data of an analysis: runs, groups of runs, and what is computed from them."""

from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .stats import RankTest

Interval = tuple[float, float, float]  # (estimate, low, high)


@dataclass(frozen=True)
class Settings:
    """Bootstrap replicates (tables, curve bands), interval size, and the generators' seed."""

    reps: int = 10_000
    curve_reps: int = 2_000
    confidence: float = 0.95
    seed: int = 0


@dataclass
class Run:
    """One usable run: its record (``run.json``), its eval curve, its batch |reward|."""

    path: Path
    record: dict[str, Any]
    finished: dict[str, Any]
    frames: np.ndarray  # eval frames, increasing
    returns: np.ndarray
    batch_rewards: np.ndarray | None = None  # (n_batches, batch_size)
    notes: list[str] = field(default_factory=list)

    @property
    def info(self) -> dict[str, Any]:  # algorithm, env, arm, sampler, seed, total_frames, ...
        return self.record["run"]

    @property
    def seed(self) -> int | None:
        return self.info.get("seed")

    @property
    def key(self) -> tuple[str, str, str]:  # the runs of one key are seeds of one configuration
        return str(self.info["algorithm"]), str(self.info["env"]), str(self.info["arm"])


@dataclass
class SkippedRun:
    path: Path
    reason: str  # why it was not used, naming the file
    kind: str = "unreadable"  # what the skip count groups it under: "unfinished", ...


def count_skipped(skipped: list[SkippedRun]) -> str:
    """How many runs were skipped, and why.

    Examples:
        >>> count_skipped([SkippedRun(Path("a"), "no finished.json", "unfinished")] * 2)
        '2 skipped (2 unfinished)'
    """
    kinds = ", ".join(f"{n} {k}" for k, n in Counter(s.kind for s in skipped).items())
    return f"{len(skipped)} skipped" + (f" ({kinds})" if kinds else "")


@dataclass
class Group:
    """The seeds of one ``(algorithm, env, arm)``, labelled in words: ``DDPG · top-k T=2``."""

    key: tuple[str, str, str]
    runs: list[Run]
    label: str

    @property
    def is_uniform(self) -> bool:
        return self.key[2] == "uniform"


@dataclass(frozen=True)
class Comparison:
    """Arm A against arm B on one per-seed score (:func:`~.sweep.compare`)."""

    metric: str  # "final", "auc" or "batch_median"
    n: tuple[int, int]
    frames: tuple[int, int] | None  # the frames compared, for curve scores
    poi: Interval | None  # P(A > B) + P(A = B) / 2 and its bootstrap interval
    test: RankTest | None  # the rank test of P(A > B) = 0.5, with 2 or more seeds a side
    same_seed_wins: tuple[int, int] | None  # (seeds where A beat B, seeds both ran once)


@dataclass(eq=False)
class GroupSummary:
    """The numbers of one group (:func:`~.sweep.summarise_group`)."""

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
    """What :func:`~.sweep.analyse` computed from the runs below ``root``, and how."""

    root: Path
    summaries: list[GroupSummary]
    skipped: list[SkippedRun]
    settings: Settings
