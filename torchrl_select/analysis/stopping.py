"""What a study stopped at its interim look can tell: the stopping margin and the inflation.

A study that stops for efficacy at an interim look shows that there is an effect, not how large
it is: only the samples that happened to lead by enough stop it, so a stopped trial overstates
its effect. :func:`margin` says how close the stop was (the observed Mann-Whitney U against the
smallest U that stops, from the exact null distribution :func:`u_tail`), and
:func:`simulate_stopped` what the trials that stop report, for a range of true effects.

Examples:
    >>> tail = u_tail(17, 17)
    >>> smallest_stopping_u(17, 17, 0.0056), round(float(tail[218]), 5), round(float(tail[217]), 5)
    (218, 0.00529, 0.00588)
    >>> row = simulate_stopped(0.0, (1.0, 1.0), n=17, level=0.0056, replicates=20_000, rng=0)
    >>> bool(row.reported_poi >= 218 / 289)  # a stopped trial reports at least the boundary
    True
"""

import dataclasses

import numpy as np
from scipy import stats

from .report import markdown_table
from .stratified import u_counts

REPLICATES = 200_000  # simulated trials per true effect (about 1,000 stop when there is none)
SEED = 20261221
FRACTIONS = (0.0, 0.25, 0.5, 1.0, 1.5, 2.0)  # true effects, as fractions of the observed


def u_tail(m: int, n: int) -> np.ndarray:
    """``P(U >= u)`` for ``u = 0 .. m·n`` under H0, U = #(x_i > y_j), no ties: exact, by counting
    (:func:`~.stratified.u_counts`)."""
    if min(m, n) < 1:
        raise ValueError(f"u_tail needs one value a side or more, got m={m}, n={n}.")
    counts = u_counts(m, n)
    return counts[::-1].cumsum()[::-1] / counts.sum()


def smallest_stopping_u(m: int, n: int, level: float) -> int:
    """The smallest U whose exact one-sided p is below ``level`` (``m·n + 1``: none stops)."""
    below = np.flatnonzero(u_tail(m, n) < level)
    return int(below[0]) if below.size else m * n + 1


@dataclasses.dataclass(frozen=True)
class Margin:
    """How close an interim stop was: observed U against the smallest U that stops."""

    u: float  # observed U of A over B (ties count half)
    p: float  # its exact p, from the null distribution without ties
    u_stop: int  # the smallest U that stops
    p_stop: float
    p_below: float  # the exact p of U = u_stop - 1, which does not stop
    pairs: int  # n·m


def margin(a: np.ndarray, b: np.ndarray, level: float) -> Margin:
    """The stopping margin of A (``a``) over B (``b``) against the boundary ``level``."""
    m, n = len(a), len(b)
    tail, u_stop = u_tail(m, n), smallest_stopping_u(m, n, level)
    u = float(stats.mannwhitneyu(a, b, alternative="greater", method="asymptotic").statistic)
    return Margin(u, float(tail[int(np.ceil(u))]), u_stop, float(tail[min(u_stop, m * n)]),
                  float(tail[u_stop - 1]), m * n)  # fmt: skip


@dataclasses.dataclass(frozen=True)
class StoppedTrials:
    """What the simulated trials that stop at the interim look report, at one true effect."""

    difference: float  # true mean difference A - B
    poi: float  # true P(A > B)
    stop_rate: float  # share of trials that stop
    stopped: int  # how many stopped
    reported_difference: float  # mean over stopped trials of their mean difference
    reported_poi: float  # mean over stopped trials of their P(A > B)

    @property
    def ratio(self) -> float | None:
        """Reported over true mean difference; ``None`` when the truth is 0."""
        return self.reported_difference / self.difference if self.difference else None


def simulate_stopped(
    difference: float, spreads: tuple[float, float], *, n: int, level: float,
    replicates: int = REPLICATES, rng: np.random.Generator | int | None = None,
    chunk: int = 20_000,
) -> StoppedTrials:  # fmt: skip
    """Simulated trials of ``n`` against ``n`` normal scores (SDs ``spreads`` of A and B, A's
    centre ``difference`` above B's) that stop when the exact rank test's p is below ``level``."""
    rng, stops = np.random.default_rng(rng), u_tail(n, n) < level
    differences, us = [], []
    for start in range(0, replicates, chunk):
        k = min(chunk, replicates - start)
        a = rng.normal(difference, spreads[0], size=(k, n))
        b = rng.normal(0.0, spreads[1], size=(k, n))
        u = (a[:, :, None] > b[:, None, :]).sum(axis=(1, 2))
        stop = stops[u]
        differences.append((a.mean(1) - b.mean(1))[stop])
        us.append(u[stop])
    d, u = np.concatenate(differences), np.concatenate(us)
    poi = float(stats.norm.cdf(difference / np.hypot(*spreads)))
    nan = float("nan")
    return StoppedTrials(difference, poi, len(d) / replicates, len(d),
                         float(d.mean()) if len(d) else nan,
                         float(u.mean()) / n**2 if len(u) else nan)  # fmt: skip


def true_effects(observed: float, spreads: tuple[float, float], assumed_poi: float) -> list:
    """``(label, difference)``: no effect, fractions of the observed difference, and the effect
    the study was sized for (P(A > B) = ``assumed_poi`` at these spreads), smallest first."""
    assumed = float(np.hypot(*spreads) * stats.norm.ppf(assumed_poi))
    labels = {0.0: "none", 1.0: "observed"}
    effects = [(labels.get(f, f"{f:g} × observed"), f * observed) for f in FRACTIONS]
    effects.append((f"assumed (P(A > B) = {assumed_poi:g})", assumed))
    return sorted(effects, key=lambda e: e[1])


def inflation(
    a: np.ndarray, b: np.ndarray, *, level: float, assumed_poi: float,
    replicates: int = REPLICATES, seed: int = SEED,
) -> list[tuple[str, StoppedTrials]]:  # fmt: skip
    """:func:`simulate_stopped` at the observed spreads of ``a`` and ``b``, for each of
    :func:`true_effects`; row ``i`` draws from the generator seeded ``[seed, i]``."""
    spreads = (float(np.std(a, ddof=1)), float(np.std(b, ddof=1)))
    effects = true_effects(float(np.mean(a) - np.mean(b)), spreads, assumed_poi)
    run = dict(n=len(a), level=level, replicates=replicates)
    return [(label, simulate_stopped(d, spreads, **run, rng=[seed, i]))
            for i, (label, d) in enumerate(effects)]  # fmt: skip


def inflation_table(rows: list[tuple[str, StoppedTrials]]) -> str:
    """The simulated stopped trials as a markdown table, one row per true effect."""
    cells = []
    for label, r in rows:
        ratio = "-" if r.ratio is None else f"{r.ratio:.2f}×"
        cells.append([label, f"{r.difference:+.0f}", f"{r.poi:.2f}", f"{r.stop_rate:.3f}",
                      f"{r.reported_difference:+.0f}", ratio, f"{r.reported_poi:.2f}"])  # fmt: skip
    header = ["true effect", "true mean difference", "true P(A > B)", "share that stops",
              "mean difference when stopped", "× the truth", "P(A > B) when stopped"]  # fmt: skip
    return markdown_table(header, cells)
