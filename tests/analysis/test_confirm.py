"""The confirmatory study's pre-registered analysis, on fabricated runs with known answers.

Each fabricated run's eval curve is a constant after 10,000 frames, so its area under the
curve is that constant and every expected p-value can be computed independently with scipy.
"""

from __future__ import annotations

import itertools
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _tiny import ROOT, compose
from scipy import stats
from test_analysis import write_run

import torchrl_select.training  # noqa: F401  (registers the config schema)
from torchrl_select.analysis.confirm import (
    Design,
    compare,
    confirmatory_section,
    simulate_design,
)
from torchrl_select.analysis.results import write_results
from torchrl_select.analysis.stopping import (
    inflation,
    margin,
    simulate_stopped,
    u_tail,
)

STUDY = ROOT / "docs" / "runs" / "confirm_study"
FRAMES = list(range(10_000, 200_001, 10_000))
DESIGN = Design.load(STUDY / "design.yaml")


def fabricate(root: Path, areas: dict[str, dict[int, float]]) -> Path:
    """A committed-study-shaped directory: one run per (arm, seed) whose area is given."""
    for job, (arm, seed, area) in enumerate(
        (arm, seed, area) for arm, per_seed in areas.items() for seed, area in per_seed.items()
    ):
        returns = [area] * len(FRAMES)
        write_run(root / str(job), seed=seed, sampler=arm, frames=FRAMES, returns=returns,
                  env_name="HalfCheetah-v5")  # fmt: skip
    (root / "multirun.yaml").write_text("hydra: {}\n")
    for name in ("PREREGISTRATION.md", "design.yaml", "RUNS.md"):
        shutil.copy(STUDY / name, root / name)
    return root


def _areas(n: int, lead: float, rng: int = 0) -> dict[str, dict[int, float]]:
    g = np.random.default_rng(rng)
    seeds = DESIGN.seeds[:n]
    return {
        "uniform": {s: float(v) for s, v in zip(seeds, g.normal(1500, 400, n), strict=True)},
        "topk2": {s: float(v) for s, v in zip(seeds, g.normal(1500 + lead, 400, n), strict=True)},
    }


def _section(tmp_path: Path, areas) -> str:
    study = fabricate(tmp_path / "confirm_study", areas)
    shutil.copy(ROOT / "docs" / "results" / "template.md", tmp_path)  # the section's words
    return "\n".join(confirmatory_section(study, tmp_path / "out", reps=500))


# --------------------------------------------------------------------------- the design


def test_design_file_states_the_preregistered_figures():
    text = (STUDY / "PREREGISTRATION.md").read_text()
    assert Design() == DESIGN  # the module's defaults are the confirm_study's
    assert (DESIGN.higher, DESIGN.lower) == ("topk2", "uniform")
    assert DESIGN.seeds == tuple(range(100, 134)) and "seeds 100–133" in text
    assert f"N = {len(DESIGN.seeds)} seeds per arm" in text
    assert f"seeds 100–116 ({DESIGN.interim_seeds} per arm)" in text
    assert f"p < {DESIGN.interim_p}" in text and f"α = {DESIGN.final_alpha}" in text
    assert f"P(A > B) = {DESIGN.assumed_poi}" in text and "return of 4800" in text


def test_design_matches_the_preset_that_runs_the_jobs():
    cfg = compose(["experiment=confirm_study"], hydra=True)
    assert set(cfg.hydra.sweeper.params.sampler.split(",")) == set(DESIGN.arms)
    assert f"range({DESIGN.seeds[0]},{DESIGN.seeds[-1] + 1})" == cfg.hydra.sweeper.params.seed
    assert cfg.collector.total_frames == DESIGN.area_frames[1]


def test_design_file_with_an_unknown_key_names_it(tmp_path):
    path = tmp_path / "design.yaml"
    path.write_text("higher: topk2\nalpha: 0.05\n")
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['alpha'\]; allowed: "):
        Design.load(path)


def test_stage_counts_seeds_finished_in_both_arms_in_run_order():
    both = set(DESIGN.seeds[:5])
    assert DESIGN.stage({"uniform": both, "topk2": both}) == 5
    # A later seed finishing early does not count before the seeds in front of it.
    assert DESIGN.stage({"uniform": both | {120}, "topk2": both - {102} | {120}}) == 2
    assert DESIGN.stage({"uniform": both}) == 0


# --------------------------------------------------------------------------- the test


def rank_test(a, b):
    """The pre-registered one-sided rank test's p, as :func:`compare` reports it."""
    return compare(a, b, reps=10).test.p_greater


