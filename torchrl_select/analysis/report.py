"""Writing a sweep's analysis down: :func:`write_sweep` draws and tabulates what
:func:`.sweep.analyse` computed (``learning_curves.png`` and its numbers ``curves.csv``,
``table.md``, ``table.csv``, ``batch_reward_hist.png``) and writes ``summary.md`` around them.
"""

import csv
from pathlib import Path

import numpy as np

from . import plots
from .model import Analysis, Comparison, GroupSummary

SMALL_REWARD = 0.5  # the report's Fig. 6: "rewards smaller than 0.5 are filtered out"
TABLE_CSV = """group algorithm env arm n_seeds seeds last_frame final_iqm final_ci_low final_ci_high
auc_iqm auc_ci_low auc_ci_high threshold frames_to_threshold seeds_reached reference poi
poi_ci_low poi_ci_high poi_frame"""  # the columns of table.csv
DEFINITIONS = """## Definitions

- Groups: the runs of one algorithm, environment and sampler arm (each run's `run.json`), \
seeds pooled.
- Curves of one group are put on one frame grid: the union of the seeds' eval frames, over the \
range all seeds cover, each seed linearly interpolated (no extrapolation).
- Final return: each seed's return at the group's last grid frame. AUC: area under each seed's \
aligned curve divided by the frame span (mean return over training).
- Frames to threshold: first grid frame where the IQM curve reaches the threshold: Gymnasium's \
registered `reward_threshold`, else the project's (Pendulum-v1: -200); `--threshold` overrides.
- P(improvement): P(X > Y) + P(X = Y)/2 over all seed pairs of the group's (X) and the uniform \
group's (Y) returns at the earlier of their last grid frames. Its interval is a bootstrap, which \
collapses to [1, 1] whenever every seed of X beats every seed of Y, however few they are: the \
claims in RESULTS.md add a rank test for that reason.
"""


def format_ci(triple: tuple | None, n: int, digits: int = 1) -> str:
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


def format_poi(c: Comparison | None) -> str:
    """P(A > B) with its interval, ``-`` without."""
    return "-" if c is None or c.poi is None else format_ci(c.poi, min(c.n), digits=2)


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


def relative(path: Path, root: Path) -> str:
    """``path`` relative to ``root`` when below it, else as is."""
    return str(path.relative_to(root)) if path.is_relative_to(root) else str(path)


def _cells(s: GroupSummary) -> list[str]:
    threshold = ["none (pass --threshold)", "n/a", "n/a"]
    if s.threshold is not None:
        frame = "not reached" if s.frames_to_threshold is None else f"{s.frames_to_threshold:,}"
        threshold = [f"{s.threshold:g}", frame, f"{s.seeds_reached}/{s.n_seeds}"]
    c, poi = s.improvement, "reference"
    if not s.group.is_uniform:
        poi = "n/a (no uniform group of this algorithm and env)"
        if c is not None and c.poi is not None:
            at = f" at {c.frames[1]:,} frames" if c.frames[1] != s.frames[-1] else ""
            poi = format_poi(c) + at
    return [s.group.label, str(s.n_seeds), f"{int(s.frames[-1]):,}", format_ci(s.final, s.n_seeds),
            format_ci(s.auc, s.n_seeds), *threshold, poi]  # fmt: skip


def group_table(summaries: list[GroupSummary], confidence: float) -> str:
    """The results table, one row per group."""
    pct = f"{confidence:.0%}"
    header = ["group", "seeds", "last frame", f"final return IQM [{pct} CI]",
              f"AUC / frames IQM [{pct} CI]", "threshold", "frames to threshold (IQM curve)",
              "seeds reaching it", f"P(improvement over uniform) [{pct} CI]"]  # fmt: skip
    return markdown_table(header, [_cells(s) for s in summaries])


def _write_csvs(summaries: list[GroupSummary], out: Path) -> None:
    """``table.csv`` (unrounded; empty where a value does not exist) and ``curves.csv``."""
    with (out / "table.csv").open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(TABLE_CSV.split())
        for s in summaries:
            c = s.improvement if s.improvement and s.improvement.poi else None
            writer.writerow([s.group.label, *s.group.key, s.n_seeds,
                             " ".join(str(r.seed) for r in s.group.runs), int(s.frames[-1]),
                             *s.final, *s.auc, s.threshold, s.frames_to_threshold,
                             s.seeds_reached if s.threshold is not None else None,
                             s.reference.group.label if s.reference else None,
                             *(c.poi if c else (None,) * 3),
                             c.frames[1] if c else None])  # fmt: skip
    with (out / "curves.csv").open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["group", "frame", "iqm", "ci_low", "ci_high", "n_seeds"])
        for s in summaries:
            for frame, est, low, high in zip(s.frames, *s.curve, strict=True):
                writer.writerow([s.group.label, int(frame), est, low, high, s.n_seeds])


def _batches(summaries: list[GroupSummary]) -> list[tuple]:
    """``(colour, summary, pooled finite |reward|, batches)`` of each group with records."""
    out = []
    for index, s in enumerate(summaries):
        if batches := [r.batch_rewards for r in s.group.runs if r.batch_rewards is not None]:
            values = np.abs(np.concatenate([b.reshape(-1) for b in batches]))
            if np.isfinite(values).any():
                out.append((index, s, values[np.isfinite(values)], sum(map(len, batches))))
    return out


