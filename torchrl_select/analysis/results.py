"""``docs/RESULTS.md`` from the committed runs: ``python -m torchrl_select.analysis results``.

A pre-registered study (one holding ``PREREGISTRATION.md``) gets only its own section, on top,
from :mod:`.confirm`. Every other study (a directory with ``multirun.yaml``) is analysed into
``<out>/results/<study>/`` and each of the report's :data:`CLAIMS` is tested wherever its two
arms ran side by side, with :func:`.sweep.compare` (the group table's comparison too). The
page's fixed prose is ``<out>/results/template.md``; it ends with ``discussion.md``.
"""

import json
import math
import sys
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from string import Template

import numpy as np
import yaml

from .confirm import confirmatory_section, is_confirmatory
from .model import Analysis, Comparison
from .report import format_poi, markdown_table, relative, write_sweep
from .sweep import NoUsableRunsError, analyse, compare

SCORES = {"auc": "area under the curve", "final": "return", "batch_median": "median batch |reward|"}
RENDERS = (("strip", "rendered frames"), ("stages", "the policy during training"))


@dataclass(frozen=True)
class Claim:
    """Arm ``higher`` scores above arm ``lower`` on ``metric`` (a key of :data:`SCORES`); with
    ``expect="equal"``, they do not differ. Arms as in ``run.json`` (``topk2``: top-k, T=2)."""

    text: str
    higher: str
    lower: str
    metric: str
    expect: str = "higher"


#: The report's claims (§4, Figs. 4-6).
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
    """A claim tested in one context (``DDPG, HalfCheetah-v5``)."""

    claim: Claim
    context: str
    comparison: Comparison
    level: float = 0.05

    @property
    def p_value(self) -> float | None:
        """The rank test's p in the claim's direction (two-sided for ``equal``)."""
        if (test := self.comparison.test) is None:
            return None
        if self.claim.expect == "equal":
            return min(1.0, 2 * min(test.p_greater, test.p_less))
        return test.p_greater

    @property
    def verdict(self) -> str:
        """``holds``/``reversed`` (``differs`` for ``equal``) when the interval of P(A > B)
        excludes 0.5 *and* the rank test rejects 0.5 at ``level``; else ``undecided`` (``no
        difference detected``); ``too few seeds`` when no outcome of so few could pass."""
        c = self.comparison
        smallest = (2 if self.claim.expect == "equal" else 1) / math.comb(sum(c.n), c.n[0])
        if c.poi is None or c.test is None or not self._rejects(smallest):
            return "too few seeds"
        _, low, high = c.poi
        if self.claim.expect == "equal":
            differs = not low <= 0.5 <= high and self._rejects(self.p_value)
            return "differs" if differs else "no difference detected"
        if low > 0.5 and self._rejects(c.test.p_greater):
            return "holds"
        if high < 0.5 and self._rejects(c.test.p_less):
            return "reversed"
        return "undecided"

    def _rejects(self, p: float) -> bool:
        return p <= self.level * (1 + 1e-9)  # 1/20 must pass at 0.05 despite rounding


def evaluate_claims(analysis: Analysis, claims: Sequence[Claim] = CLAIMS) -> list[ClaimTest]:
    """One :class:`ClaimTest` per claim and context where both of its arms ran."""
    contexts: dict[tuple[str, str], dict] = {}
    for s in analysis.summaries:
        contexts.setdefault(s.group.key[:2], {})[s.group.arm] = s
    tests, settings = [], analysis.settings
    for (algorithm, env), arms in contexts.items():
        for claim in claims:
            if claim.higher in arms and claim.lower in arms:
                c = compare(arms[claim.higher], arms[claim.lower], claim.metric, settings)
                context = f"{algorithm.upper()}, {env}"
                tests.append(ClaimTest(claim, context, c, 1 - settings.confidence))
    return tests


def claims_table(tests: list[ClaimTest]) -> str:
    """The claims as a markdown table; the rank-test cell names the test that ran."""
    rows = []
    for t in tests:
        c, where = t.comparison, ""
        if c.frames is not None:
            where = " at frame {1:,}" if c.metric == "final" else ", frames {0:,}-{1:,}"
        p = "-" if t.p_value is None else f"{t.p_value:.3f} ({c.test.method})"
        wins = "{}/{}".format(*c.same_seed_wins) if c.same_seed_wins else "-"
        rows.append([f"{t.claim.text} (A={t.claim.higher}, B={t.claim.lower})", t.context,
                     SCORES[c.metric] + where.format(*c.frames or ()), "{}, {}".format(*c.n),
                     format_poi(c), p, wins, t.verdict])  # fmt: skip
    header = ["claim", "context", "score per seed", "seeds (A, B)", "P(A > B) [95% CI]",
              "rank test p", "same seed: A > B", "verdict"]  # fmt: skip
    return markdown_table(header, rows)


def _sweep_command(study: Path) -> str | None:
    hydra = (yaml.safe_load((study / "multirun.yaml").read_text()) or {}).get("hydra", {})
    overrides = hydra.get("overrides", {})
    words = (overrides.get("task") or []) + [
        o for o in overrides.get("hydra") or [] if o != "hydra.mode=MULTIRUN"
    ]
    return "python examples/ddpg_halfcheetah.py -m " + " ".join(words) if words else None


