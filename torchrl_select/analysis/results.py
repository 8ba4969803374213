"""``docs/RESULTS.md`` from the committed study runs, in one command.

    python -m torchrl_select.analysis.results            # docs/runs/<study>/ -> docs/RESULTS.md

A pre-registered study (one holding ``PREREGISTRATION.md``, e.g. ``confirm_study``) gets
only its own section at the top, from :mod:`.confirm`, at the stage its runs have reached.
Every other study directory below ``--runs`` (``seed_study``, ``algo_study``, …; see
:mod:`.export`) is analysed by :func:`~.report.analyse` into ``<out>/results/<study>/``
(curves, table, batch-|reward| histogram). On top of that, each of the report's claims
(:data:`CLAIMS`) is tested wherever its two arms ran side by side: the probability that a
seed of one arm scores above a seed of the other, with a stratified-bootstrap interval and an
exact permutation (rank) test, over per-seed scores (the area under the learning curve for
"learns faster", the return at the last shared frame, or the median batch |reward|).
``RESULTS.md`` is written from those numbers, followed by the hand-written
``<out>/results/discussion.md``, copied verbatim.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from . import stats
from .confirm import confirmatory_section, is_confirmatory
from .report import Analysis, GroupSummary, NoUsableRunsError, analyse
from .runs import without_sampler
from .tables import markdown_table, relative

__all__ = ["CLAIMS", "Claim", "ClaimTest", "main", "evaluate_claims", "write_results"]

METRICS = {
    "auc": "area under the curve",
    "final": "return",  # at the last shared frame: a learning-speed measure at a fixed budget
    "batch_median": "median batch |reward|",
}


@dataclass(frozen=True)
class Claim:
    """One claim of the method report: arm ``higher`` scores above arm ``lower`` on ``metric``.

    ``expect="equal"`` claims no difference instead.
    """

    text: str
    higher: str  # sampler choice (conf/sampler/<name>.yaml)
    lower: str
    metric: str  # a key of METRICS
    expect: str = "higher"


#: The report's claims (§4, Figs. 4-6), as comparisons between sampler presets.
CLAIMS = (
    Claim("top-k T=2 learns faster than uniform", "topk2", "uniform", "auc"),
    Claim("top-k T=2 has a higher return at the budget", "topk2", "uniform", "final"),
    Claim("top-k T=3 learns slower than T=2", "topk2", "topk3", "auc"),
    Claim("interval T=2 learns faster than uniform", "interval2", "uniform", "auc"),
    Claim("interval T=2 learns slower than top-k T=2", "topk2", "interval2", "auc"),
    Claim("interval T=2 and T=3 differ little", "interval2", "interval3", "auc", "equal"),
    Claim("top-k T=2 shifts batches to larger |reward|", "topk2", "uniform", "batch_median"),
    Claim("interval T=2 shifts batches to larger |reward|", "interval2", "uniform", "batch_median"),
)


@dataclass
class ClaimTest:
    """A claim tested in one context (the config the two arms share)."""

    claim: Claim
    context: str
    n_higher: int
    n_lower: int
    frames: tuple[int, int] | None  # frame range compared (curve metrics)
    poi: tuple[float, float, float] | None  # P(higher > lower) with its interval
    # Permutation-test p-values of P(higher > lower) = 0.5 against "greater" and "less".
    p_greater: float | None = None
    p_less: float | None = None
    level: float = 0.05
    same_seed_wins: tuple[int, int] | None = None  # (A above B, seeds both arms ran)

    @property
    def p_value(self) -> float | None:
        """The test's p-value for the claim's own alternative (two-sided for ``equal``)."""
        if self.p_greater is None or self.p_less is None:
            return None
        if self.claim.expect == "equal":
            return min(1.0, 2 * min(self.p_greater, self.p_less))
        return self.p_greater

    @property
    def verdict(self) -> str:
        """``holds``, ``reversed``/``differs``, ``undecided`` or ``too few seeds``.

        A direction is claimed only when the interval of P(A > B) excludes 0.5 *and* the rank
        test rejects 0.5 (``p <= level``; the test is exact, so its size stays within
        ``level``). *too few seeds*: no outcome of this many seeds could pass the test (2 seeds
        against 2: the smallest one-sided p-value is 1/6; 3 against 3: 1/20, only a complete
        separation passes).
        """
        alternative = "two-sided" if self.claim.expect == "equal" else "greater"
        if (
            self.poi is None
            or self.p_greater is None
            or not self._rejects(stats.smallest_p_value(self.n_higher, self.n_lower, alternative))
        ):
            return "too few seeds"
        _, low, high = self.poi
        if self.claim.expect == "equal":
            differs = not low <= 0.5 <= high and self._rejects(self.p_value)
            return "differs" if differs else "no difference detected"
        if low > 0.5 and self._rejects(self.p_greater):
            return "holds"
        if high < 0.5 and self._rejects(self.p_less):
            return "reversed"
        return "undecided"

    def _rejects(self, p: float) -> bool:
        return p <= self.level * (1 + 1e-9)  # 1/20 must pass at 0.05 despite rounding


def _common_grid(a: GroupSummary, b: GroupSummary) -> np.ndarray | None:
    lo, hi = max(a.frames[0], b.frames[0]), min(a.frames[-1], b.frames[-1])
    grid = np.union1d(a.frames, b.frames)
    grid = grid[(grid >= lo) & (grid <= hi)]
    return grid if grid.size else None


Scores = list[tuple[str | None, float]]  # (seed, score), one per run


def _curve_scores(s: GroupSummary, grid: np.ndarray, metric: str) -> Scores:
    """Each run's final return or area under the curve on ``grid``."""
    scores = []
    for run, row in zip(s.group.runs, s.matrix, strict=True):
        row = np.interp(grid, s.frames, row)
        value = row[-1] if metric == "final" else stats.normalised_auc(grid, row)
        scores.append((run.seed, float(value)))
    return scores


