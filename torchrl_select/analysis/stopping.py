"""What a study stopped for efficacy at its interim look can tell: that there is an effect, not
its size (only samples that lead by enough stop it). :func:`margin`: how close the stop was;
:func:`inflation`: what stopped trials report for a range of true effects."""

import dataclasses

import numpy as np
from scipy import stats

from .report import markdown_table
from .stats import u_counts

REPLICATES = 200_000  # simulated trials per true effect (about 1,000 stop when there is none)
SEED = 20261221
CHUNK = 20_000  # trials simulated at once
FRACTIONS = (0.0, 0.25, 0.5, 1.0, 1.5, 2.0)  # true effects, as fractions of the observed


def u_tail(m: int, n: int) -> np.ndarray:
    """``P(U >= u)`` for ``u = 0 .. m·n`` under H0, U = #(x_i > y_j), no ties: exact."""
    if min(m, n) < 1:
        raise ValueError(f"u_tail needs one value a side or more, got m={m}, n={n}.")
    counts = u_counts(m, n)
    return counts[::-1].cumsum()[::-1] / counts.sum()


@dataclasses.dataclass(frozen=True)
class Margin:
    """How close an interim stop was: observed U against the smallest U that stops."""

    u: float  # observed U of A over B (ties count half)
    p: float  # its exact p, from the null distribution without ties
    u_stop: int  # the smallest U whose exact one-sided p is below the level (m·n + 1: none)
    p_stop: float
    p_below: float  # the exact p of U = u_stop - 1, which does not stop
    pairs: int  # n·m


def margin(a: np.ndarray, b: np.ndarray, level: float) -> Margin:
    """The stopping margin of A (``a``) over B (``b``) against the boundary ``level``."""
    m, n = len(a), len(b)
    below = np.flatnonzero((tail := u_tail(m, n)) < level)
    u_stop = int(below[0]) if below.size else m * n + 1  # the smallest U that stops, if any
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
) -> StoppedTrials:  # fmt: skip
    """Trials of ``n`` against ``n`` normal scores (SDs ``spreads``, A's centre ``difference``
    above B's) that stop when the exact rank test's p is below ``level``."""
    rng, stops = np.random.default_rng(rng), u_tail(n, n) < level
    differences, us = [], []
    for start in range(0, replicates, CHUNK):
        k = min(CHUNK, replicates - start)
        a = rng.normal(difference, spreads[0], size=(k, n))
        b = rng.normal(0.0, spreads[1], size=(k, n))
        u = (a[:, :, None] > b[:, None, :]).sum(axis=(1, 2))
        differences.append((a.mean(1) - b.mean(1))[stops[u]])
        us.append(u[stops[u]])
    d, u = np.concatenate(differences), np.concatenate(us)
    mean = lambda x, scale=1: float(x.mean()) / scale if len(x) else float("nan")  # noqa: E731
    return StoppedTrials(difference, float(stats.norm.cdf(difference / np.hypot(*spreads))),
                         len(d) / replicates, len(d), mean(d), mean(u, n**2))  # fmt: skip


def inflation(
    a: np.ndarray, b: np.ndarray, *, level: float, assumed_poi: float, replicates: int = REPLICATES
) -> list[tuple[str, StoppedTrials]]:
    """:func:`simulate_stopped` at the spreads of ``a`` and ``b`` for each true effect (none,
    fractions of the observed, the assumed P(A > B)), smallest first; row ``i`` seeded [SEED, i]."""
    spreads = (float(np.std(a, ddof=1)), float(np.std(b, ddof=1)))
    observed, labels = float(np.mean(a) - np.mean(b)), {0.0: "none", 1.0: "observed"}
    effects = [(labels.get(f, f"{f:g} × observed"), f * observed) for f in FRACTIONS]
    assumed = float(np.hypot(*spreads) * stats.norm.ppf(assumed_poi))
    effects = sorted([*effects, (f"assumed (P(A > B) = {assumed_poi:g})", assumed)],
                     key=lambda e: e[1])  # fmt: skip
    run = dict(n=len(a), level=level, replicates=replicates)
    return [(label, simulate_stopped(d, spreads, **run, rng=[SEED, i]))
            for i, (label, d) in enumerate(effects)]  # fmt: skip


def inflation_table(rows: list[tuple[str, StoppedTrials]]) -> str:
    """The simulated stopped trials as a markdown table, one row per true effect."""
    cells = [[label, f"{r.difference:+.0f}", f"{r.poi:.2f}", f"{r.stop_rate:.3f}",
              f"{r.reported_difference:+.0f}", "-" if r.ratio is None else f"{r.ratio:.2f}×",
              f"{r.reported_poi:.2f}"] for label, r in rows]  # fmt: skip
    header = ["true effect", "true mean difference", "true P(A > B)", "share that stops",
              "mean difference when stopped", "× the truth", "P(A > B) when stopped"]  # fmt: skip
    return markdown_table(header, cells)
