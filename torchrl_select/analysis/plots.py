"""Figures of a sweep: IQM learning curves with bootstrap bands, and the batch-|reward| histogram.

matplotlib runs on the non-interactive Agg backend; every function writes one PNG and returns its
path. Colours follow the group order, so a group has the same colour in both figures.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["CurveBand", "HistogramSeries", "plot_batch_reward_histogram", "plot_learning_curves"]


@dataclass
class CurveBand:
    """One group's IQM curve and its confidence band on the group's frame grid."""

    label: str
    frames: np.ndarray
    iqm: np.ndarray
    low: np.ndarray
    high: np.ndarray
    n_seeds: int
    panel: str = ""  # curves of different panels (e.g. environments) are not drawn together


@dataclass
class HistogramSeries:
    """The pooled batch |reward| values of one group."""

    label: str
    values: np.ndarray
    n_batches: int


def _colour(index: int) -> tuple[float, ...]:
    return plt.get_cmap("tab10")(index % 10)


def _draw_threshold(ax: plt.Axes, threshold: float, bands: Sequence[CurveBand]) -> None:
    """A dotted line at ``threshold`` if it lies near the curves, else a note (keeps the scale)."""
    low = min(float(b.low.min()) for b in bands)
    high = max(float(b.high.max()) for b in bands)
    margin = 0.25 * max(high - low, 1e-9)
    if low - margin <= threshold <= high + margin:
        ax.axhline(threshold, color="0.4", ls=":", lw=1, label=f"threshold {threshold:g}")
    else:
        where = "above" if threshold > high else "below"
        ax.text(0.01, 0.99 if where == "above" else 0.01, f"threshold {threshold:g} ({where})",
                transform=ax.transAxes, va="top" if where == "above" else "bottom",
                fontsize="small", color="0.4")  # fmt: skip


def plot_learning_curves(
    bands: Sequence[CurveBand],
    path: Path | str,
    *,
    thresholds: dict[str, float] | None = None,
    confidence: float = 0.95,
) -> Path:
    """Draw every group's IQM eval return against frames with its bootstrap band.

    Args:
        bands: one per group, in the order that fixes their colours.
        path: the PNG to write.
        thresholds: per panel, a return level drawn as a dotted line. Defaults to ``None``.
        confidence: the band's size, for the legend. Defaults to ``0.95``.

    Returns:
        ``path``.
    """
    path = Path(path)
    panels = list(dict.fromkeys(b.panel for b in bands))
    fig, axes = plt.subplots(
        1, len(panels), figsize=(6.4 * len(panels), 4.4), squeeze=False, layout="constrained"
    )
    for ax, panel in zip(axes[0], panels, strict=True):
        for index, band in enumerate(bands):
            if band.panel != panel:
                continue
            colour = _colour(index)
            label = f"{band.label} (n={band.n_seeds})"
            ax.plot(band.frames, band.iqm, color=colour, marker="o", ms=2.5, label=label)
            ax.fill_between(band.frames, band.low, band.high, color=colour, alpha=0.2, lw=0)
        threshold = (thresholds or {}).get(panel)
        if threshold is not None:
            _draw_threshold(ax, threshold, [b for b in bands if b.panel == panel])
        ax.set_xlabel("collected frames")
        ax.set_ylabel("eval return (IQM across seeds)")
        ax.set_title(panel or f"IQM, {confidence:.0%} stratified-bootstrap CI")
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_batch_reward_histogram(
    series: Sequence[HistogramSeries],
    path: Path | str,
    *,
    colours: Sequence[int] | None = None,
    bins: int = 40,
) -> Path:
    """Overlay the density of batch |reward| per group (the report's Fig. 6, uniform vs top-k).

    Densities, not counts, so groups with different numbers of batches compare directly; all
    groups share the bin edges.

    Args:
        series: one per group.
        path: the PNG to write.
        colours: colour index of each series (to match the curves). Defaults to ``None`` (0, 1, …).
        bins: number of shared bins. Defaults to ``40``.

    Returns:
        ``path``.
    """
    path = Path(path)
    colours = list(range(len(series))) if colours is None else list(colours)
    edges = np.histogram_bin_edges(np.concatenate([s.values for s in series]), bins=bins)
    fig, ax = plt.subplots(figsize=(6.4, 4.4), layout="constrained")
    for s, index in zip(series, colours, strict=True):
        ax.hist(
            s.values,
            bins=edges,
            density=True,
            histtype="step",
            lw=1.6,
            color=_colour(index),
            label=f"{s.label} ({s.n_batches} batches)",
        )
    ax.set_xlabel("|reward| of a sampled training transition")
    ax.set_ylabel("density")
    ax.set_title("Batch |reward|, all evaluations and seeds pooled")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