def _batch_medians(s: GroupSummary) -> Scores:
    """Each run's median of every recorded batch |reward|."""
    scores = []
    for run in s.group.runs:
        if run.batch_rewards is not None:
            v = run.batch_rewards.values
            scores.append((run.seed, float(np.median(np.abs(v[np.isfinite(v)])))))
    return scores


def _same_seed_wins(a: Scores, b: Scores) -> tuple[int, int]:
    """``(seeds where A scored above B, seeds both ran)``, over seeds run once in each arm.

    A seed fixes the networks' initial weights and the random phase, so two arms of one seed
    start learning from the same buffer.
    """
    once_a, once_b = _run_once(a), _run_once(b)
    shared = [seed for seed in once_a if seed in once_b]
    return sum(once_a[seed] > once_b[seed] for seed in shared), len(shared)


def _run_once(scores: Scores) -> dict[str, float]:
    counts = Counter(seed for seed, _ in scores)
    return {seed: v for seed, v in scores if seed is not None and counts[seed] == 1}


def _context(s: GroupSummary) -> str:
    keys = [f"{k}={v}" for k, v in without_sampler(s.group.key) if k != "experiment"]
    return ", ".join(keys) or "-"


def evaluate_claims(
    analysis: Analysis,
    claims: Sequence[Claim] = CLAIMS,
    *,
    reps: int = 10_000,
    confidence: float = 0.95,
    seed: int = 0,
) -> list[ClaimTest]:
    """Test every claim whose two arms share a context in ``analysis``.

    Args:
        analysis: the output of :func:`~.report.analyse` for one study.
        claims: the claims. Defaults to :data:`CLAIMS`.
        reps: bootstrap replicates. Defaults to ``10_000``.
        confidence: interval size. Defaults to ``0.95``.
        seed: bootstrap seed. Defaults to ``0``.

    Returns:
        One :class:`ClaimTest` per claim and context where both arms ran.
    """
    rng = np.random.default_rng(seed)
    contexts: dict[tuple, dict[str, GroupSummary]] = {}
    for s in analysis.summaries:
        contexts.setdefault(without_sampler(s.group.key), {})[s.group.sampler] = s
    tests = []
    for arms in contexts.values():
        for claim in claims:
            a, b = arms.get(claim.higher), arms.get(claim.lower)
            if a is None or b is None:
                continue
            frames, by_seed = None, None
            if claim.metric == "batch_median":
                by_seed = _batch_medians(a), _batch_medians(b)
            else:
                grid = _common_grid(a, b)
                if grid is not None:
                    frames = (int(grid[0]), int(grid[-1]))
                    by_seed = (
                        _curve_scores(a, grid, claim.metric),
                        _curve_scores(b, grid, claim.metric),
                    )
            x, y, wins = None, None, None
            if by_seed is not None:
                x, y = (np.array([v for _, v in scores]) for scores in by_seed)
                wins = _same_seed_wins(*by_seed)
            poi, p_greater, p_less = None, None, None
            if x is not None and x.size and y.size:
                poi = stats.probability_of_improvement_ci(
                    x, y, reps=reps, confidence=confidence, rng=rng
                )
            if poi is not None and min(x.size, y.size) >= 2:
                p_greater, p_less = (
                    stats.probability_of_improvement_test(x, y, alternative=alt, rng=rng)
                    for alt in ("greater", "less")
                )
            n_a, n_b = (0, 0) if x is None else (len(x), len(y))
            tests.append(
                ClaimTest(
                    claim,
                    _context(a),
                    n_a,
                    n_b,
                    frames,
                    poi,
                    p_greater,
                    p_less,
                    1 - confidence,
                    wins,
                )
            )
    return tests


