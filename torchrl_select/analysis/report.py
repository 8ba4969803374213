"""From a directory of runs to figures, a table and ``summary.md``.

:func:`analyse` is what the CLI calls: load and group the runs (:mod:`.runs`), summarise each group
(:func:`summarise_group`, statistics from :mod:`.stats`), draw (:mod:`.plots`) and write:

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

import csv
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

#: The cut the report uses to describe its Fig. 6 ("rewards smaller than 0.5 are filtered out").
REPORT_SMALL_REWARD = 0.5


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


# ---------------------------------------------------------------------------- formatting


def _ci(triple: tuple[float, float, float] | None, n: int, digits: int = 1) -> str:
    if triple is None:
        return "n/a"
    est, low, high = triple
    if n < 2:
        return f"{est:.{digits}f} (1 seed: no CI)"
    return f"{est:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]"


def _frames(frame: int | None) -> str:
    return "not reached" if frame is None else f"{frame:,}"


def _md_table(header: list[str], rows: list[list[str]]) -> str:
    def line(cells: list[str]) -> str:
        return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"

    return "\n".join([line(header), line(["---"] * len(header)), *map(line, rows)])


def _table_rows(summaries: list[GroupSummary], confidence: float) -> tuple[list[str], list]:
    pct = f"{confidence:.0%}"
    header = [
        "group",
        "seeds",
        "last frame",
        f"final return IQM [{pct} CI]",
        f"AUC / frames IQM [{pct} CI]",
        "threshold",
        "frames to threshold (IQM curve)",
        "seeds reaching it",
        f"P(improvement over uniform) [{pct} CI]",
    ]
    rows = []
    for s in summaries:
        if s.group.is_uniform:
            poi = "reference"
        elif s.poi is None:
            poi = "n/a (no matching uniform group)"
        else:
            poi = _ci(s.poi, min(s.n_seeds, len(s.reference.runs)), digits=2)
            if s.poi_frame != int(s.frames[-1]):
                poi += f" at {s.poi_frame:,} frames"
        has_threshold = s.threshold is not None
        rows.append(
            [
                s.group.label,
                str(s.n_seeds),
                f"{int(s.frames[-1]):,}",
                _ci(s.final, s.n_seeds),
                _ci(s.auc, s.n_seeds),
                f"{s.threshold:g}" if has_threshold else "none (pass --threshold)",
                _frames(s.frames_to_threshold) if has_threshold else "n/a",
                f"{s.seeds_reached}/{s.n_seeds}" if has_threshold else "n/a",
                poi,
            ]
        )
    return header, rows


def _write_table_csv(summaries: list[GroupSummary], path: Path) -> None:
    fields = [
        "group",
        "sampler",
        "n_seeds",
        "seeds",
        "last_frame",
        "final_iqm",
        "final_ci_low",
        "final_ci_high",
        "auc_iqm",
        "auc_ci_low",
        "auc_ci_high",
        "threshold",
        "frames_to_threshold",
        "seeds_reached",
        "reference",
        "poi",
        "poi_ci_low",
        "poi_ci_high",
        "poi_frame",
    ]
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(fields)
        for s in summaries:
            poi = s.poi or (None, None, None)
            writer.writerow(
                [
                    s.group.label,
                    s.group.sampler,
                    s.n_seeds,
                    " ".join(str(r.seed) for r in s.group.runs),
                    int(s.frames[-1]),
                    *s.final,
                    *s.auc,
                    s.threshold,
                    s.frames_to_threshold,
                    s.seeds_reached if s.threshold is not None else None,
                    s.reference.label if s.reference else None,
                    *poi,
                    s.poi_frame,
                ]
            )


def _write_curves_csv(summaries: list[GroupSummary], path: Path) -> None:
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["group", "frame", "iqm", "ci_low", "ci_high", "n_seeds"])
        for s in summaries:
            for frame, est, low, high in zip(s.frames, *s.curve, strict=True):
                writer.writerow([s.group.label, int(frame), est, low, high, s.n_seeds])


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


def _batch_table(series: list[tuple[int, plots.HistogramSeries]]) -> str:
    header = [
        "group",
        "batches",
        "transitions",
        "mean",
        "median",
        "10th pct",
        f"share below {REPORT_SMALL_REWARD} (report's cut)",
    ]
    rows = [
        [
            s.label,
            str(s.n_batches),
            str(s.values.size),
            f"{s.values.mean():.3f}",
            f"{np.median(s.values):.3f}",
            f"{np.percentile(s.values, 10):.3f}",
            f"{(s.values < REPORT_SMALL_REWARD).mean():.1%}",
        ]
        for _, s in series
    ]
    return _md_table(header, rows)


def _rel(path: Path, root: Path) -> str:
    try:
        return str(path.relative_to(root)) or "."
    except ValueError:
        return str(path)


def _summary_md(analysis: Analysis, table_md: str, batch_md: str | None, opts: dict) -> str:
    root, summaries, skipped = analysis.root, analysis.summaries, analysis.skipped
    n_runs = sum(s.n_seeds for s in summaries)
    pct = f"{opts['confidence']:.0%}"
    lines = [
        f"# Sweep analysis: `{root}`",
        "",
        f"{n_runs} usable runs in {len(summaries)} group(s); {len(skipped)} skipped "
        "(listed below, never averaged in).",
        "",
        "## Learning curves",
        "",
        "![learning curves](learning_curves.png)",
        "",
        f"Line: IQM of the eval return across seeds; band: {pct} stratified-bootstrap CI "
        f"(percentile, {opts['curve_reps']:,} replicates, whole curves resampled by seed). "
        "Numbers in `curves.csv`.",
        "",
        "## Table",
        "",
        table_md,
        "",
        f"Intervals: {pct} percentile stratified bootstrap, {opts['reps']:,} replicates "
        f"(rng seed {opts['seed']}). Also in `table.csv`.",
        "",
    ]
    fewest = min(s.n_seeds for s in summaries)
    if fewest < 5:
        lines += [
            f"Caution: a group has only {fewest} seed(s). A percentile bootstrap over so few "
            "seeds undercovers (with 2 seeds the interval is roughly the range of the two), and "
            "with 1 seed there is no interval at all; read these intervals as rough.",
            "",
        ]
    for s in summaries:
        seeds = [r.seed for r in s.group.runs]
        repeated = sorted({str(x) for x in seeds if seeds.count(x) > 1})
        if repeated:
            lines += [
                f"Warning: group **{s.group.label}** pools runs with the same seed "
                f"({', '.join(repeated)}); they count as separate seeds above.",
                "",
            ]
    if batch_md is not None:
        lines += [
            "## Batch |reward| (the report's Fig. 6)",
            "",
            "![batch reward histogram](batch_reward_hist.png)",
            "",
            "Every row of every seed's `batch_rewards.csv` (one sampled training batch per "
            "evaluation) pooled per group; densities over shared bins.",
            "",
            batch_md,
            "",
        ]
    lines += ["## Groups", ""]
    for s in summaries:
        key = ", ".join(f"{k}={v}" for k, v in s.group.key) or "(no keys)"
        lines.append(f"- **{s.group.label}** ({key}):")
        lines += [f"  - `{_rel(r.path, root)}` (seed {r.seed})" for r in s.group.runs]
    notes = [(r, n) for s in summaries for r in s.group.runs for n in r.notes]
    if notes:
        lines += ["", "Notes on used runs:", ""]
        lines += [f"- `{_rel(r.path, root)}`: {n}" for r, n in notes]
    lines += ["", "## Skipped runs", ""]
    lines += [f"- `{_rel(s.path, root)}`: {s.reason}" for s in skipped] or ["None."]
    lines += [
        "",
        "## Definitions",
        "",
        "- Curves of one group are put on one frame grid: the union of the seeds' eval frames, "
        "over the range all seeds cover, each seed linearly interpolated (no extrapolation).",
        "- Final return: each seed's return at the group's last grid frame. AUC: area under each "
        "seed's aligned curve divided by the frame span (mean return over training).",
        "- Frames to threshold: first grid frame where the IQM curve reaches the threshold. "
        f"Default thresholds by environment: {DEFAULT_THRESHOLDS} (`--threshold` overrides).",
        "- P(improvement): P(X > Y) + P(X = Y)/2 over all seed pairs of the group's (X) and the "
        "matching uniform group's (Y) returns at the earlier of their last grid frames.",
        "- Groups: config-group choices plus overrides, minus the seed and keys matching "
        f"{list(opts['ignored'])}.",
        "",
    ]
    return "\n".join(lines)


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
        details = "".join(f"\n  {_rel(s.path, root)}: {s.reason}" for s in skipped)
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
    _write_curves_csv(summaries, files.setdefault("curves_csv", out / "curves.csv"))
    header, rows = _table_rows(summaries, confidence)
    table_md = _md_table(header, rows)
    files["table_md"] = out / "table.md"
    files["table_md"].write_text(table_md + "\n")
    _write_table_csv(summaries, files.setdefault("table_csv", out / "table.csv"))
    series = _batch_series(summaries)
    batch_md = None
    if series:
        files["batch_reward_hist"] = plots.plot_batch_reward_histogram(
            [s for _, s in series],
            out / "batch_reward_hist.png",
            colours=[i for i, _ in series],
        )
        batch_md = _batch_table(series)
    opts = dict(confidence=confidence, reps=reps, curve_reps=curve_reps, seed=seed, ignored=ignored)
    files["summary"] = out / "summary.md"
    files["summary"].write_text(_summary_md(analysis, table_md, batch_md, opts))
    return analysis
