"""The pre-registered analysis of a study holding ``PREREGISTRATION.md`` (figures in
``design.yaml``): :func:`confirmatory_section` shows no more than the stage its runs reached.
What every pre-registered study shares is here; :mod:`.stratified` adds the study across cells."""

import dataclasses
from collections.abc import Callable, Hashable
from pathlib import Path

import numpy as np
from scipy import stats

from . import stats as ours
from . import stopping
from .report import markdown_table, plot_learning_curves, read_template
from .runs import Group, Run, load_runs, load_yaml
from .sweep import Comparison, Settings, summarise_group

PREREGISTRATION, DESIGN = "PREREGISTRATION.md", "design.yaml"
SCORES = (("area under the curve (primary)", "area"), ("return at the budget", "return"))
INTERIM = ("**stopped for efficacy**.", "not stopped for efficacy; the futility rule (mean "
           "difference ≤ 0, non-binding) was met.", "not stopped for efficacy; the futility rule "
           "(mean difference ≤ 0) was not met.")  # fmt: skip
OTHER_WAY = " The estimate points the other way; that is an effect size, not a verdict."


@dataclasses.dataclass(frozen=True)
class StudyDesign:
    """What a pre-registered design (``design.yaml``) names, whatever its kind: the two arms."""

    higher: str = "topk2"  # arm A: the sampler preset claimed to learn faster
    lower: str = "uniform"  # arm B

    @classmethod
    def load(cls, path: Path | str) -> "StudyDesign":
        """Reads ``design.yaml``; an unknown key is an error naming the allowed ones."""
        raw, allowed = load_yaml(Path(path)), {f.name for f in dataclasses.fields(cls)}
        if unknown := sorted(set(raw) - allowed):
            raise ValueError(f"{path}: unknown key(s) {unknown}; allowed: {sorted(allowed)}.")
        if isinstance(raw.get("seeds"), dict):  # {start: 100, stop: 134}
            raw["seeds"] = range(raw["seeds"]["start"], raw["seeds"]["stop"])
        return cls(**{k: tuple(v) if isinstance(getattr(cls, k), tuple) else v
                      for k, v in raw.items()})  # fmt: skip

    @property
    def arms(self) -> tuple[str, str]:
        return self.higher, self.lower

    @property
    def keys(self) -> list[Hashable]:  # what :func:`study_runs` files the runs under
        return list(self.arms)

    @property
    def n_jobs(self) -> int:
        return len(self.keys) * len(self.seeds)

    def key_of(self, run: Run) -> Hashable:
        return run.info.get("arm")


@dataclasses.dataclass(frozen=True)
class Design(StudyDesign):
    """The pre-registered design of a study of two arms. Defaults are the confirm_study's."""

    seeds: tuple[int, ...] = tuple(range(100, 134))  # in the order the jobs run
    interim_seeds: int = 17
    interim_p: float = 0.0056  # stop for efficacy below this at the interim look
    final_alpha: float = 0.045
    assumed_poi: float = 0.68  # P(A > B) the study was sized for
    area_frames: tuple[int, int] = (10_000, 200_000)
    threshold: float = 4800.0  # secondary: frames to this return

    def stage(self, finished: dict[str, set[int]]) -> int:
        """How many seeds, counted in run order from the first, have finished in both arms."""
        done = [all(s in finished.get(arm, ()) for arm in self.arms) for s in self.seeds]
        return done.index(False) if False in done else len(done)


def study_runs(study_dir: Path, kind: type, loaded: tuple | None = None) -> tuple:
    """``(design, {design key: {seed: run}}, how many runs are unusable)`` of the study's
    ``kind`` of design, from ``loaded`` (:func:`~.runs.load_runs`, read here if not given)."""
    design = kind.load(study_dir / DESIGN)
    loaded, skipped = loaded or load_runs(study_dir)
    runs: dict[Hashable, dict[int, Run]] = {key: {} for key in design.keys}
    for run in loaded:
        if (key := design.key_of(run)) in runs and run.seed in design.seeds:
            runs[key][run.seed] = run
    return design, runs, len(skipped)


def sayer(study_dir: Path, out: Path, kind: str, design: StudyDesign, runs: dict, n_skipped: int,
          **values: object) -> Callable[..., list[str]]:  # fmt: skip
    """``say(*names, **more)``: the lines of the ``{kind}-NAME`` snippets of out/../template.md,
    filled with the design, what every study shows, ``values`` and ``more``."""
    snippets = read_template(out.parent / "template.md")
    runs_md = (study_dir / "RUNS.md").read_text() if (study_dir / "RUNS.md").is_file() else ""
    common = {**dataclasses.asdict(design), "study": study_dir.name, "n_seeds": len(design.seeds),
              "first_seed": design.seeds[0], "last_seed": design.seeds[-1],
              "area_start": f"{design.area_frames[0]:,}", "area_stop": f"{design.area_frames[1]:,}",
              "n_done": sum(map(len, runs.values())), "n_all": design.n_jobs,
              "unusable": f"; {n_skipped} run(s) unusable." if n_skipped else ".",
              "reruns": runs_md.partition("## Reruns")[2].split("\n## ")[0].strip() or "(none)",
              **values}  # fmt: skip

    def say(*names: str, **more: object) -> list[str]:
        texts = (snippets[f"{kind}-{name}"].substitute(common, **more) for name in names)
        return [line for text in texts for line in text.split("\n")]

    return say