def _fmt_poi(test: ClaimTest) -> str:
    if test.poi is None:
        return "-"
    est, low, high = test.poi
    return f"{est:.2f} [{low:.2f}, {high:.2f}]"


def _frames_text(test: ClaimTest) -> str:
    if test.frames is None:
        return ""
    if test.claim.metric == "final":
        return f" at frame {test.frames[1]:,}"
    return f", frames {test.frames[0]:,}-{test.frames[1]:,}"


def claims_table(tests: Sequence[ClaimTest], confidence: float = 0.95) -> str:
    """The claims as a markdown table."""
    header = [
        "claim",
        "context",
        "score per seed",
        "seeds (A, B)",
        f"P(A > B) [{confidence:.0%} CI]",
        "rank test p",
        "same seed: A > B",
        "verdict",
    ]
    rows = [
        [
            f"{t.claim.text} (A={t.claim.higher}, B={t.claim.lower})",
            t.context,
            METRICS[t.claim.metric] + _frames_text(t),
            f"{t.n_higher}, {t.n_lower}",
            _fmt_poi(t),
            "-" if t.p_value is None else f"{t.p_value:.3f}",
            "-" if not t.same_seed_wins else "{}/{}".format(*t.same_seed_wins),
            t.verdict,
        ]
        for t in tests
    ]
    return markdown_table(header, rows)


def _sweep_command(study_dir: Path) -> str | None:
    path = study_dir / "multirun.yaml"
    if not path.is_file():
        return None
    overrides = (yaml.safe_load(path.read_text()) or {}).get("hydra", {}).get("overrides", {})
    hydra = [o for o in overrides.get("hydra") or [] if o != "hydra.mode=MULTIRUN"]
    task = overrides.get("task") or []
    if not task and not hydra:
        return None
    return "python examples/ddpg_halfcheetah.py -m " + " ".join([*task, *hydra])


def _eval_episodes(analysis: Analysis) -> str:
    counts = {
        r.config.get("logger", {}).get("eval_episodes")
        for s in analysis.summaries
        for r in s.group.runs
    }
    return "/".join(str(c) for c in sorted(counts, key=str))


