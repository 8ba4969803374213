"""Writing an analysis down: the table (markdown, CSV), ``curves.csv`` and ``summary.md``.

Pure formatting of what :mod:`.report` computed; nothing here computes a statistic.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .plots import HistogramSeries

if TYPE_CHECKING:
    from .report import Analysis, GroupSummary

__all__ = [
    "batch_table",
    "markdown_table",
    "relative",
    "summary_markdown",
    "table_rows",
    "write_curves_csv",
    "write_table_csv",
]

#: The cut the report uses to describe its Fig. 6 ("rewards smaller than 0.5 are filtered out").
REPORT_SMALL_REWARD = 0.5


def format_ci(triple: tuple[float, float, float] | None, n: int, digits: int = 1) -> str:
    """``est [low, high]``; ``n/a`` for ``None``; no interval with fewer than 2 seeds.

    Examples:
        >>> format_ci((1.0, 0.5, 1.5), n=5), format_ci((1.0, 1.0, 1.0), n=1), format_ci(None, 3)
        ('1.0 [0.5, 1.5]', '1.0 (1 seed: no CI)', 'n/a')
    """
    if triple is None:
        return "n/a"
    est, low, high = triple
    if n < 2:
        return f"{est:.{digits}f} (1 seed: no CI)"
    return f"{est:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]"


def format_frames(frame: int | None) -> str:
    """``12,000``, or ``not reached`` for ``None``."""
    return "not reached" if frame is None else f"{frame:,}"


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    """A GitHub-markdown table; ``|`` inside cells is escaped.

    Examples:
        >>> print(markdown_table(["a", "b"], [["1", "x|y"]]))
        | a | b |
        | --- | --- |
        | 1 | x\\|y |
    """

    def line(cells: list[str]) -> str:
        return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"

    return "\n".join([line(header), line(["---"] * len(header)), *map(line, rows)])


def table_rows(summaries: list[GroupSummary], confidence: float) -> tuple[list[str], list]:
    """Header and formatted rows of the results table, one row per group."""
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
            poi = format_ci(s.poi, min(s.n_seeds, len(s.reference.runs)), digits=2)
            if s.poi_frame != int(s.frames[-1]):
                poi += f" at {s.poi_frame:,} frames"
        has_threshold = s.threshold is not None
        rows.append(
            [
                s.group.label,
                str(s.n_seeds),
                f"{int(s.frames[-1]):,}",
                format_ci(s.final, s.n_seeds),
                format_ci(s.auc, s.n_seeds),
                f"{s.threshold:g}" if has_threshold else "none (pass --threshold)",
                format_frames(s.frames_to_threshold) if has_threshold else "n/a",
                f"{s.seeds_reached}/{s.n_seeds}" if has_threshold else "n/a",
                poi,
            ]
        )
    return header, rows


def write_table_csv(summaries: list[GroupSummary], path: Path) -> None:
    """The results table as CSV, unrounded; empty cells where a value does not exist."""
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


def write_curves_csv(summaries: list[GroupSummary], path: Path) -> None:
    """The numbers behind the learning-curve figure: group, frame, IQM, CI, seeds."""
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["group", "frame", "iqm", "ci_low", "ci_high", "n_seeds"])
        for s in summaries:
            for frame, est, low, high in zip(s.frames, *s.curve, strict=True):
                writer.writerow([s.group.label, int(frame), est, low, high, s.n_seeds])


def batch_table(series: list[tuple[int, HistogramSeries]]) -> str:
    """Markdown summary of each group's pooled batch |reward| (the histogram's numbers)."""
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
    return markdown_table(header, rows)


def relative(path: Path, root: Path) -> str:
    """``path`` relative to ``root`` when below it, else as is."""
    try:
        return str(path.relative_to(root)) or "."
    except ValueError:
        return str(path)


def summary_markdown(analysis: Analysis, table_md: str, batch_md: str | None, opts: dict) -> str:
    """The text of ``summary.md``: figures, table, groups, skipped runs, definitions."""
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
            "Every row of every seed's `batch_rewards.csv` (the training batches drawn before each "
            "evaluation: one, or an interval sampler's whole cycle) pooled per group; densities "
            "over shared bins.",
            "",
            batch_md,
            "",
        ]
    lines += ["## Groups", ""]
    for s in summaries:
        key = ", ".join(f"{k}={v}" for k, v in s.group.key) or "(no keys)"
        lines.append(f"- **{s.group.label}** ({key}):")
        lines += [f"  - `{relative(r.path, root)}` (seed {r.seed})" for r in s.group.runs]
    notes = [(r, n) for s in summaries for r in s.group.runs for n in r.notes]
    if notes:
        lines += ["", "Notes on used runs:", ""]
        lines += [f"- `{relative(r.path, root)}`: {n}" for r, n in notes]
    lines += ["", "## Skipped runs", ""]
    lines += [f"- `{relative(s.path, root)}`: {s.reason}" for s in skipped] or ["None."]
    lines += [
        "",
        "## Definitions",
        "",
        "- Curves of one group are put on one frame grid: the union of the seeds' eval frames, "
        "over the range all seeds cover, each seed linearly interpolated (no extrapolation).",
        "- Final return: each seed's return at the group's last grid frame. AUC: area under each "
        "seed's aligned curve divided by the frame span (mean return over training).",
        "- Frames to threshold: first grid frame where the IQM curve reaches the threshold. "
        f"Default thresholds by environment: {opts['thresholds']} (`--threshold` overrides).",
        "- P(improvement): P(X > Y) + P(X = Y)/2 over all seed pairs of the group's (X) and the "
        "matching uniform group's (Y) returns at the earlier of their last grid frames. Its "
        "interval is a stratified bootstrap, which collapses to [1, 1] whenever every seed of X "
        "beats every seed of Y, however few they are: the claims in RESULTS.md add an exact "
        "permutation test for that reason.",
        "- Groups: config-group choices plus overrides, minus the seed and keys matching "
        f"{list(opts['ignored'])}.",
        "",
    ]
    return "\n".join(lines)
