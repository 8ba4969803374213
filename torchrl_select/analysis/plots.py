"""The figures: IQM learning curves with bootstrap bands, and the batch-|reward| histogram.

Drawn on ``matplotlib.figure.Figure``, without pyplot, so a notebook's backend is left alone.
A group has the same colour (its index) in both figures.
"""

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.figure import Figure


@dataclass
class CurveBand:
    """One group's IQM curve and its band; bands of different panels are drawn apart."""

    label: str
    frames: np.ndarray
    iqm: np.ndarray
    low: np.ndarray
    high: np.ndarray
    n_seeds: int
    panel: str = ""
    colour: int = 0


def _colour(index: int) -> tuple[float, ...]:
    return colormaps["tab10"](index % 10)


def _draw_threshold(ax: Axes, threshold: float, bands: Sequence[CurveBand]) -> None:
    """A dotted line at ``threshold`` near the curves, else a note (the scale is kept)."""
    low, high = min(b.low.min() for b in bands), max(b.high.max() for b in bands)
    margin = 0.25 * max(high - low, 1e-9)
    if low - margin <= threshold <= high + margin:
        ax.axhline(threshold, color="0.4", ls=":", lw=1, label=f"threshold {threshold:g}")
    else:
        above = threshold > high
        note = f"threshold {threshold:g} ({'above' if above else 'below'})"
        ax.text(0.01, 0.99 if above else 0.01, note, transform=ax.transAxes, color="0.4",
                va="top" if above else "bottom", fontsize="small")  # fmt: skip


def plot_learning_curves(
    bands: Sequence[CurveBand], path: Path | str, thresholds: dict[str, float | None] | None = None,
    confidence: float = 0.95,
) -> Path:  # fmt: skip
    """Every band's IQM eval return against frames, one panel per ``panel``; writes ``path``."""
    panels = list(dict.fromkeys(b.panel for b in bands))
    fig = Figure(figsize=(6.4 * len(panels), 4.4), layout="constrained")
    for ax, panel in zip(fig.subplots(1, len(panels), squeeze=False)[0], panels, strict=True):
        shown = [b for b in bands if b.panel == panel]
        for band in shown:
            colour = _colour(band.colour)
            ax.plot(band.frames, band.iqm, color=colour, marker="o", ms=2.5,
                    label=f"{band.label} (n={band.n_seeds})")  # fmt: skip
            ax.fill_between(band.frames, band.low, band.high, color=colour, alpha=0.2, lw=0)
        if (thresholds or {}).get(panel) is not None:
            _draw_threshold(ax, thresholds[panel], shown)
        ax.set(xlabel="collected frames", ylabel="eval return (IQM across seeds)",
               title=panel or f"IQM, {confidence:.0%} stratified-bootstrap CI")  # fmt: skip
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
    fig.savefig(path, dpi=120)
    return Path(path)


def plot_batch_reward_histogram(
    series: Sequence[tuple[str, np.ndarray, int]], path: Path | str, *, bins: int = 40
) -> Path:
    """Densities of batch |reward| over shared bins, one ``(label, values, colour)`` per group
    (the report's Fig. 6); writes ``path``."""
    edges = np.histogram_bin_edges(np.concatenate([values for _, values, _ in series]), bins)
    fig = Figure(figsize=(6.4, 4.4), layout="constrained")
    ax = fig.subplots()
    for label, values, colour in series:
        ax.hist(values, bins=edges, density=True, histtype="step", lw=1.6, color=_colour(colour),
                label=label)  # fmt: skip
    ax.set(xlabel="|reward| of a sampled training transition", ylabel="density",
           title="Batch |reward|, all evaluations and seeds pooled")  # fmt: skip
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    fig.savefig(path, dpi=120)
    return Path(path)
