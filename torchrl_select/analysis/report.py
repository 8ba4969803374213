"""From a directory of runs to figures, a table and ``summary.md``.

:func:`analyse` is what the CLI calls: load and group the runs (:mod:`.runs`), summarise each group
(:func:`summarise_group`, statistics from :mod:`.stats`), draw (:mod:`.plots`) and write
(formatting in :mod:`.tables`):

- ``learning_curves.png`` and ``curves.csv`` (the IQM and band behind the figure);
- ``table.md`` and ``table.csv``;
- ``batch_reward_hist.png`` (when some run has ``batch_rewards.csv``);
- ``summary.md``, embedding the above and listing the skipped runs with their reasons.

Definitions used by the table (also written into ``summary.md``):

- each group's curves are aligned on one frame grid (:func:`.stats.align_curves`: union of the
  eval frames over the range all its seeds cover, linear interpolation, no extrapolation);
- *final return*: each seed's return at the last grid frame; IQM across seeds with a CI;
- *AUC*: each seed's area under the aligned curve divided by the grid's frame span (a mean return
  over training); IQM with a CI;
- *frames to threshold*: first grid frame at which the group's IQM curve reaches the threshold, or
  "not reached"; beside it how many seeds' own curves reach it;
- *P(improvement)*: ``P(X > Y)`` of the final returns of this group's seeds X over those of the
  uniform group Y that differs from it only in sampler keys (:func:`.runs.uniform_reference`),
  both taken at the earlier of the two groups' last grid frames.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import plots, stats
from .runs import (
    DEFAULT_IGNORED_KEYS,
    Group,
    Run,
    SkippedRun,
    group_runs,
    load_runs,
    uniform_reference,
)
from .tables import (
    batch_table,
    markdown_table,
    relative,
    summary_markdown,
    table_rows,
    write_curves_csv,
    write_table_csv,
)

__all__ = [
    "DEFAULT_THRESHOLDS",
    "Analysis",
    "GroupSummary",
    "NoUsableRunsError",
    "analyse",
    "default_threshold",
    "summarise_group",
]

#: Default return thresholds by environment (matched in the ``env`` choice or config, lower case,
#: letters and digits only). HalfCheetah: Gymnasium's registered ``reward_threshold`` for
#: HalfCheetah-v5. Pendulum: Gymnasium registers none; -200 is the level usually called solved.
DEFAULT_THRESHOLDS: dict[str, float] = {"halfcheetah": 4800.0, "pendulum": -200.0}


class NoUsableRunsError(RuntimeError):
    """Raised when a directory holds no usable run."""


@dataclass
class GroupSummary:
    """The numbers of one group; intervals are ``(estimate, low, high)``."""

    group: Group
    frames: np.ndarray
    matrix: np.ndarray  # (n_seeds, len(frames)) aligned eval returns
    curve: tuple[np.ndarray, np.ndarray, np.ndarray]
    final: tuple[float, float, float]
    auc: tuple[float, float, float]
    threshold: float | None
    frames_to_threshold: int | None
    seeds_reached: int
    reference: Group | None = None
    poi: tuple[float, float, float] | None = None
    poi_frame: int | None = None

    @property
    def n_seeds(self) -> int:
        """Number of pooled runs."""
        return self.matrix.shape[0]


@dataclass
class Analysis:
    """Everything :func:`analyse` computed and where it wrote it."""

    root: Path
    out: Path
    summaries: list[GroupSummary]
    skipped: list[SkippedRun]
    files: dict[str, Path] = field(default_factory=dict)


def _normalise(text: str) -> str:
    return re.sub(r"[^a-z0-9]", "", text.lower())


def _strings(node: object) -> list[str]:
    if isinstance(node, dict):
        return [s for v in node.values() for s in _strings(v)]
    if isinstance(node, list):
        return [s for v in node for s in _strings(v)]
    return [node] if isinstance(node, str) else []


def default_threshold(run: Run) -> float | None:
    """The :data:`DEFAULT_THRESHOLDS` entry matching a run's environment, if any.

    The ``env`` group choice is looked at first, then every string of the config's ``env`` node.

    Args:
        run: a loaded run.

    Returns:
        The threshold, or ``None`` for an environment without a default.
    """
    candidates = [run.choices.get("env", "")] + _strings(run.config.get("env", {}))
    for text in map(_normalise, filter(None, candidates)):
        for name, value in DEFAULT_THRESHOLDS.items():
            if name in text:
                return value
    return None


def _final_at(runs: list[Run], frame: int) -> np.ndarray:
    return np.array([np.interp(frame, r.frames, r.returns) for r in runs])


def summarise_group(
    group: Group,
    threshold: float | None,
    *,
    reps: int = 10_000,
    curve_reps: int = 2_000,
    confidence: float = 0.95,
    rng: np.random.Generator | int | None = None,
) -> GroupSummary:
    """Align a group's curves and compute its curve band, final return, AUC and threshold frames.

    Args:
        group: the runs of one configuration.
        threshold: the return to reach, or ``None`` to skip that column.
        reps: bootstrap replicates for the table's intervals. Defaults to ``10_000``.
        curve_reps: bootstrap replicates for the curve band. Defaults to ``2_000``.
        confidence: interval size. Defaults to ``0.95``.
        rng: a numpy ``Generator`` or a seed. Defaults to ``None``.

    Returns:
        The summary (``poi`` is filled in by :func:`analyse`, which knows the other groups).
    """
    rng = np.random.default_rng(rng)
    frames, matrix = stats.align_curves([(r.frames, r.returns) for r in group.runs])
    curve = stats.stratified_bootstrap_ci(
        matrix[:, None, :], reps=curve_reps, confidence=confidence, rng=rng
    )
    final = stats.stratified_bootstrap_ci(matrix[:, -1], reps=reps, confidence=confidence, rng=rng)
    aucs = np.array([stats.normalised_auc(frames, row) for row in matrix])
    auc = stats.stratified_bootstrap_ci(aucs, reps=reps, confidence=confidence, rng=rng)
    reached, seeds_reached = None, 0
    if threshold is not None:
        reached = stats.frames_to_threshold(frames, curve[0], threshold)
        seeds_reached = sum(
            stats.frames_to_threshold(frames, row, threshold) is not None for row in matrix
        )
    return GroupSummary(group, frames, matrix, curve, final, auc, threshold, reached, seeds_reached)


def _add_improvement(
    summary: GroupSummary,
    reference: GroupSummary,
    *,
    reps: int,
    confidence: float,
    rng: np.random.Generator,
) -> None:
    frame = int(min(summary.frames[-1], reference.frames[-1]))
    if frame < max(summary.frames[0], reference.frames[0]):
        return  # the two groups share no frame: nothing to compare without extrapolating
    x, y = _final_at(summary.group.runs, frame), _final_at(reference.group.runs, frame)
    summary.reference, summary.poi_frame = reference.group, frame
    summary.poi = stats.probability_of_improvement_ci(
        x, y, reps=reps, confidence=confidence, rng=rng
    )


def _batch_series(summaries: list[GroupSummary]) -> list[tuple[int, plots.HistogramSeries]]:
    out = []
    for index, s in enumerate(summaries):
        batches = [r.batch_rewards.values for r in s.group.runs if r.batch_rewards is not None]
        if not batches:
            continue
        values = np.concatenate([b.reshape(-1) for b in batches])
        values = values[np.isfinite(values)]
        if values.size:
            n_batches = sum(b.shape[0] for b in batches)
            out.append((index, plots.HistogramSeries(s.group.label, np.abs(values), n_batches)))
    return out


def analyse(
    root: Path | str,
    out: Path | str | None = None,
    *,
    threshold: float | None = None,
    reps: int = 10_000,
    curve_reps: int = 2_000,
    confidence: float = 0.95,
    seed: int = 0,
    ignored: tuple[str, ...] = DEFAULT_IGNORED_KEYS,
) -> Analysis:
    """Analyse every run below ``root`` and write figures, tables and ``summary.md`` to ``out``.

    Args:
        root: a Hydra multirun directory or any tree of run directories.
        out: output directory. Defaults to ``<root>/analysis``.
        threshold: the return level for "frames to threshold". Defaults to ``None``: the
            :data:`DEFAULT_THRESHOLDS` entry of each group's environment.
        reps: bootstrap replicates for the table. Defaults to ``10_000``.
        curve_reps: bootstrap replicates for the curve bands. Defaults to ``2_000``.
        confidence: interval size. Defaults to ``0.95``.
        seed: seed of the bootstrap's random generator. Defaults to ``0``.
        ignored: ``fnmatch`` patterns of keys that do not define a group. Defaults to
            :data:`DEFAULT_IGNORED_KEYS`.

    Returns:
        The analysis.

    Raises:
        FileNotFoundError: if ``root`` is not a directory.
        NoUsableRunsError: if no run below ``root`` is usable.
    """
    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"{root} is not a directory.")
    out = root / "analysis" if out is None else Path(out)
    runs, skipped = load_runs(root)
    if not runs:
        found = f"{len(skipped)} run directories, none usable" if skipped else "no run directories"
        details = "".join(f"\n  {relative(s.path, root)}: {s.reason}" for s in skipped)
        raise NoUsableRunsError(f"{root}: {found} (a run directory holds .hydra/).{details}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence}.")
    for name, value in (("reps", reps), ("curve_reps", curve_reps)):
        if value < 1:
            raise ValueError(f"{name} must be >= 1, got {value}.")
    rng = np.random.default_rng(seed)
    groups, summaries = [], []
    for g in group_runs(runs, ignored):
        thr = threshold if threshold is not None else default_threshold(g.runs[0])
        try:
            summary = summarise_group(
                g, thr, reps=reps, curve_reps=curve_reps, confidence=confidence, rng=rng
            )
        except ValueError as err:  # e.g. seeds whose eval frames do not overlap
            skipped += [SkippedRun(r.path, f"group {g.label}: {err}") for r in g.runs]
            continue
        groups.append(g)
        summaries.append(summary)
    if not summaries:
        raise NoUsableRunsError(f"{root}: no group could be summarised: {skipped[-1].reason}")
    by_group = {id(s.group): s for s in summaries}
    for s in summaries:
        ref = None if s.group.is_uniform else uniform_reference(s.group, groups)
        if ref is not None:
            _add_improvement(s, by_group[id(ref)], reps=reps, confidence=confidence, rng=rng)

    out.mkdir(parents=True, exist_ok=True)
    analysis = Analysis(root, out, summaries, skipped)
    envs = {dict(s.group.key).get("env", "") for s in summaries}

    def panel(s: GroupSummary) -> str:
        return f"env={dict(s.group.key).get('env', '')}" if len(envs) > 1 else ""

    bands = [
        plots.CurveBand(s.group.label, s.frames, *s.curve, n_seeds=s.n_seeds, panel=panel(s))
        for s in summaries
    ]
    thresholds = {panel(s): s.threshold for s in summaries if s.threshold is not None}
    files = analysis.files
    files["learning_curves"] = plots.plot_learning_curves(
        bands, out / "learning_curves.png", thresholds=thresholds, confidence=confidence
    )
    write_curves_csv(summaries, files.setdefault("curves_csv", out / "curves.csv"))
    header, rows = table_rows(summaries, confidence)
    table_md = markdown_table(header, rows)
    files["table_md"] = out / "table.md"
    files["table_md"].write_text(table_md + "\n")
    write_table_csv(summaries, files.setdefault("table_csv", out / "table.csv"))
    series = _batch_series(summaries)
    batch_md = None
    if series:
        files["batch_reward_hist"] = plots.plot_batch_reward_histogram(
            [s for _, s in series],
            out / "batch_reward_hist.png",
            colours=[i for i, _ in series],
        )
        batch_md = batch_table(series)
    opts = dict(
        thresholds=DEFAULT_THRESHOLDS,
        confidence=confidence,
        reps=reps,
        curve_reps=curve_reps,
        seed=seed,
        ignored=ignored,
    )
    files["summary"] = out / "summary.md"
    files["summary"].write_text(summary_markdown(analysis, table_md, batch_md, opts))
    return analysis
