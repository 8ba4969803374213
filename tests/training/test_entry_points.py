"""The entry points: where the configs are found, the TD3/SAC primary configs, ``--config-name``
on the command-line check, and a TD3 run resumed through the app's ``--config-name``.

The installed wheel and its console scripts are tested in tests/slow/test_wheel.py.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import hydra
import pytest
from _tiny import ROOT, TINY_PENDULUM
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

import torchrl_select.configs  # noqa: F401  (TorchRL's ConfigStore too: names must not clash)
from torchrl_select.training.app import (
    SweepEnd,
    check_command_line,
    resume_in_place,
    sweep_end_message,
)
from torchrl_select.training.config import CONF_DIR, PRIMARY_CONFIGS, find_conf_dir

#: Seconds a subprocess may take: generous, since a loaded machine is slow, not wrong.
TIMEOUT = 1800


def _compose(name: str, overrides: list[str]):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(name, overrides=overrides, return_hydra_config=True)


def test_a_clone_reads_the_top_level_conf():
    assert CONF_DIR == ROOT / "conf"
    assert all((CONF_DIR / f"{name}.yaml").is_file() for name in PRIMARY_CONFIGS)


def test_an_installed_package_reads_the_conf_inside_it(tmp_path):
    package = tmp_path / "site-packages" / "torchrl_select"
    for conf in (package / "conf", package.parent / "conf"):
        conf.mkdir(parents=True)
        (conf / "config.yaml").write_text("seed: 0\n")
    assert find_conf_dir(package) == package / "conf"  # the wheel's layout wins
    (package / "conf" / "config.yaml").unlink()
    assert find_conf_dir(package) == package.parent / "conf"  # a clone's layout


def test_missing_configs_fail_naming_where_they_were_looked_for(tmp_path):
    with pytest.raises(FileNotFoundError, match="no config.yaml in") as err:
        find_conf_dir(tmp_path / "torchrl_select")
    print(err.value)
    assert str(tmp_path / "torchrl_select" / "conf") in str(err.value)
    assert str(tmp_path / "conf") in str(err.value)


@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_a_primary_config_is_config_with_its_algo_and_nothing_else(algo):
    primary = _compose(algo, [])
    chosen = _compose("config", [f"algo={algo}"])
    assert primary.hydra.job.name == chosen.hydra.job.name == f"{algo}_halfcheetah"  # its log
    assert primary.hydra.runtime.choices.algo == algo
    del primary.hydra, chosen.hydra
    assert OmegaConf.to_yaml(primary) == OmegaConf.to_yaml(chosen)  # keys, values and order


@pytest.mark.parametrize(
    "flags",
    [["--config-name", "sac"], ["--config-name=sac"], ["-cn", "sac"]],
    ids=["space", "equals", "short"],
)
def test_the_command_line_check_reads_config_name(flags, capsys):
    sac_only = ["algo.alpha_init=0.5", *TINY_PENDULUM]  # a key of SAC's algo node only
    check_command_line(str(CONF_DIR), [*flags, *sac_only])  # valid for sac: no exit
    with pytest.raises(SystemExit) as err:
        check_command_line(str(CONF_DIR), sac_only)  # the default primary config: DDPG
    assert err.value.code == 2
    assert "Config key 'algo.alpha_init' does not exist." in capsys.readouterr().err


def test_an_entry_points_own_config_name_is_checked():
    args = ["algo.policy_noise=0.1", *TINY_PENDULUM]  # a key of TD3's algo node only
    check_command_line(str(CONF_DIR), args, config_name="td3")
    with pytest.raises(SystemExit):
        check_command_line(str(CONF_DIR), args, config_name="sac")


@pytest.mark.parametrize(
    ("name", "overrides", "log"),
    [
        ("config", [], "ddpg_halfcheetah"),
        ("config", ["env=pendulum"], "ddpg_pendulum"),
        ("td3", ["env=hopper"], "td3_hopper"),
        ("sac", ["env=walker2d"], "sac_walker2d"),
        ("config", ["experiment=pendulum_study"], "ddpg_pendulum"),
    ],
)
def test_the_log_file_is_named_for_the_algorithm_and_env(name, overrides, log):
    cfg = _compose(name, overrides)
    assert cfg.hydra.job.name == log
    handlers = OmegaConf.to_container(cfg.hydra.job_logging, resolve=False)["handlers"]
    assert handlers["file"]["filename"] == "${hydra.runtime.output_dir}/${hydra.job.name}.log"


def test_a_resume_in_place_logs_to_the_runs_own_log_file(tmp_path):
    (tmp_path / "ddpg_halfcheetah.log").write_text("")  # a Pendulum run of an older version
    args = resume_in_place([f"resume={tmp_path}", "env=pendulum"])
    assert args[-3:] == [f"hydra.run.dir={tmp_path}", "hydra.output_subdir=null",
                         "hydra.job.name=ddpg_halfcheetah"]  # fmt: skip
    named = resume_in_place([f"resume={tmp_path}", "hydra.job.name=x"])  # the user's own name
    assert [a for a in named if a.startswith("hydra.job.name=")] == ["hydra.job.name=x"]
    (tmp_path / "other.log").write_text("")  # two logs: the job's own name
    assert not any(a.startswith("hydra.job.name") for a in resume_in_place([f"resume={tmp_path}"]))


def test_a_sweep_ends_with_its_directory_and_the_analysis_command(capsys):
    cfg = _compose("config", ["hydra.sweep.dir=multirun/my sweep"])
    callback = hydra.utils.instantiate(cfg.hydra.callbacks.sweep_end)
    assert isinstance(callback, SweepEnd)
    callback.on_multirun_end(config=cfg)
    assert capsys.readouterr().out.splitlines() == [
        "sweep directory: multirun/my sweep",
        "analyse it with: python -m torchrl_select.analysis sweep 'multirun/my sweep'",
    ]
    assert sweep_end_message("m/1").split()[-2:] == ["sweep", "m/1"]
    from torchrl_select.analysis.cli import COMMANDS  # the command it names exists

    assert "sweep" in COMMANDS


def test_the_example_scripts_edit_no_command_line():
    for script in sorted((ROOT / "examples").glob("*.py")):
        text = script.read_text()
        assert "runpy" not in text and "sys.argv" not in text, script.name


def _app(args: list[str], cwd) -> subprocess.CompletedProcess:
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, "-m", "torchrl_select.training.app", *args]
    return subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=TIMEOUT)


@pytest.mark.slow
def test_a_td3_run_resumes_through_its_primary_config(tmp_path):
    run_dir = tmp_path / "run"
    script = [sys.executable, str(ROOT / "examples" / "td3_halfcheetah.py")]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    first = subprocess.run(
        [*script, *TINY_PENDULUM, f"hydra.run.dir={run_dir}"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=TIMEOUT,
    )  # fmt: skip
    assert first.returncode == 0, first.stderr[-3000:]
    # the run says where it goes, and ends with what it reached and where its files are
    assert first.stdout.startswith(f"run directory: {run_dir}\n")
    assert "finished: 400 frames; last eval return " in first.stdout
    assert f"  metrics: {run_dir / 'metrics'}" in first.stdout
    assert f"  log: {run_dir / 'td3_pendulum.log'}" in first.stdout
    log = (run_dir / "td3_pendulum.log").read_text()  # what it printed, and TorchRL's lines
    for line in (f"run directory: {run_dir}", "frame 400: eval return ", "finished: 400 frames",
                 "[torchrl][INFO] - Saved checkpoint to "):  # fmt: skip
        assert line in log, line
    # the restated overrides are compared with the saved config, composed from conf/td3.yaml
    resume = ["--config-name", "td3", f"resume={run_dir}", f"hydra.run.dir={tmp_path / 'r'}"]
    refused = _app([*resume, "optim.policy_update_delay=1"], tmp_path)
    assert refused.returncode != 0
    assert "optim.policy_update_delay: 2 in the checkpoint, 1 asked" in refused.stderr
    # restated in full: the check before Hydra composes it without the checkpoint
    again = [o for o in TINY_PENDULUM if not o.startswith("collector.total_frames=")]
    longer = _app([*resume, "algo=td3", *again, "collector.total_frames=600"], tmp_path)
    assert longer.returncode == 0, longer.stderr[-3000:]
    assert json.loads((run_dir / "finished.json").read_text())["frames"] == 600


@pytest.mark.parametrize(
    ("argv0", "prog"),
    [
        ("/venv/bin/torchrl-select-analysis", "torchrl-select-analysis"),
        ("/repo/torchrl_select/analysis/__main__.py", "python -m torchrl_select.analysis"),
    ],
)
def test_the_analysis_usage_names_the_command_the_user_typed(monkeypatch, argv0, prog):
    from torchrl_select.analysis.cli import build_parser

    monkeypatch.setattr(sys, "argv", [argv0])
    assert build_parser().format_usage().startswith(f"usage: {prog} ")


@pytest.mark.slow
def test_the_torchrl_trainer_example_writes_its_run_directory_and_compares_rewards(tmp_path):
    run_dir = tmp_path / "run"
    script = ROOT / "examples" / "torchrl_trainer" / "train.py"
    args = ["collector.total_frames=600", f"hydra.run.dir={run_dir}"]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    out = subprocess.run([sys.executable, str(script), *args], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=TIMEOUT)  # fmt: skip
    print(out.stdout)
    assert out.returncode == 0, out.stderr[-3000:]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no ./csv_logs/
    assert (run_dir / "ddpg_pendulum_topk" / "scalars").is_dir()
    (line,) = [x for x in out.stdout.splitlines() if x.startswith("mean |reward|: ")]
    ratio = float(line.rpartition("(")[2].removesuffix("x)"))  # sampled / stored, top-k T=2
    # Top-k keeps the larger half of 2 x 64 uniform draws: 1.10x in one run on this 400-row
    # buffer; a uniform sampler's ratio is 1 up to the noise of 1,280 draws, about 1 %.
    assert ratio >= 1.05, line