def _environments(studies: dict[str, Analysis]) -> list[tuple[dict, int]]:
    """The distinct ``environment.json`` contents, in order of appearance, with run counts."""
    paths = (
        r.path / "environment.json"
        for analysis in studies.values()
        for s in analysis.summaries
        for r in s.group.runs
    )
    # Dicts are not hashable: count their JSON text (export writes every file the same way).
    counts = Counter(json.dumps(json.loads(p.read_text())) for p in paths if p.is_file())
    return [(json.loads(env), n) for env, n in counts.items()]


def _what_ran(studies: dict[str, Analysis], out: Path) -> list[str]:
    header = ["study", "group", "seeds", "frames", "wall time per run (median)"]
    rows = []
    for name, analysis in studies.items():
        for s in analysis.summaries:
            walls = [r.finished.get("wall_time_s") for r in s.group.runs]
            walls = [w for w in walls if isinstance(w, int | float)]
            wall = f"{np.median(walls) / 60:.0f} min" if walls else "-"
            seeds = ", ".join(sorted((str(r.seed) for r in s.group.runs), key=str))
            rows.append([name, s.group.label, seeds, f"{int(s.frames[-1]):,}", wall])
    lines = [markdown_table(header, rows), ""]
    for name, analysis in studies.items():
        command = _sweep_command(analysis.root)
        if command:
            lines += [f"{name}: `{command}`", ""]
        lines += [
            f"{name} skipped runs (unfinished or unusable): "
            + (", ".join(f"`{relative(s.path, out)}`" for s in analysis.skipped) or "none"),
            "",
        ]
    for env, n_runs in _environments(studies):
        pkgs = ", ".join(f"{k} {v}" for k, v in env["packages"].items() if v)
        lines += [
            f"Machine of {n_runs} run{'s' * (n_runs != 1)}: {env['cpu']} "
            f"({env['cpu_count']} cores), {env['platform']}, "
            f"Python {env['python']}; {pkgs}.",
            "",
        ]
    return lines


