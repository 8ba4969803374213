"""A sweep's analysis written down (:func:`write_sweep`): ``learning_curves.png``, ``table.md``,
``batch_reward_hist.png`` and ``summary.md``, in the words of ``summary_template.md``. Figures
are ``matplotlib.figure.Figure``s, not pyplot's, so a notebook's backend is left alone."""

import os
import re
from collections import Counter
from collections.abc import Callable, Iterable
from pathlib import Path
from string import Template

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure

from .runs import count_skipped
from .sweep import Analysis, Comparison, GroupSummary

FEW_SEEDS = 5  # fewer seeds an arm: a bootstrap interval looks tighter than it is
SMALL_REWARD = 0.5  # the report's Fig. 6: "rewards smaller than 0.5 are filtered out"
BATCH_HEADER = ["group", "batches", "transitions", "mean", "median", "10th pct",
                f"share below {SMALL_REWARD} (report's cut)"]  # fmt: skip
SUMMARY = Path(__file__).with_name("summary_template.md")  # package data


def format_ci(triple: tuple | None, n: int, digits: int = 1) -> str:
    """``est [low, high]``; ``n/a`` for ``None``; no interval with fewer than 2 seeds."""
    if triple is None:
        return "n/a"
    est, low, high = (f"{x:.{digits}f}" for x in triple)
    return f"{est} (1 seed: no CI)" if n < 2 else f"{est} [{low}, {high}]"


def format_poi(c: Comparison) -> str:
    """P(A > B) with its interval, ``-`` without."""
    return "-" if c.poi is None else format_ci(c.poi, min(c.n), digits=2)


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    """A GitHub-markdown table; ``|`` inside cells is escaped."""
    line = lambda cells: "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"  # noqa: E731
    return "\n".join([line(header), line(["---"] * len(header)), *map(line, rows)])


def read_template(path: Path) -> dict[str, Template]:
    """A page template (key ``page``) and the ``<!-- snippet NAME -->`` texts after it, by name."""
    page, *parts = re.split(r"^<!-- snippet ([\w-]+)[^\n]*-->\n", path.read_text(), flags=re.M)
    snippets = zip(parts[::2], parts[1::2], strict=True)
    return {"page": Template(page), **{name: Template(text[:-1]) for name, text in snippets}}


def _pages(analysis: Analysis, batches: list[tuple]) -> tuple[str, str]:
    """``table.md`` (one row per group) and ``summary.md``, which shows that table."""
    root, summaries, opts = analysis.root, analysis.summaries, analysis.settings
    rows, pct = [], f"{opts.confidence:.0%}"
    for s in summaries:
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
        cis = format_ci(s.final, s.n_seeds), format_ci(s.auc, s.n_seeds), *threshold, poi
        rows.append([s.group.label, str(s.n_seeds), f"{int(s.frames[-1]):,}", *cis])
    table = markdown_table(["group", "seeds", "last frame", f"final return IQM [{pct} CI]",
                            f"AUC / frames IQM [{pct} CI]", "threshold",
                            "frames to threshold (IQM curve)", "seeds reaching it",
                            f"P(improvement over uniform) [{pct} CI]"], rows)  # fmt: skip
    where = lambda path: f"`{os.path.relpath(path, root)}`"  # noqa: E731
    groups, warnings = [], []  # warnings: few seeds, repeated seeds, unequal budgets pooled
    for s in summaries:
        algorithm, env, arm = s.group.key
        groups.append(f"- **{s.group.label}** (algorithm {algorithm}, env {env}, arm {arm}):")
        groups += [f"  - {where(r.path)} (seed {r.seed})" for r in s.group.runs]
        warn, seeds = [], Counter(str(r.seed) for r in s.group.runs)
        if s.n_seeds < FEW_SEEDS:
            warn.append(f"has only {s.n_seeds} seed(s), fewer than {FEW_SEEDS}: its intervals are "
                        "not reliable")  # fmt: skip
        if repeated := sorted(x for x, n in seeds.items() if n > 1):
            warn.append(f"pools runs with the same seed ({', '.join(repeated)}); they count as "
                        "separate seeds above")  # fmt: skip
        for field in ("total_frames", "eval_episodes"):
            if len(values := sorted({str(r.info.get(field)) for r in s.group.runs})) > 1:
                warn.append(f"pools runs of different {field} ({', '.join(values)})")
        warnings += [f"Warning: group **{s.group.label}** {w}.\n\n" for w in warn]
    if notes := [(r, n) for s in summaries for r in s.group.runs for n in r.notes]:
        groups += ["", "Notes on used runs:", "", *(f"- {where(r.path)}: {n}" for r, n in notes)]
    rows = [[s.group.label, str(n), str(v.size), f"{v.mean():.3f}", f"{np.median(v):.3f}",
             f"{np.percentile(v, 10):.3f}", f"{(v < SMALL_REWARD).mean():.1%}"]
            for _, s, v, n in batches]  # fmt: skip
    words = read_template(SUMMARY)
    batch_table = words["batches"].substitute(table=markdown_table(BATCH_HEADER, rows)) + "\n\n"
    return table, words["page"].substitute(
        root=root, n_runs=sum(s.n_seeds for s in summaries), n_groups=len(summaries),
        n_skipped=count_skipped(analysis.skipped), pct=pct, seed=opts.seed,
        curve_reps=f"{opts.curve_reps:,}", reps=f"{opts.reps:,}", table=table,
        warnings="".join(warnings), groups="\n".join(groups) + "\n",
        batches=batch_table if batches else "",
        skipped="\n".join(f"- {where(s.path)}: {s.reason}" for s in analysis.skipped) or "None.",
    )  # fmt: skip