def test_rank_test_is_scipys_exact_test_and_a_permutation_test_on_ties():
    rng = np.random.default_rng(1)
    a, b = rng.normal(0.5, 1, 17), rng.normal(0, 1, 17)
    exact = stats.mannwhitneyu(a, b, alternative="greater", method="exact").pvalue
    assert rank_test(a, b) == pytest.approx(exact, abs=1e-12)
    tied_a, tied_b = np.array([1.0, 2, 2, 3, 4]), np.array([0.0, 1, 2, 2, 2])
    p = rank_test(tied_a, tied_b)
    asymptotic = stats.mannwhitneyu(tied_a, tied_b, alternative="greater").pvalue
    print(f"tied: permutation p {p:.4f}, asymptotic {asymptotic:.4f}")
    assert 0 < p < 1 and p == pytest.approx(asymptotic, abs=0.06)


def test_compare_gives_the_welch_and_rank_figures_of_known_samples():
    a, b = np.array([3.0, 4, 5, 6, 7]), np.array([1.0, 2, 3, 4, 5])
    c = compare(a, b, reps=2000)
    difference, low, high, welch_p = c.welch
    assert difference == 2.0 and c.n == (5, 5)
    welch = stats.ttest_ind(a, b, equal_var=False)
    assert (low, high) == pytest.approx(tuple(welch.confidence_interval()))
    assert welch_p == pytest.approx(welch.pvalue / 2)  # one-sided, in the claimed direction
    assert c.poi[0] == pytest.approx((19 + 0.5 * 3) / 25)  # 19 wins, 3 ties of 25 pairs
    assert c.poi[1] <= c.poi[0] <= c.poi[2]


def test_simulation_holds_its_level_and_finds_the_preregistered_power():
    null = simulate_design(DESIGN, 34, 0.5, replicates=4000, rng=1)["reject"]
    power = simulate_design(DESIGN, 34, 0.68, replicates=4000, rng=1)["reject"]
    print(f"type-I {null:.3f}, power {power:.3f} at 34 per arm")
    assert null < 0.06 and 0.79 < power < 0.86  # power_simulation.txt: 0.044 and 0.826


# --------------------------------------------------------------------------- the stop