def _what_ran(studies: dict[str, Analysis], out: Path) -> list[str]:
    """The runs of every study, its command, its skipped runs, and the machines."""
    rows, lines, machines = [], [], Counter()
    for name, analysis in studies.items():
        for s in analysis.summaries:
            walls = [r.finished.get("wall_time_s") for r in s.group.runs]
            walls = [w for w in walls if isinstance(w, int | float)]
            seeds = ", ".join(sorted((str(r.seed) for r in s.group.runs), key=str))
            wall = f"{np.median(walls) / 60:.0f} min" if walls else "-"
            rows.append([name, s.group.label, seeds, f"{int(s.frames[-1]):,}", wall])
            for r in s.group.runs:  # a machine and its software, whatever code they ran
                if r.record["machine"].get("cpu") is not None:
                    software = {**r.record["software"], "code": None}
                    machines[json.dumps([r.record["machine"], software])] += 1
        if command := _sweep_command(analysis.root):
            lines += [f"{name}: `{command}`", ""]
        skipped = ", ".join(f"`{relative(s.path, out)}`" for s in analysis.skipped) or "none"
        lines += [f"{name} skipped runs (unfinished or unusable): {skipped}", ""]
    for text, n in machines.items():
        machine, software = json.loads(text)
        pkgs = ", ".join(f"{k} {v}" for k, v in (software["packages"] or {}).items() if v)
        where = f"{machine['cpu']} ({machine['cpu_count']} cores), {machine['platform']}"
        runs = f"{n} run{'s' * (n != 1)}"
        lines += [f"Machine of {runs}: {where}, Python {software['python']}; {pkgs}.", ""]
    header = ["study", "group", "seeds", "frames", "wall time per run (median)"]
    return [markdown_table(header, rows), "", *lines]


def _study_section(name: str, analysis: Analysis, files: dict[str, Path]) -> list[str]:
    rel = Path("results") / name
    episodes = {str(r.info.get("eval_episodes")) for s in analysis.summaries for r in s.group.runs}
    lines = [f"## {name}: learning curves and table", "",
             f"![learning curves]({rel}/learning_curves.png)", "",
             f"IQM of the noise-free eval return ({'/'.join(sorted(episodes))} episodes per "
             "evaluation) across seeds, with a 95% bootstrap band.", "",
             files["table.md"].read_text().strip(), ""]  # fmt: skip
    if "batch_reward_hist.png" in files:
        lines += [f"![batch |reward|]({rel}/batch_reward_hist.png)", ""]
    return lines + [f"Details and definitions: [{rel}/summary.md]({rel}/summary.md).", ""]


def _renders(out: Path) -> list[str]:
    found = [
        f"![{a}](results/{n}.png)\n" for n, a in RENDERS if (out / f"results/{n}.png").is_file()
    ]
    if not found:
        return []
    return ["## A trained cheetah", "", *found,
            "Not regenerated by the command above (they need the runs' checkpoints, which are "
            "not committed); how they were made is in docs/results/strip.md.", ""]  # fmt: skip


def write_results(
    runs: Path | str = "docs/runs", out: Path | str = "docs", *, reps: int = 10_000,
    curve_reps: int = 2_000, seed: int = 0,
) -> Path:  # fmt: skip
    """Analyses every study below ``runs`` into ``<out>/results/``; writes ``<out>/RESULTS.md``.

    Raises:
        FileNotFoundError: without ``<out>/results/template.md``.
        NoUsableRunsError: when no study has a finished run.
    """
    runs, out = Path(runs), Path(out)
    template = Template((out / "results" / "template.md").read_text())
    blocks: dict[str, list[str]] = {"confirmatory": [], "claims": [], "studies": []}
    studies = {}
    for study in sorted(p for p in runs.iterdir() if (p / "multirun.yaml").is_file()):
        target = out / "results" / study.name
        if is_confirmatory(study):  # its own pre-registered analysis, nothing else
            blocks["confirmatory"] += confirmatory_section(study, target, reps=reps, seed=seed)
            continue
        try:
            analysis = analyse(study, reps=reps, curve_reps=curve_reps, seed=seed)
        except NoUsableRunsError as err:
            print(f"skipped study {study.name}: {err}", file=sys.stderr)
            continue
        studies[study.name] = analysis
        blocks["claims"] += [f"### {study.name}", "", claims_table(evaluate_claims(analysis)), ""]
        blocks["studies"] += _study_section(study.name, analysis, write_sweep(analysis, target))
    if not studies and not blocks["confirmatory"]:
        raise NoUsableRunsError(f"no study below {runs} has a finished run")
    discussion = out / "results" / "discussion.md"
    blocks |= {"what_ran": _what_ran(studies, out), "renders": _renders(out)}
    blocks["discussion"] = [discussion.read_text().rstrip()] if discussion.is_file() else []
    text = template.substitute({k: "\n".join(v) for k, v in blocks.items()}, runs=runs)
    (out / "RESULTS.md").write_text(text)
    return out / "RESULTS.md"


if __name__ == "__main__":  # the old spelling: python -m torchrl_select.analysis.results
    from .cli import main

    sys.exit(main(["results", *sys.argv[1:]]))
