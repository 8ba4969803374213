"""``docs/RESULTS.md``: each pre-registered study's section (:mod:`.confirm`), then every other
study analysed and the report's :data:`CLAIMS` tested, in the words of ``template.md``."""

import json
import math
import os
import runpy
import sys
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .confirm import DESIGN, PREREGISTRATION, confirmatory_section
from .report import format_poi, markdown_table, read_template, write_sweep
from .runs import group_runs, load_runs, load_yaml
from .stratified import stratified_section
from .sweep import Analysis, Comparison, NoUsableRunsError, analyse, compare

SCORES = {"auc": "area under the curve", "final": "return", "batch_median": "median batch |reward|"}
RENDERS = (("strip", "rendered frames"), ("stages", "the policy during training"))
CLAIMS_HEADER = ["claim", "context", "score per seed", "seeds (A, B)", "P(A > B) [95% CI]",
                 "rank test p", "same seed: A > B", "verdict"]  # fmt: skip


@dataclass(frozen=True)
class Claim:
    """Arm ``higher`` (as in ``run.json``) beats ``lower`` on ``metric``, or equals it."""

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


class ClaimTest(NamedTuple):
    """A claim tested in one context (``DDPG, HalfCheetah-v5``), with :func:`verdict`'s output."""

    claim: Claim
    context: str
    comparison: Comparison
    p_value: float | None
    verdict: str


def verdict(claim: Claim, c: Comparison, level: float = 0.05) -> tuple[float | None, str]:
    """``(p, verdict)``: *holds*/*reversed* (*differs*) when P(A > B)'s interval excludes 0.5
    and the rank test rejects 0.5; *too few seeds* when no outcome of so few could pass."""
    rejects = lambda p: p <= level * (1 + 1e-9)  # noqa: E731 (1/20 passes at 0.05, rounded)
    if c.poi is None or c.test is None:
        return None, "too few seeds"
    equal = claim.expect == "equal"
    p = min(1.0, 2 * min(c.test.p_greater, c.test.p_less)) if equal else c.test.p_greater
    if not rejects((1 + equal) / math.comb(sum(c.n), c.n[0])):  # the smallest p of one split
        return p, "too few seeds"
    _, low, high = c.poi
    if equal:
        return p, "differs" if not low <= 0.5 <= high and rejects(p) else "no difference detected"
    if low > 0.5 and rejects(c.test.p_greater):
        return p, "holds"
    return p, "reversed" if high < 0.5 and rejects(c.test.p_less) else "undecided"


def evaluate_claims(analysis: Analysis, claims: tuple[Claim, ...] = CLAIMS) -> list[ClaimTest]:
    """One :class:`ClaimTest` per claim and context where both of its arms ran."""
    contexts: dict[tuple[str, str], dict] = {}
    for s in analysis.summaries:
        contexts.setdefault(s.group.key[:2], {})[s.group.key[2]] = s
    tests, settings = [], analysis.settings
    for (algorithm, env), arms in contexts.items():
        for claim in (c for c in claims if c.higher in arms and c.lower in arms):
            c = compare(arms[claim.higher], arms[claim.lower], claim.metric, settings)
            p, found = verdict(claim, c, 1 - settings.confidence)
            tests.append(ClaimTest(claim, f"{algorithm.upper()}, {env}", c, p, found))
    return tests


def _what_ran(studies: dict[str, tuple], out: Path) -> list[str]:
    """The runs of every study (``name: (root, groups, skipped runs)``), its host CPUs, its
    command and skipped runs, and the machines."""
    rows, lines, machines = [], [], {}
    for name, (root, groups, skipped) in studies.items():
        for g in groups:
            walls = [
                w for r in g.runs if isinstance(w := r.finished.get("wall_time_s"), int | float)
            ]
            seeds = ", ".join(sorted((str(r.seed) for r in g.runs), key=str))
            wall = f"{np.median(walls) / 60:.0f} min" if walls else "-"
            frames = min(int(r.frames[-1]) for r in g.runs)  # the range every seed covers
            cpus = Counter(r.record["machine"].get("cpu") or "not recorded" for r in g.runs)
            hosts = ", ".join(f"{cpu} ({n})" for cpu, n in sorted(cpus.items()))
            rows.append([name, g.label, seeds, f"{frames:,}", wall, hosts])
            for r in g.runs:  # a machine and its software, whatever code they ran
                if r.record["machine"].get("cpu") is not None:
                    software = {**r.record["software"], "code": None}
                    key = json.dumps([r.record["machine"], software])
                    machines.setdefault(key, Counter())[name] += 1
        skipped = ", ".join(f"`{os.path.relpath(s.path, out)}`" for s in skipped) or "none"
        overrides = load_yaml(root / "multirun.yaml").get("hydra", {}).get("overrides", {})
        words = (overrides.get("task") or []) + (overrides.get("hydra") or [])
        if words := [w for w in words if w != "hydra.mode=MULTIRUN"]:
            lines += [f"{name}: `python examples/ddpg_halfcheetah.py -m {' '.join(words)}`", ""]
        lines += [f"{name} skipped runs (unfinished or unusable): {skipped}", ""]
    for text, per_study in machines.items():
        machine, software = json.loads(text)
        pkgs = ", ".join(f"{k} {v}" for k, v in (software["packages"] or {}).items() if v)
        where = f"{machine['cpu']} ({machine['cpu_count']} cores), {machine['platform']}"
        n, of = sum(per_study.values()), ", ".join(f"{k} {n}" for k, n in sorted(per_study.items()))
        runs = f"{n} run{'s' * (n != 1)}: {where}, Python {software['python']}; {pkgs} ({of})."
        lines += [f"Machine of {runs}", ""]
    header = ["study", "group", "seeds", "frames", "wall time per run (median)", "host CPU (runs)"]
    note = "A resumed run's wall time is its last leg's (`finished.json`)."
    return [markdown_table(header, rows), "", note, "", *lines]