def write_results(
    runs: Path | str = "docs/runs",
    out: Path | str = "docs",
    *,
    reps: int = 10_000,
    curve_reps: int = 2_000,
    seed: int = 0,
) -> Path:
    """Analyse every study below ``runs`` and write ``<out>/RESULTS.md``.

    Args:
        runs: directory holding one directory per study. Defaults to ``"docs/runs"``.
        out: where ``RESULTS.md`` and ``results/<study>/`` go. Defaults to ``"docs"``.
        reps: bootstrap replicates for tables and claims. Defaults to ``10_000``.
        curve_reps: bootstrap replicates for the curve bands. Defaults to ``2_000``.
        seed: bootstrap seed. Defaults to ``0``.

    Returns:
        The path of ``RESULTS.md``.
    """
    runs, out = Path(runs), Path(out)
    studies: dict[str, Analysis] = {}
    confirmatory: list[str] = []
    for study in sorted(p for p in runs.iterdir() if (p / "multirun.yaml").is_file()):
        if is_confirmatory(study):  # its own pre-registered analysis, nothing else
            confirmatory += confirmatory_section(
                study, out / "results" / study.name, reps=reps, seed=seed
            )
            continue
        try:
            studies[study.name] = analyse(
                study, out / "results" / study.name, reps=reps, curve_reps=curve_reps, seed=seed
            )
        except NoUsableRunsError as err:
            print(f"skipped study {study.name}: {err}", file=sys.stderr)
    if not studies and not confirmatory:
        raise NoUsableRunsError(f"no study below {runs} has a finished run")
    lines = [
        "# Results: data selection on HalfCheetah-v5",
        "",
        "<!-- Generated by `python -m torchrl_select.analysis.results` from the runs committed "
        "under docs/runs/; edit docs/results/discussion.md, not this file. -->",
        "",
        "Generated by `python -m torchrl_select.analysis.results` from the run data committed "
        f"under `{runs}/` (small files only: configs, metric CSVs, batch rewards). Every number "
        "and figure below, except the rendered frames, is rebuilt by that command.",
        "",
        *confirmatory,
        "## What ran",
        "",
        *_what_ran(studies, out),
        "## The report's claims",
        "",
        "Each claim compares two arms that share everything else. P(A > B) is the probability "
        "that a seed of arm A scores above a seed of arm B (ties count half), with a 95% "
        "percentile interval from a stratified bootstrap over seeds. The rank test is the exact "
        "permutation test of P(A > B) = 0.5 (one-sided in the claim's direction; two-sided for "
        "'differ little'). *holds*: the interval lies above 0.5 and p ≤ 0.05; *reversed*: the "
        "interval lies below 0.5 and the opposite one-sided p ≤ 0.05; *undecided*: neither. "
        "*too few seeds*: no outcome of this many seeds could give p ≤ 0.05 (2 seeds against "
        "2: the smallest p is 1/6; 3 against 3: 1/20, so only a complete separation passes), "
        "although the bootstrap interval can already look tight: when every seed of A beats "
        "every seed of B, every replicate gives 1. *same seed*: in how many of the seeds both "
        "arms ran A scored above B; a seed fixes the networks' initial weights and the random "
        "phase, so both arms start learning from the same buffer (shown for reading, not part of "
        "the verdict). For "
        "'differ little', *no difference detected* does not show that the arms are equal.",
        "",
    ]
    for name, analysis in studies.items():
        lines += [
            f"### {name}",
            "",
            claims_table(evaluate_claims(analysis, reps=reps, seed=seed)),
            "",
        ]
    for name, analysis in studies.items():
        rel = Path("results") / name
        summary = (analysis.out / "table.md").read_text().strip()
        lines += [
            f"## {name}: learning curves and table",
            "",
            f"![learning curves]({rel}/learning_curves.png)",
            "",
            f"IQM of the noise-free eval return ({_eval_episodes(analysis)} episodes per "
            "evaluation) across seeds, with a 95% stratified-bootstrap band.",
            "",
            summary,
            "",
        ]
        if "batch_reward_hist" in analysis.files:
            lines += [f"![batch |reward|]({rel}/batch_reward_hist.png)", ""]
        lines += [f"Details and definitions: [{rel}/summary.md]({rel}/summary.md).", ""]
    renders = [
        (name, alt)
        for name, alt in (("strip", "rendered frames"), ("stages", "the policy during training"))
        if (out / "results" / f"{name}.png").is_file()
    ]
    if renders:
        lines += ["## A trained cheetah", ""]
        for name, alt in renders:
            lines += [f"![{alt}](results/{name}.png)", ""]
        lines += [
            "Not regenerated by the command above (they need the runs' checkpoints, which are not "
            "committed); how they were made is in docs/results/strip.md.",
            "",
        ]
    discussion = out / "results" / "discussion.md"
    if discussion.is_file():
        lines += [discussion.read_text().rstrip(), ""]
    path = out / "RESULTS.md"
    path.write_text("\n".join(lines))
    return path


def main(argv: Sequence[str] | None = None) -> int:
    """The command line; returns the exit status."""
    parser = argparse.ArgumentParser(
        prog="python -m torchrl_select.analysis.results", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--runs", default="docs/runs", help="one directory per study")
    parser.add_argument("--out", default="docs", help="where RESULTS.md and results/ go")
    parser.add_argument("--reps", type=int, default=10_000, help="bootstrap replicates")
    parser.add_argument("--seed", type=int, default=0, help="bootstrap seed")
    args = parser.parse_args(argv)
    try:
        path = write_results(args.runs, args.out, reps=args.reps, seed=args.seed)
    except (FileNotFoundError, NoUsableRunsError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
