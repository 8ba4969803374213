"""The sota study's pre-registered analysis, on fabricated runs with known answers.

Each fabricated run's eval curve is a constant, so its area is that constant and every
expected p-value can be computed independently (:func:`stratified_rank_test` is itself
checked against enumeration in tests/analysis/test_stratified.py).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from _tiny import ROOT, compose
from test_analysis import write_run

import torchrl_select.training  # noqa: F401  (registers the config schema)
from torchrl_select.analysis.results import write_results
from torchrl_select.analysis.stratified import (
    StratifiedDesign,
    stratified_rank_test,
    stratified_section,
)

STUDY = ROOT / "docs" / "runs" / "sota_study"
DESIGN = StratifiedDesign.load(STUDY / "design.yaml")
FRAMES = list(range(5_000, 100_001, 5_000))
ENV_KEYS = {"HalfCheetah-v5": "halfcheetah", "Hopper-v5": "hopper", "Walker2d-v5": "walker2d"}


def test_design_file_states_the_preregistered_figures():
    text = (STUDY / "PREREGISTRATION.md").read_text()
    assert DESIGN.seeds == tuple(range(200, 206)) and "seeds 200–205" in text
    assert DESIGN.futility_p == 0.7 and "p > 0.7" in text
    assert DESIGN.alpha == 0.05 and "α = 0.05" in text
    assert DESIGN.area_frames == (25_000, 100_000) and "frames 25,000–100,000" in text
    assert len(DESIGN.cells) == 6 and DESIGN.n_jobs == 72 and "**72 jobs**" in text


@pytest.mark.parametrize("algorithm, env", DESIGN.cells)
def test_design_matches_the_preset_that_runs_the_jobs(algorithm, env):
    cfg = compose(["experiment=sota_study", f"algo={algorithm}", f"env={ENV_KEYS[env]}"])
    assert cfg.env.name == env and cfg.collector.total_frames == DESIGN.budget
    assert DESIGN.area_frames[0] == cfg.collector.init_random_frames
    assert DESIGN.area_frames[0] % cfg.logger.eval_iter == 0  # an eval at each end


def fabricate(root: Path, areas: dict) -> Path:
    """A committed-study-shaped directory: one run per (cell, arm, seed) with the given area."""
    for job, ((algorithm, env, arm), per_seed) in enumerate(areas.items()):
        for seed, area in per_seed.items():
            write_run(root / f"{job}-{seed}", seed=seed, sampler=arm, algo=algorithm,
                      env_name=env, frames=FRAMES, returns=[area] * len(FRAMES))  # fmt: skip
    (root / "multirun.yaml").write_text("hydra: {}\n")
    for name in ("PREREGISTRATION.md", "design.yaml", "RUNS.md", "published_baselines.csv"):
        shutil.copy(STUDY / name, root / name)
    return root


def _areas(n: int, lead: float, rng: int = 0) -> dict:
    g = np.random.default_rng(rng)
    seeds = DESIGN.seeds[:n]
    return {(*cell, arm): {s: float(v) for s, v in zip(seeds, g.normal(shift, 400, n), strict=True)}
            for cell in DESIGN.cells
            for arm, shift in ((DESIGN.higher, 3000 + lead), (DESIGN.lower, 3000))}  # fmt: skip


def _expected_p(areas: dict, n: int) -> float:
    cells = [tuple(np.array(list(areas[(*cell, arm)].values()))[:n] for arm in DESIGN.arms)
             for cell in DESIGN.cells]  # fmt: skip
    return stratified_rank_test(cells).p_two_sided


def _section(tmp_path: Path, areas) -> str:
    study = fabricate(tmp_path / "sota_study", areas)
    shutil.copy(ROOT / "docs" / "results" / "template.md", tmp_path)  # the section's words
    return "\n".join(stratified_section(study, tmp_path / "out", reps=300))


def test_before_the_futility_look_the_section_shows_progress_and_nothing_else(tmp_path):
    areas = _areas(3, lead=3000)
    del areas[("sac", "Walker2d-v5", "topk2")][202]  # one job of the first half missing
    text = _section(tmp_path, areas)
    assert "Progress: 35 of 72 jobs finished." in text
    assert "No verdict yet" in text and "futility look comes once seeds 200–202" in text
    assert "p =" not in text and "P(" not in text.split("Progress")[1] and "Verdict" not in text


def test_futility_look_stops_a_study_without_an_effect(tmp_path):
    areas, rng = None, 0
    while areas is None or _expected_p(areas, 3) <= DESIGN.futility_p:
        areas, rng = _areas(3, lead=0, rng=rng), rng + 1  # a null sample the look finds futile
    text = _section(tmp_path, areas)
    assert "**stopped for futility**" in text
    assert "**Verdict: no difference detected.**" in text and "3 seeds per arm per cell" in text
    assert f"p = {_expected_p(areas, 3):.3f}" in text
    assert (tmp_path / "out" / "learning_curves.png").is_file()


def test_futility_look_without_a_stop_shows_nothing_more_until_the_end(tmp_path):
    areas = _areas(4, lead=1500)
    assert _expected_p(areas, 3) <= DESIGN.futility_p
    text = _section(tmp_path, areas)
    assert "not stopped." in text and "No verdict yet" in text and "Verdict" not in text
    assert "| cell |" not in text


@pytest.mark.parametrize("lead, verdict", [(800, "helps"), (-800, "hurts")])
def test_final_test_gives_the_direction_of_a_clear_effect(tmp_path, lead, verdict):
    areas = _areas(6, lead=lead, rng=7)
    p = _expected_p(areas, 6)
    assert p <= DESIGN.alpha
    text = _section(tmp_path, areas)
    assert f"**Verdict: {verdict}.**" in text and "6 seeds per arm per cell" in text
    assert f"p = {p:.1e}" in text or f"p = {p:.3f}" in text
    assert "| TD3, HalfCheetah-v5 | 6, 6 |" in text and "| SAC, Walker2d-v5 | 6, 6 |" in text
    assert "| HalfCheetah-v5 | TD3 paper (v1), 10 seeds | 100000 | 5514 ± 584 |" in text
    assert "| Hopper-v5 | ours, SAC uniform, 6 seeds | 100000 |" in text


def test_the_results_page_runs_the_study_alone_next_to_the_confirmatory_one(tmp_path):
    runs, out = tmp_path / "runs", tmp_path / "docs"
    fabricate(runs / "sota_study", _areas(1, lead=0))
    (out / "results").mkdir(parents=True)
    shutil.copy(ROOT / "docs" / "results" / "template.md", out / "results" / "template.md")
    text = write_results(runs, out, reps=200, curve_reps=20).read_text()
    assert "## Pre-registered study across algorithms and environments (sota_study)" in text
    assert "Progress: 12 of 72 jobs finished." in text and "### sota_study" not in text