def write_results(
    runs: Path | str = "docs/runs", out: Path | str = "docs", *, reps: int = 10_000,
    curve_reps: int = 2_000, seed: int = 0,
) -> Path:  # fmt: skip
    """Analyses every study below ``runs`` into ``<out>/results/``; writes ``<out>/RESULTS.md``."""
    runs, results = Path(runs), Path(out) / "results"
    template = read_template(results / "template.md")
    blocks: dict[str, list[str]] = {"confirmatory": [], "claims": [], "studies": []}
    studies = {}
    for study in sorted(p for p in runs.iterdir() if (p / "multirun.yaml").is_file()):
        if (study / PREREGISTRATION).is_file():  # its own pre-registered analysis, only
            design = load_yaml(study / DESIGN) if (study / DESIGN).is_file() else {}
            section = stratified_section if "algorithms" in design else confirmatory_section
            loaded, skipped = found = load_runs(study)
            blocks["confirmatory"] += section(study, results / study.name, reps=reps, seed=seed,
                                              loaded=found)  # fmt: skip
            studies[study.name] = study, group_runs(loaded), skipped
            continue
        try:
            a = analyse(study, reps=reps, curve_reps=curve_reps, seed=seed)
            studies[study.name] = study, [s.group for s in a.summaries], a.skipped
        except NoUsableRunsError as err:
            print(f"skipped study {study.name}: {err}", file=sys.stderr)
            continue
        files = write_sweep(a, results / study.name)
        episodes = {str(r.info.get("eval_episodes")) for s in a.summaries for r in s.group.runs}
        histogram = f"![batch |reward|](results/{study.name}/batch_reward_hist.png)\n\n"
        rows = []  # the claims; the rank-test cell names the test that ran
        for t in evaluate_claims(a):
            c, where = t.comparison, ""
            if c.frames is not None:
                where = " at frame {1:,}" if c.metric == "final" else ", frames {0:,}-{1:,}"
            p = "-" if t.p_value is None else f"{t.p_value:.3f} ({c.test.method})"
            wins = "{}/{}".format(*c.same_seed_wins) if c.same_seed_wins else "-"
            rows.append([f"{t.claim.text} (A={t.claim.higher}, B={t.claim.lower})", t.context,
                         SCORES[c.metric] + where.format(*c.frames or ()), "{}, {}".format(*c.n),
                         format_poi(c), p, wins, t.verdict])  # fmt: skip
        blocks["claims"] += [f"### {study.name}", "", markdown_table(CLAIMS_HEADER, rows), ""]
        blocks["studies"].append(template["study"].substitute(
            name=study.name, episodes="/".join(sorted(episodes)),
            table=files["table.md"].read_text().strip(),
            histogram=histogram if "batch_reward_hist.png" in files else ""))  # fmt: skip
    if not studies:
        raise NoUsableRunsError(f"no study below {runs} has a finished run")
    found = [(n, alt) for n, alt in RENDERS if (results / f"{n}.png").is_file()]
    images = "\n".join(f"![{alt}](results/{n}.png)\n" for n, alt in found)
    blocks["renders"] = [template["renders"].substitute(images=images)] if images else []
    discussion = results / "discussion.md"
    blocks["discussion"] = [discussion.read_text().rstrip()] if discussion.is_file() else []
    blocks["what_ran"] = _what_ran(studies, Path(out))
    text = template["page"].substitute({k: "\n".join(v) for k, v in blocks.items()}, runs=runs)
    (Path(out) / "RESULTS.md").write_text(text)
    return Path(out) / "RESULTS.md"


if __name__ == "__main__":  # the old spelling: python -m torchrl_select.analysis.results
    sys.argv.insert(1, "results")
    runpy.run_module("torchrl_select.analysis", run_name="__main__")