def _batch_table(batches: list[tuple]) -> str:
    header = ["group", "batches", "transitions", "mean", "median", "10th pct",
              f"share below {SMALL_REWARD} (report's cut)"]  # fmt: skip
    rows = [[s.group.label, str(n), str(v.size), f"{v.mean():.3f}", f"{np.median(v):.3f}",
             f"{np.percentile(v, 10):.3f}", f"{(v < SMALL_REWARD).mean():.1%}"]
            for _, s, v, n in batches]  # fmt: skip
    return markdown_table(header, rows)


def _warnings(summaries: list[GroupSummary]) -> list[str]:
    """What a reader must know about the pooling: few seeds, repeated seeds, unequal runs."""
    lines = []
    if (fewest := min(s.n_seeds for s in summaries)) < 5:
        lines += [f"Caution: a group has only {fewest} seed(s). A percentile bootstrap over so "
                  "few seeds undercovers (with 2 seeds the interval is roughly their range), "
                  "and with 1 seed there is none; read these intervals as rough.", ""]  # fmt: skip
    for s in summaries:
        seeds = [r.seed for r in s.group.runs]
        if repeated := sorted({str(x) for x in seeds if seeds.count(x) > 1}):
            same = f"the same seed ({', '.join(repeated)}); they count as separate seeds above"
            lines += [f"Warning: group **{s.group.label}** pools runs with {same}.", ""]
        for field in ("total_frames", "eval_episodes"):
            if len(values := sorted({str(r.info.get(field)) for r in s.group.runs})) > 1:
                what = f"{field} ({', '.join(values)})"
                lines += [f"Warning: group **{s.group.label}** pools runs of different {what}.", ""]
    return lines


def _summary_md(analysis: Analysis, table: str, batches: str | None) -> str:
    root, summaries, skipped = analysis.root, analysis.summaries, analysis.skipped
    opts, pct = analysis.settings, f"{analysis.settings.confidence:.0%}"
    lines = [f"# Sweep analysis: `{root}`", "",
             f"{sum(s.n_seeds for s in summaries)} usable runs in {len(summaries)} group(s); "
             f"{len(skipped)} skipped (listed below, never averaged in).", "",
             "## Learning curves", "", "![learning curves](learning_curves.png)", "",
             f"Line: IQM of the eval return across seeds; band: {pct} bootstrap CI (percentile, "
             f"{opts.curve_reps:,} replicates, whole curves resampled by seed). Numbers in "
             "`curves.csv`.", "", "## Table", "", table, "",
             f"Intervals: {pct} percentile bootstrap over seeds, {opts.reps:,} replicates (rng "
             f"seed {opts.seed} and the names of what is measured). Also in `table.csv`.", "",
             *_warnings(summaries)]  # fmt: skip
    if batches is not None:
        lines += ["## Batch |reward| (the report's Fig. 6)", "",
                  "![batch reward histogram](batch_reward_hist.png)", "",
                  "Every row of every seed's `batch_rewards.csv` (the training batches drawn "
                  "before each evaluation: one, or an interval sampler's whole cycle) pooled per "
                  "group; densities over shared bins.", "", batches, ""]  # fmt: skip
    lines += ["## Groups", ""]
    for s in summaries:
        algorithm, env, arm = s.group.key
        lines.append(f"- **{s.group.label}** (algorithm {algorithm}, env {env}, arm {arm}):")
        lines += [f"  - `{relative(r.path, root)}` (seed {r.seed})" for r in s.group.runs]
    if notes := [(r, n) for s in summaries for r in s.group.runs for n in r.notes]:
        lines += ["", "Notes on used runs:", ""]
        lines += [f"- `{relative(r.path, root)}`: {n}" for r, n in notes]
    lines += ["", "## Skipped runs", ""]
    lines += [f"- `{relative(s.path, root)}`: {s.reason}" for s in skipped] or ["None."]
    return "\n".join([*lines, "", DEFINITIONS])


def write_sweep(analysis: Analysis, out: Path | str) -> dict[str, Path]:
    """Draws and writes ``analysis`` into ``out``; returns the files written, by name."""
    out, summaries, confidence = Path(out), analysis.summaries, analysis.settings.confidence
    out.mkdir(parents=True, exist_ok=True)
    several_envs = len({s.group.key[1] for s in summaries}) > 1
    panels = [s.group.key[1] if several_envs else "" for s in summaries]
    bands = [plots.CurveBand(s.group.label, s.frames, *s.curve, s.n_seeds, panel, i)
             for i, (s, panel) in enumerate(zip(summaries, panels, strict=True))]  # fmt: skip
    thresholds = {p: s.threshold for s, p in zip(summaries, panels, strict=True)}
    files = [plots.plot_learning_curves(bands, out / "learning_curves.png", thresholds, confidence)]
    if batches := _batches(summaries):
        series = [(f"{s.group.label} ({n} batches)", v, i) for i, s, v, n in batches]
        files.append(plots.plot_batch_reward_histogram(series, out / "batch_reward_hist.png"))
    _write_csvs(summaries, out)
    table = group_table(summaries, confidence)
    (out / "table.md").write_text(table + "\n")
    summary = _summary_md(analysis, table, _batch_table(batches) if batches else None)
    (out / "summary.md").write_text(summary)
    files += [out / name for name in ("table.md", "table.csv", "curves.csv", "summary.md")]
    return {path.name: path for path in files}