def area(run: Run, frames: tuple[int, int]) -> float:
    """The run's normalised area under its eval curve over ``frames``, which it must cover."""
    keep = (run.frames >= frames[0]) & (run.frames <= frames[1])
    got = run.frames[keep]
    if len(got) < 2 or got[0] != frames[0] or got[-1] != frames[1]:
        raise ValueError(f"{run.path}: eval frames do not cover {frames[0]:,}-{frames[1]:,}.")
    return ours.normalised_auc(got, run.returns[keep])


def plot_groups(groups: list[Group], threshold: float | None, out: Path) -> None:
    """``out/learning_curves.png`` of ``groups`` (bands of 200 replicates)."""
    summaries = [summarise_group(group, threshold, Settings(reps=200)) for group in groups]
    out.mkdir(parents=True, exist_ok=True)
    plot_learning_curves(summaries, out / "learning_curves.png")


def format_p(p: float, four_below: float = 0.01) -> str:
    """``p`` as shown: 1.0e-04 below 0.001, four decimals below ``four_below``, else three."""
    if p < 0.001:
        return f"{p:.1e}"
    return f"{p:.4f}" if p < four_below else f"{p:.3f}"


def compare(a: np.ndarray, b: np.ndarray, *, reps: int = 10_000, seed: int = 0) -> Comparison:
    """The pre-registered figures of A (``a``) against B (``b``), one score per seed: P(A > B)
    (95 % bootstrap), the one-sided rank test, and Welch's mean difference (95 %) and p."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    ci = stats.ttest_ind(a, b, equal_var=False).confidence_interval(0.95)
    welch_p = stats.ttest_ind(a, b, equal_var=False, alternative="greater").pvalue
    poi = ours.probability_of_improvement_ci(a, b, reps=reps, rng=seed)
    rank = ours.probability_of_improvement_test(a, b, rng=0)
    welch = float(a.mean() - b.mean()), float(ci.low), float(ci.high), float(welch_p)
    return Comparison("", (len(a), len(b)), None, poi, rank, welch=welch)


def effect(c: Comparison) -> tuple[str, str]:
    """P(A > B) and the mean difference of :func:`compare`, each with its interval, as shown."""
    (poi, low, high), (difference, d_low, d_high, _) = c.poi, c.welch
    return f"{poi:.2f} [{low:.2f}, {high:.2f}]", f"{difference:+.0f} [{d_low:+.0f}, {d_high:+.0f}]"


def simulate_design(
    design: Design, n: int, poi: float, *, spread_ratio: float = 1.0, replicates: int = 20_000,
    rng: np.random.Generator | int | None = None,
) -> dict[str, float]:  # fmt: skip
    """Rejection rates at ``n`` seeds per arm, by simulation: normal arms, A's spread
    ``spread_ratio`` times B's, A shifted to P(A > B) = ``poi``; interim look at ``n // 2``."""
    rng = np.random.default_rng(rng)
    b = rng.normal(0.0, 1.0, size=(replicates, n))
    a = rng.normal(np.hypot(spread_ratio, 1.0) * stats.norm.ppf(poi), spread_ratio, b.shape)
    p = lambda x, y: stats.mannwhitneyu(x, y, alternative="greater", method="exact", axis=1).pvalue  # noqa: E731
    interim = p(a[:, : n // 2], b[:, : n // 2]) < design.interim_p
    final = p(a, b) <= design.final_alpha
    futile = a[:, : n // 2].mean(1) - b[:, : n // 2].mean(1) <= 0
    return {"reject": float(np.mean(interim | final)), "stop_at_interim": float(np.mean(interim)),
            "reject_if_futility_binding": float(np.mean(interim | (final & ~futile)))}  # fmt: skip


def _scores(runs: dict[str, dict[int, Run]], seeds: list[int], design: Design) -> dict:
    out, budget = {}, design.area_frames[1]
    for arm in design.arms:
        chosen = [runs[arm][s] for s in seeds]
        reached = [ours.frames_to_threshold(r.frames, r.returns, design.threshold) for r in chosen]
        out[arm] = {
            "area": np.array([area(r, design.area_frames) for r in chosen]),
            "return": np.array([np.interp(budget, r.frames, r.returns) for r in chosen]),
            # never reached: +inf, censored (all such runs tie, below every run that reached it)
            "frames_to": np.array([np.inf if f is None else f for f in reached], dtype=float),
        }
    return out


def interim_areas(study_dir: Path | str) -> tuple[np.ndarray, np.ndarray]:
    """The primary score (area) of arms A and B over the interim look's seeds, in seed order."""
    design, runs, _ = study_runs(Path(study_dir), Design)
    seeds = list(design.seeds[: design.interim_seeds])
    if missing := [(arm, s) for arm in design.arms for s in seeds if s not in runs[arm]]:
        raise ValueError(f"{study_dir}: the interim look's runs are not all in: missing {missing}.")
    return tuple(arm["area"] for arm in _scores(runs, seeds, design).values())


def confirmatory_section(
    study_dir: Path, out: Path, *, reps: int = 10_000, seed: int = 0, loaded: tuple | None = None
) -> list[str]:
    """The section's lines at its runs' stage, in the ``confirm-*`` words of out/../template.md."""
    design, runs, n_skipped = study_runs(study_dir, Design, loaded)
    k = design.stage({arm: set(r) for arm, r in runs.items()})
    say = sayer(study_dir, out, "confirm", design, runs, n_skipped, k=k,
                interim_last=design.seeds[design.interim_seeds - 1])  # fmt: skip
    if k < design.interim_seeds:
        return say("header", "before-interim", "reruns")
    first = list(design.seeds[: design.interim_seeds])
    early = [arm["area"] for arm in _scores(runs, first, design).values()]
    c = compare(*early, reps=reps, seed=seed)
    stopped, difference = c.test.p_greater < design.interim_p, c.welch[0]
    outcome = INTERIM[0 if stopped else 1 if difference <= 0 else 2]
    lines = say("header", "interim", p=format_p(c.test.p_greater), method=c.test.method,
                poi=f"{c.poi[0]:.2f}", difference=f"{difference:+.0f}",
                outcome=outcome)  # fmt: skip
    if not stopped and k < len(design.seeds):
        return lines + say("before-final", "reruns")
    tested = first if stopped else list(design.seeds)
    scores = _scores(runs, tested, design)
    c = compare(*(scores[arm]["area"] for arm in design.arms), reps=reps, seed=seed)
    power = simulate_design(design, len(design.seeds), design.assumed_poi, rng=0)["reject"]
    plot_groups([Group(runs[arm][tested[0]].key, [runs[arm][s] for s in tested], arm)
                 for arm in design.arms], design.threshold, out)  # fmt: skip
    holds = stopped or c.test.p_greater <= design.final_alpha
    claim = f"{design.higher} learns faster than {design.lower}"
    poi, difference = effect(c)
    lines += say("verdict", p=format_p(c.test.p_greater), method=c.test.method, n=len(tested),
                 poi=poi, verdict="holds" if holds else "not shown", difference=difference,
                 claim=claim if holds else f"The pre-registered test does not show that {claim}",
                 needed=f"< {design.interim_p}" if stopped else f"≤ {design.final_alpha}",
                 other_way=OTHER_WAY if not holds and c.welch[0] < 0 else "")  # fmt: skip
    if stopped:  # the stop's margin and the simulated inflation
        m = stopping.margin(*early, design.interim_p)
        rows = stopping.inflation(*early, level=design.interim_p, assumed_poi=design.assumed_poi)
        edge = (": the study stopped at the smallest U that could stop it" if m.u <= m.u_stop
                else f"; the observed U lies {m.u - m.u_stop:g} above it")  # fmt: skip
        lines += say("stop", u=f"{m.u:g}", pairs=str(m.pairs), u_stop=str(m.u_stop),
                     p_stop=f"{m.p_stop:.5f}", u_below=str(m.u_stop - 1),
                     p_below=f"{m.p_below:.5f}", edge=edge, poi_stop=f"{m.u_stop / m.pairs:.3f}",
                     sd_higher=f"{np.std(early[0], ddof=1):.0f}",
                     sd_lower=f"{np.std(early[1], ddof=1):.0f}",
                     replicates=f"{stopping.REPLICATES:,}",
                     inflation=stopping.inflation_table(rows))  # fmt: skip
    (a, b), rows = scores.values(), []
    for name, key in SCORES:
        c = compare(a[key], b[key], reps=reps, seed=seed)
        rows.append([name, f"{np.median(a[key]):.0f} / {np.median(b[key]):.0f}", *effect(c)[::-1],
                     f"{format_p(c.test.p_greater)} ({c.test.method})",
                     format_p(c.welch[3])])  # fmt: skip
    fa, fb = a["frames_to"], b["frames_to"]
    fastest = -fa, -fb  # fewer frames is better; +inf (never reached) ties below all
    rank = ours.probability_of_improvement_test(*fastest, rng=0)
    rows.append([
        f"frames to {design.threshold:g} (reached: {np.isfinite(fa).sum()}/{len(fa)}, "
        f"{np.isfinite(fb).sum()}/{len(fb)})",
        " / ".join(f"{np.median(f):,.0f}" if np.isfinite(np.median(f)) else "not reached"
                   for f in (fa, fb)),
        "- (censored)", f"{ours.probability_of_improvement(*fastest):.2f}",
        f"{format_p(rank.p_greater)} ({rank.method})", "-",
    ])  # fmt: skip
    table = markdown_table(["score", f"median {design.higher} / {design.lower}",
                            "mean difference [95% CI, Welch]", "P(A > B) [95% bootstrap CI]",
                            "rank test p (one-sided)", "Welch t p (one-sided)"], rows)  # fmt: skip
    return lines + say("final", "reruns", table=table, power=f"{power:.2f}")
