"""Sweeps: the seed-study preset, the launcher presets, and real tiny Pendulum sweeps through
hydra-joblib-launcher and submitit_local, each followed by the analysis CLI.

The Slurm preset is composed here (``--cfg hydra``); tests/slow/test_slurm.py runs it on a real
Slurm.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from _tiny import CONF, ENV, ROOT, TINY_PENDULUM, compose, run_forked
from hydra.errors import ConfigCompositionException

import torchrl_select.training  # noqa: F401  (registers the config schema)
from torchrl_select.analysis import analyse as analysis_of
from torchrl_select.analysis.cli import main as analyse

EXAMPLES = ROOT / "examples"
ARMS = ["uniform", "topk2", "topk3", "interval2", "interval3"]
LAUNCHERS = sorted(p.stem for p in (CONF / "hydra" / "launcher").glob("*.yaml"))


def _run(script: str, args: list[str], cwd: Path, timeout: int = 300, *, fork: bool = True):
    """The example ``script`` with ``args`` in ``cwd``: in a fork of this process (see
    :func:`run_forked`), or with ``fork=False`` a real subprocess, as for the launcher sweeps
    (their workers outlive a forked child's exit; and the SAC script runs for real only here)."""
    if fork:
        return run_forked(EXAMPLES / script, args, cwd=cwd, timeout=timeout)
    cmd = [sys.executable, str(EXAMPLES / script), *args]
    return subprocess.run(cmd, cwd=cwd, env=ENV, capture_output=True, text=True, timeout=timeout)


def _table(sweep: Path) -> list[dict]:
    """The group table's numbers, by group: its arm, seeds, last frame and final return IQM."""
    return [
        {"arm": s.group.key[2], "n_seeds": s.n_seeds, "seeds": [r.seed for r in s.group.runs],
         "last_frame": int(s.frames[-1]), "final_iqm": s.final[0]}
        for s in analysis_of(sweep, reps=200, curve_reps=50).summaries
    ]  # fmt: skip


def test_seed_study_sweeps_the_report_arms_and_five_seeds():
    cfg = compose(["experiment=seed_study"], hydra=True)
    params = cfg.hydra.sweeper.params
    assert params.sampler.split(",") == ARMS
    assert params.seed.split(",") == ["0", "1", "2", "3", "4"]
    assert cfg.hydra.sweep.dir.startswith("multirun/seed_study/")


CONFIRM_ARMS = ["uniform", "topk2"]


def test_confirm_study_sweeps_two_arms_over_34_fresh_seeds_one_seed_at_a_time():
    from hydra.core.override_parser.overrides_parser import OverridesParser

    cfg = compose(["experiment=confirm_study"], hydra=True)
    sweeper = cfg.hydra.sweeper
    parser = OverridesParser.create()
    (seeds,) = parser.parse_overrides([f"seed={sweeper.params.seed}"])
    assert list(seeds.sweep_iterator()) == list(range(100, 134))  # none of the pilot's 0-4
    assert sweeper.params.sampler.split(",") == CONFIRM_ARMS
    assert list(sweeper.params) == ["seed", "sampler"]  # seed slowest: job n = seed 100 + n // 2
    assert sweeper.max_batch_size == 2  # both arms of a seed side by side, seeds in turn
    assert cfg.hydra.sweep.dir == "multirun/confirm_study/main"


@pytest.mark.parametrize("arm", CONFIRM_ARMS)
@pytest.mark.parametrize("seed", [100, 133])
def test_confirm_study_jobs_are_seed_study_jobs(arm, seed):
    # The pre-registration fixes the seed_study settings exactly: only arms, seeds and the
    # sweep directory may differ.
    job = [f"sampler={arm}", f"seed={seed}"]
    confirm = compose(["experiment=confirm_study", *job])
    assert confirm == compose(["experiment=seed_study", *job])


SOTA_STUDY_BUDGET = [
    "collector.total_frames=100000",
    "logger.eval_iter=5000",
    "logger.eval_episodes=10",
    "checkpoint_every=25000",
]


def test_sota_study_runs_both_arms_of_each_cell_side_by_side_seed_slowest():
    from hydra.core.override_parser.overrides_parser import OverridesParser

    cfg = compose(["experiment=sota_study"], hydra=True)
    sweeper = cfg.hydra.sweeper
    (seeds,) = OverridesParser.create().parse_overrides([f"seed={sweeper.params.seed}"])
    assert list(seeds.sweep_iterator()) == list(range(200, 206))  # no seed of earlier studies
    assert list(sweeper.params) == ["seed", "algo", "env", "sampler"]  # job n: seed 200 + n // 12
    assert sweeper.params.algo.split(",") == ["td3", "sac"]
    assert sweeper.params.env.split(",") == ["halfcheetah", "hopper", "walker2d"]
    assert sweeper.params.sampler.split(",") == CONFIRM_ARMS
    assert sweeper.max_batch_size == 2  # the two arms of one cell together
    assert cfg.hydra.sweep.dir == "multirun/sota_study/main"


@pytest.mark.parametrize("arm", CONFIRM_ARMS)
@pytest.mark.parametrize("env", ["halfcheetah", "hopper", "walker2d"])
@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_sota_study_jobs_are_the_primary_td3_and_sac_configs(algo, env, arm):
    # The pre-registration: each job is `--config-name td3|sac` with only the env, the arm,
    # the seed and the preset's budget, eval cadence and checkpoints set.
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    job = [f"env={env}", f"sampler={arm}", "seed=203"]
    study = compose(["experiment=sota_study", f"algo={algo}", *job])
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        primary = hydra_compose(algo, overrides=[*job, *SOTA_STUDY_BUDGET])
    assert study == primary
    assert study.optim.batch_size == 256 and study.collector.init_random_frames == 25_000


@pytest.mark.parametrize("arm", ARMS)
def test_each_seed_study_arm_is_ddpg_with_the_seed_report_settings(arm):
    cfg = compose(["experiment=seed_study", f"sampler={arm}"])
    assert cfg.algo._target_.endswith("parts.ddpg")
    assert cfg.network._target_.endswith("ddpg_paper")
    assert cfg.optim.batch_size == 64 and cfg.replay_buffer.size == 500_000
    assert cfg.collector.total_frames == 200_000 and cfg.collector.init_random_frames == 50_000
    if arm == "uniform":
        assert cfg.sampler._target_ == "torchrl.data.RandomSampler" and "T" not in cfg.sampler
    else:
        assert int(arm[-1]) == cfg.sampler.T


def test_mixed_sampler_override_fails_naming_the_key():
    with pytest.raises(ConfigCompositionException) as err:
        compose(["sampler=uniform", "sampler.T=2"])
    message = f"{err.value} {err.value.__cause__}"
    print(message)
    assert "sampler.T" in message


def test_mixed_sampler_sweep_fails_before_any_job(tmp_path):
    sweep = tmp_path / "multirun"
    out = _run(
        "ddpg_halfcheetah.py",
        ["-m", "sampler=uniform,topk", "sampler.T=2,3", *TINY_PENDULUM, f"hydra.sweep.dir={sweep}"],
        tmp_path,
    )
    assert out.returncode != 0
    assert "sampler.T" in out.stderr, out.stderr[-2000:]
    assert not any(sweep.glob("*/.hydra"))  # no job ran


@pytest.mark.parametrize("launcher", LAUNCHERS)
def test_every_launcher_preset_composes(launcher):
    cfg = compose([f"hydra/launcher={launcher}"], hydra=True)
    assert cfg.hydra.launcher._target_.startswith("hydra_plugins.")
    assert cfg.hydra.runtime.choices["hydra/launcher"] == launcher


def test_local_parallel_preset_runs_two_single_thread_jobs():
    cfg = compose(["hydra/launcher=local_parallel"], hydra=True)
    launcher = cfg.hydra.launcher
    assert launcher._target_.endswith("JoblibLauncher")
    assert launcher.n_jobs == 2 and launcher.backend == "loky"
    assert cfg.threads == 1  # 2 jobs x 1 torch thread on a 2-core machine


def test_slurm_preset_composes_with_the_keys_a_user_edits():
    launcher = compose(["hydra/launcher=slurm"], hydra=True).hydra.launcher
    assert launcher["_target_"].endswith("SlurmLauncher")
    for key in ("partition", "account", "qos", "timeout_min", "cpus_per_task", "mem_gb", "setup"):
        assert key in launcher, key
    assert launcher["cpus_per_task"] == 1 and launcher["timeout_min"] > 60


@pytest.mark.slow
def test_joblib_seed_study_sweep_then_analysis(tmp_path, capsys):
    """The seed-study command, cut to two arms, one seed and tiny Pendulum runs."""
    sweep = tmp_path / "multirun"
    args = ["-m", "experiment=seed_study", "hydra/launcher=local_parallel"]
    args += ["sampler=uniform,topk2", "seed=0", *TINY_PENDULUM, f"hydra.sweep.dir={sweep}"]
    out = _run("ddpg_halfcheetah.py", args, tmp_path, fork=False)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "Joblib.Parallel(n_jobs=2" in out.stdout + out.stderr
    assert out.stdout.splitlines()[-2:] == [  # it ends saying where it is and what to run
        f"sweep directory: {sweep}",
        f"analyse it with: python -m torchrl_select.analysis sweep {sweep}",
    ]
    for job in ("0", "1"):
        assert (sweep / job / "finished.json").is_file(), job
        assert (sweep / job / ".hydra" / "config.yaml").is_file(), job

    assert analyse([str(sweep), "--reps", "500", "--curve-reps", "200"]) == 0
    assert "2 runs in 2 group(s), 0 skipped" in capsys.readouterr().out
    rows = {r["arm"]: r for r in _table(sweep)}
    assert set(rows) == {"uniform", "topk2"}
    for row in rows.values():
        assert row["n_seeds"] == 1 and row["last_frame"] == 400
        assert -2000.0 < row["final_iqm"] < 0.0  # Pendulum returns are negative
    assert (sweep / "analysis" / "summary.md").is_file()


@pytest.mark.slow
def test_submitit_local_sac_sweep_then_analysis(tmp_path, capsys):
    """Two seeds of SAC through examples/sac_halfcheetah.py (conf/sac.yaml) and submitit's local
    executor."""
    sweep = tmp_path / "multirun"
    args = [
        "-m",
        "hydra/launcher=submitit_local",
        "seed=0,1",
        *TINY_PENDULUM,
        f"hydra.sweep.dir={sweep}",
    ]
    out = _run("sac_halfcheetah.py", args, tmp_path, fork=False)
    assert out.returncode == 0, out.stderr[-3000:]
    assert (sweep / ".submitit").is_dir()
    for job in ("0", "1"):
        run = sweep / job
        assert json.loads((run / "finished.json").read_text())["updates"] == 300, job
        assert (run / "metrics" / "scalars" / "train" / "loss_alpha.csv").is_file(), job
        config = yaml.safe_load((run / ".hydra" / "config.yaml").read_text())
        assert config["algo"]["_target_"] == "torchrl_select.training.parts.sac", job
        assert "config_name: sac\n" in (run / ".hydra" / "hydra.yaml").read_text(), job

    assert analyse([str(sweep), "--reps", "500", "--curve-reps", "200"]) == 0
    assert "2 runs in 1 group(s), 0 skipped" in capsys.readouterr().out
    (row,) = _table(sweep)
    assert row["arm"] == "uniform" and row["n_seeds"] == 2 and row["seeds"] == [0, 1]
    assert -2000.0 < row["final_iqm"] < 0.0


@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_algo_study_shares_the_seed_study_budget_and_keeps_each_algorithm(algo):
    cfg = compose(["experiment=algo_study", f"algo={algo}", "sampler=topk2"], hydra=True)
    study = compose(["experiment=seed_study"])
    for key in ("collector", "replay_buffer"):
        assert {k: v for k, v in cfg[key].items() if k not in ("storage", "scratch_dir")} == {
            k: v for k, v in study[key].items() if k not in ("storage", "scratch_dir")
        }
    assert cfg.optim.batch_size == study.optim.batch_size == 64
    assert cfg.algo._target_.endswith(f"parts.{algo}") and cfg.sampler.T == 2
    expected = "tanh_normal_mlp" if algo == "sac" else "sota_mlp"  # the algorithm's own network
    assert cfg.network._target_.endswith(expected)
    params = cfg.hydra.sweeper.params
    assert list(params) == ["seed", "algo", "sampler"]  # seeds vary slowest
    assert params.seed.split(",") == ["0", "1", "2", "3", "4"]
    assert params.algo.split(",") == ["td3", "sac"] and params.sampler.split(",") == [
        "uniform",
        "topk2",
    ]


@pytest.mark.slow
def test_a_relaunched_sweep_with_resume_auto_continues_where_it_stopped(tmp_path):
    sweep = tmp_path / "multirun"
    args = ["-m", "seed=0,1", *TINY_PENDULUM, "checkpoint_every=200", f"hydra.sweep.dir={sweep}"]
    first = _run("ddpg_halfcheetah.py", args, tmp_path)  # launched without resume=auto
    assert first.returncode == 0, first.stderr[-3000:]
    kept = (sweep / "0" / "finished.json").stat().st_mtime_ns
    # as if job 1 was killed after its checkpoint at frame 200: its last rows are stale
    (sweep / "1" / "finished.json").unlink()
    *_, final = sorted((sweep / "1" / "checkpoints").glob("checkpoint-*"))
    shutil.rmtree(final)
    evals = (sweep / "1" / "metrics" / "scalars" / "eval" / "reward.csv").read_text()
    assert [line.split(",")[0] for line in evals.splitlines()] == ["200", "400"]
    again = _run("ddpg_halfcheetah.py", [*args, "resume=auto"], tmp_path)
    assert again.returncode == 0, again.stderr[-3000:]
    assert (sweep / "0" / "finished.json").stat().st_mtime_ns == kept  # left alone
    assert json.loads((sweep / "1" / "finished.json").read_text())["frames"] == 400
    # frames 200-400 trained again from the checkpoint, logged once, the same as the first time
    assert (sweep / "1" / "metrics" / "scalars" / "eval" / "reward.csv").read_text() == evals


@pytest.mark.slow
@pytest.mark.parametrize(
    "job",
    [["experiment=confirm_study", "seed=100", "sampler=topk2"],
     ["experiment=sota_study", "seed=200", "algo=sac", "env=pendulum", "sampler=topk2"]],
    ids=["confirm_study", "sota_study"],
)  # fmt: skip
def test_a_cut_off_job_of_a_preset_sweep_resumes_with_resume_auto(tmp_path, job):
    # The preset's groups leave out keys the plain config has (exploration, network): the
    # resume check must not report a key that neither the checkpoint nor the request holds.
    # (The study's pinned commit 006ed2b did: docs/runs/confirm_study/RUNS.md, period 2.)
    sweep = tmp_path / "multirun"
    args = [
        "-m",
        *job,
        *TINY_PENDULUM,
        "checkpoint_every=200",
        f"hydra.sweep.dir={sweep}",
    ]
    first = _run("ddpg_halfcheetah.py", args, tmp_path)
    assert first.returncode == 0, first.stderr[-3000:]
    evals = (sweep / "0" / "metrics" / "scalars" / "eval" / "reward.csv").read_text()
    (sweep / "0" / "finished.json").unlink()  # as if cut off after its checkpoint at frame 200
    *_, final = sorted((sweep / "0" / "checkpoints").glob("checkpoint-*"))
    shutil.rmtree(final)
    again = _run("ddpg_halfcheetah.py", [*args, "resume=auto"], tmp_path)
    assert again.returncode == 0, again.stderr[-3000:]
    assert "Resumed" in again.stdout + again.stderr
    assert json.loads((sweep / "0" / "finished.json").read_text())["frames"] == 400
    assert (sweep / "0" / "metrics" / "scalars" / "eval" / "reward.csv").read_text() == evals