@pytest.mark.parametrize("m, n", [(1, 1), (2, 3), (4, 4), (5, 3)])
def test_u_tail_counts_every_split_of_the_ranks(m, n):
    counts = np.zeros(m * n + 1)
    for ranks in itertools.combinations(range(m + n), m):  # A's ranks among all m + n values
        counts[sum(ranks) - m * (m - 1) // 2] += 1  # U = rank sum - its minimum
    expected = counts[::-1].cumsum()[::-1] / counts.sum()
    assert u_tail(m, n) == pytest.approx(expected, abs=1e-15)


def _with_u(u: int, n: int = 17) -> tuple[np.ndarray, np.ndarray]:
    """n scores against n whose Mann-Whitney U is ``u``: A's i-th value beats ``k_i`` of B's."""
    k = np.full(n, u // n) + (np.arange(n) < u % n)
    return k - 0.5, np.arange(n, dtype=float)


def test_smallest_stopping_u_at_17_against_17_is_where_scipys_exact_p_drops_below_0_0056():
    tail = u_tail(17, 17)
    for u in (216, 217, 218, 219):
        a, b = _with_u(u)
        scipy_p = stats.mannwhitneyu(a, b, alternative="greater", method="exact")
        assert scipy_p.statistic == u and tail[u] == pytest.approx(scipy_p.pvalue, rel=1e-12)
    print(f"U=217: p {tail[217]:.5f}, U=218: p {tail[218]:.5f}")
    m = margin(*_with_u(220), DESIGN.interim_p)  # 218 is the smallest U that stops
    assert (m.u, m.u_stop, m.pairs) == (220, 218, 289) and m.p_below >= DESIGN.interim_p > m.p


def test_stopped_trials_overstate_a_small_effect_and_not_a_large_one():
    spreads, level = (1.0, 1.0), DESIGN.interim_p
    null = simulate_stopped(0.0, spreads, n=17, level=level, replicates=40_000, rng=1)
    small = simulate_stopped(0.3, spreads, n=17, level=level, replicates=40_000, rng=1)
    large = simulate_stopped(3.0, spreads, n=17, level=level, replicates=4_000, rng=1)
    print(
        f"stopped: {null.stopped} with no effect (mean difference "
        f"{null.reported_difference:.2f}); x{small.ratio:.2f} at 0.3 SD, x{large.ratio:.3f} "
        f"at 3 SD ({large.stop_rate:.3f} stop)"
    )
    assert 0.002 < null.stop_rate < 0.01 and null.reported_difference > 0.5
    assert null.reported_poi >= 218 / 289 and small.reported_poi >= 218 / 289
    assert small.ratio > 2 and large.stop_rate == 1.0 and large.ratio == pytest.approx(1, abs=0.02)
    again = simulate_stopped(0.3, spreads, n=17, level=level, replicates=40_000, rng=1)
    assert again == small  # seeded


def test_inflation_rows_run_from_no_effect_to_twice_the_observed_one():
    a, b = np.arange(17.0) + 5, np.arange(17.0)
    rows = inflation(a, b, level=DESIGN.interim_p, assumed_poi=0.68, replicates=2_000)
    labels = [label for label, _ in rows]
    assert labels[0] == "none" and labels[-1] == "2 × observed" and "observed" in labels
    assert [r.difference for _, r in rows] == sorted(r.difference for _, r in rows)
    assert dict(rows)["observed"].difference == pytest.approx(5.0)


def test_stopping_simulation_txt_is_what_its_script_prints():
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    script = STUDY / "stopping_simulation.py"
    out = subprocess.run([sys.executable, str(script)], env=env, capture_output=True, text=True,
                         check=True).stdout  # fmt: skip
    assert out == (STUDY / "stopping_simulation.txt").read_text()


# --------------------------------------------------------------------------- the section


def test_before_the_interim_look_the_section_shows_progress_and_nothing_else(tmp_path):
    text = _section(tmp_path, _areas(16, lead=2000))  # a huge effect, not yet looked at
    assert "32 of 68 jobs finished; seeds finished in both arms, counted in run order: 16" in text
    assert "No verdict yet" in text and "interim look comes once seeds 100–116" in text
    assert "p =" not in text and "P(A > B) =" not in text and "Verdict" not in text


def test_interim_look_stops_for_efficacy_on_a_large_effect(tmp_path):
    areas = _areas(17, lead=1200)
    text = _section(tmp_path, areas)
    a, b = (np.array(list(areas[arm].values())) for arm in ("topk2", "uniform"))
    p = stats.mannwhitneyu(a, b, alternative="greater", method="exact").pvalue
    assert p < DESIGN.interim_p
    assert "**stopped for efficacy**" in text and "**Verdict: holds.**" in text
    assert f"p = {p:.1e}" in text and "17 seeds per arm" in text  # p < 0.001 here
    u = stats.mannwhitneyu(a, b, alternative="greater").statistic
    assert f"in which topk2 scored above uniform) is {u:g}, and the smallest U that stops at 17 " \
        "against 17 is 218" in text  # fmt: skip
    assert "| true effect | true mean difference |" in text
    reading = "there is an effect; its size is not estimated well by a stopped trial."
    assert f"**Reading:** {reading}" in text
    assert (tmp_path / "out" / "learning_curves.png").is_file()


def test_interim_look_without_a_stop_shows_nothing_more_until_the_end(tmp_path):
    text = _section(tmp_path, _areas(25, lead=0, rng=3))
    assert "not stopped for efficacy" in text and "No verdict yet" in text
    assert "Verdict" not in text and "median topk2" not in text  # no table between the looks
    assert "stopping margin" not in text and "Reading" not in text


def test_final_test_with_no_effect_is_not_shown(tmp_path):
    areas = _areas(34, lead=0, rng=5)
    text = _section(tmp_path, areas)
    a, b = (np.array(list(areas[arm].values())) for arm in ("topk2", "uniform"))
    p = stats.mannwhitneyu(a, b, alternative="greater", method="exact").pvalue
    print(f"final p {p:.3f}")
    assert p > DESIGN.final_alpha
    assert "**Verdict: not shown.**" in text and f"p = {p:.3f}" in text
    power = re.search(r"with the interim look: (0\.\d\d)", text)
    assert power and 0.79 < float(power.group(1)) < 0.86


def test_final_test_with_a_moderate_effect_holds_at_the_final_level(tmp_path):
    areas = _areas(34, lead=300, rng=11)
    text = _section(tmp_path, areas)
    a, b = (np.array(list(areas[arm].values())) for arm in ("topk2", "uniform"))
    interim = stats.mannwhitneyu(a[:17], b[:17], alternative="greater", method="exact").pvalue
    final = stats.mannwhitneyu(a, b, alternative="greater", method="exact").pvalue
    print(f"interim p {interim:.4f}, final p {final:.4f}")
    assert interim >= DESIGN.interim_p and final <= DESIGN.final_alpha
    assert "not stopped for efficacy" in text and "**Verdict: holds.**" in text
    assert "| area under the curve (primary) |" in text and "| frames to 4800" in text


def test_the_results_page_puts_the_confirmatory_section_first_and_analyses_it_alone(tmp_path):
    runs, out = tmp_path / "runs", tmp_path / "docs"
    fabricate(runs / "confirm_study", _areas(3, lead=2000))
    (out / "results").mkdir(parents=True)
    shutil.copy(ROOT / "docs" / "results" / "template.md", out / "results" / "template.md")
    text = write_results(runs, out, reps=200, curve_reps=20).read_text()
    assert text.index("## Confirmatory study") < text.index("## What ran")
    assert "### confirm_study" not in text  # never in the pilot's claims table
    assert "| confirm_study | DDPG · uniform | 100, 101, 102 | 200,000 |" in text  # in What ran
    assert "| fake cpu (3) |" in text and "(confirm_study 6)." in text  # its hosts
    assert not (out / "results" / "confirm_study" / "table.md").exists()