def algorithms(summaries: Iterable[GroupSummary]) -> str:
    """The algorithms of ``summaries`` for a plot's title: ``DDPG``, ``SAC, TD3``."""
    return ", ".join(sorted({s.group.key[0].upper() for s in summaries}))


def _plot(path: Path, panels: dict[str, list], draw: Callable, xlabel: str, ylabel: str) -> Path:
    """A figure of one panel per ``title: items``, each drawn by ``draw(ax, items)``."""
    fig = Figure(figsize=(6.4 * len(panels), 4.4), layout="constrained")
    for ax, (title, items) in zip(fig.subplots(1, len(panels), squeeze=False)[0], panels.items(),
                                  strict=True):  # fmt: skip
        draw(ax, items)
        ax.set(xlabel=xlabel, ylabel=ylabel, title=title)
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
    fig.savefig(path, dpi=120)
    return path


def plot_learning_curves(
    summaries: list[GroupSummary], path: Path, confidence: float = 0.95
) -> Path:
    """IQM eval return and band against frames, a panel per environment, thresholds dotted."""

    def draw(ax, shown: list[tuple[int, GroupSummary]]) -> None:
        for i, s in shown:
            colour = colormaps["tab10"](i % 10)
            ax.plot(s.frames, s.curve[0], color=colour, marker="o", ms=2.5,
                    label=f"{s.group.label} (n={s.n_seeds})")  # fmt: skip
            ax.fill_between(s.frames, *s.curve[1:], color=colour, alpha=0.2, lw=0)
        low = min(s.curve[1].min() for _, s in shown)
        high = max(s.curve[2].max() for _, s in shown)
        threshold, margin = shown[0][1].threshold, 0.25 * max(high - low, 1e-9)
        if threshold is not None and low - margin <= threshold <= high + margin:
            ax.axhline(threshold, color="0.4", ls=":", lw=1, label=f"threshold {threshold:g}")

    panels: dict[str, list] = {}
    for env in dict.fromkeys(s.group.key[1] for s in summaries):
        shown = [(i, s) for i, s in enumerate(summaries) if s.group.key[1] == env]
        title = f"{algorithms(s for _, s in shown)} on {env}: IQM, {confidence:.0%} bootstrap CI"
        panels[title] = shown
    return _plot(path, panels, draw, "collected frames", "eval return (IQM across seeds)")


def write_sweep(analysis: Analysis, out: Path | str) -> dict[str, Path]:
    """Draws and writes ``analysis`` into ``out``; returns the files written, by name."""
    out, summaries, confidence = Path(out), analysis.summaries, analysis.settings.confidence
    out.mkdir(parents=True, exist_ok=True)
    files = [plot_learning_curves(summaries, out / "learning_curves.png", confidence)]
    batches = []  # (colour, summary, pooled finite |reward|, batches) of each group with records
    for index, s in enumerate(summaries):
        if records := [r.batch_rewards for r in s.group.runs if r.batch_rewards is not None]:
            values = np.abs(np.concatenate([b.reshape(-1) for b in records]))
            if np.isfinite(values).any():
                batches.append((index, s, values[np.isfinite(values)], sum(map(len, records))))
    if batches:  # densities over shared bins (the report's Fig. 6)
        edges = np.histogram_bin_edges(np.concatenate([v for _, _, v, _ in batches]), 40)

        def draw(ax, shown: list[tuple]) -> None:
            for i, s, values, n in shown:
                label, colour = f"{s.group.label} ({n} batches)", colormaps["tab10"](i % 10)
                ax.hist(values, edges, density=True, histtype="step", lw=1.6, color=colour,
                        label=label)  # fmt: skip

        title = f"{algorithms(b[1] for b in batches)}: batch |reward|, evaluations and seeds pooled"
        xlabel, hist = "|reward| of a sampled training transition", out / "batch_reward_hist.png"
        files.append(_plot(hist, {title: batches}, draw, xlabel, "density"))
    table, summary = _pages(analysis, batches)
    (out / "table.md").write_text(table + "\n")
    (out / "summary.md").write_text(summary)
    return {path.name: path for path in [*files, out / "table.md", out / "summary.md"]}
