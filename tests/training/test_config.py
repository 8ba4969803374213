"""Config tests: every option of every group composes (with TorchRL's ConfigStore loaded) and
instantiates; presets carry the report's numbers; bad values fail before training, naming the key.
"""

from __future__ import annotations

import os
import sys

import pytest
import torch
import torchrl.trainers.algorithms.configs  # noqa: F401  (registers TorchRL's clashing groups)
from _tiny import CONF, compose
from hydra.errors import ConfigCompositionException, HydraException
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

import torchrl_select.training.parts as parts_module
from torchrl_select import topk
from torchrl_select.training import config
from torchrl_select.training.config import ConfigError, validate
from torchrl_select.training.parts import (
    Learner,
    build,
    check_buffer_fits,
    instantiate_groups,
    make_env,
    resolve_device,
    stored_keys,
    transition_bytes,
)
from torchrl_select.training.train import close, setup

GROUPS = ("env", "sampler", "exploration", "network", "algo", "experiment")
OPTIONS = [(g, p.stem) for g in GROUPS for p in sorted((CONF / g).glob("*.yaml"))]
PENDULUM = [
    "env=pendulum",
    "replay_buffer.size=1000",
    "collector.init_random_frames=100",
    "collector.frames_per_batch=100",
]


def test_every_group_has_options():
    for group in GROUPS:
        assert any(g == group for g, _ in OPTIONS), f"conf/{group}/ is empty"


@pytest.mark.parametrize(("group", "option"), OPTIONS, ids=[f"{g}={o}" for g, o in OPTIONS])
def test_option_composes_and_instantiates(group, option):
    overrides = [f"{group}={option}"] if group != "env" else []
    if group != "env":
        overrides += PENDULUM  # keep the build cheap; HalfCheetah is tested below
    else:
        overrides += [f"env={option}", "replay_buffer.size=1000", "collector.init_random_frames=0"]
    cfg = compose(overrides)
    validate(cfg)
    parts = build(cfg, torch.device("cpu"))
    assert isinstance(parts.learner, Learner)
    td = parts.env.reset()
    td = parts.policy(td)
    assert parts.env.action_spec.is_in(td["action"])
    close(parts)


def test_default_config_is_the_sota_like_setup():
    cfg = compose([])
    assert cfg.env.name == "HalfCheetah-v5"
    assert cfg.optim.batch_size == 256 and cfg.optim.utd_ratio == 1.0
    assert list(cfg.network.hidden_sizes) == [256, 256]
    assert cfg.logger.backend == "csv" and cfg.device == "auto"
    assert cfg.sampler._target_ == "torchrl.data.RandomSampler"
    for key in (
        "seed",
        "env.name",
        "collector.total_frames",
        "collector.init_random_frames",
        "collector.frames_per_batch",
        "replay_buffer.size",
        "optim.batch_size",
        "optim.utd_ratio",
        "optim.actor_lr",
        "optim.critic_lr",
        "optim.gamma",
        "optim.target_update_polyak",
        "optim.weight_decay",
        "optim.loss_function",
        "logger.backend",
        "logger.eval_iter",
        "logger.eval_episodes",
        "device",
    ):
        assert OmegaConf.select(cfg, key) is not None, key


def test_seed_report_preset_has_the_report_numbers():
    cfg = compose(["experiment=seed_report", "sampler=topk", "sampler.T=2"])
    assert cfg.optim.batch_size == 64
    assert cfg.replay_buffer.size == 500_000
    assert cfg.collector.init_random_frames == 50_000  # 10 % of memory
    assert cfg.collector.total_frames == 400_000
    assert cfg.optim.actor_lr == 1e-4 and cfg.optim.critic_lr == 1e-3
    assert cfg.optim.target_update_polyak == 0.999
    assert cfg.network._target_.endswith("ddpg_paper")
    assert cfg.exploration._target_.endswith("AdditiveGaussianModule")
    assert cfg.exploration.std == 0.1
    assert cfg.logger.eval_episodes == 10
    assert cfg.sampler.T == 2


def test_quick_preset_is_halfcheetah():
    cfg = compose(["experiment=quick"])
    assert cfg.env.name == "HalfCheetah-v5"
    assert cfg.collector.total_frames <= 50_000


@pytest.mark.parametrize(
    ("override", "key"),
    [
        ("optim.batch_size=-1", "optim.batch_size"),
        ("optim.batch_size=0", "optim.batch_size"),
        ("optim.gamma=1.5", "optim.gamma"),
        ("optim.target_update_polyak=1.0", "optim.target_update_polyak"),
        ("optim.loss_function=l3", "optim.loss_function"),
        ("collector.total_frames=0", "collector.total_frames"),
        ("collector.init_random_frames=-5", "collector.init_random_frames"),
        ("replay_buffer.storage=disk", "replay_buffer.storage"),
        ("replay_buffer.size=0", "replay_buffer.size"),
        ("logger.backend=stdout", "logger.backend"),
        ("logger.backend=mlflow", "logger.backend"),  # cannot resume: not offered
        ("logger.eval_episodes=0", "logger.eval_episodes"),
        ("threads=0", "threads"),
        ("collector.init_random_frames=2000000", "collector.init_random_frames"),
        ("+optim.momentum=0.9", "optim.momentum"),
        ("+verbose=true", "verbose"),
        ("seed=-1", "seed' must be in \\[0, 4294957295\\]"),
        ("seed=4294957296", "seed' must be in"),
        ("optim.utd_ratio=0.0001", "utd_ratio' \\(0.0001\\) gives 0 updates per collector batch"),
        ("optim.critic_lr=inf", "optim.critic_lr' must be a finite number > 0, got inf"),
        ("optim.actor_lr=nan", "optim.actor_lr' must be a finite number > 0, got nan"),
        ("optim.actor_lr=0", "optim.actor_lr' must be a finite number > 0, got 0"),
        ("optim.adam_eps=inf", "optim.adam_eps' must be a finite number > 0"),
        ("optim.weight_decay=inf", "optim.weight_decay' must be a finite number >= 0"),
        ("optim.utd_ratio=1e9", "optim.utd_ratio' must be a finite number in \\(0, 1000\\]"),
        ("optim.utd_ratio=inf", "optim.utd_ratio' must be a finite number in \\(0, 1000\\]"),
        ("threads=1000", "threads' must be at most the \\d+ CPUs of this machine"),
        ("device=cude", "device' must be auto, cpu, cuda, cuda:<index> or mps, got 'cude'"),
        ("device=cuda:", "device' must be auto, cpu"),
        ("device=meta", "device' must be auto, cpu"),  # torch takes it, the trainer does not
        ("env.name=NoSuchEnv-v0", "env.name=NoSuchEnv-v0': Gymnasium has no such environment"),
        ("env.name=Pendulum-v9", "Pendulum-v9': Gymnasium has no such environment. Did you mean"),
    ],
)
def test_bad_value_fails_naming_the_key(override, key):
    cfg = compose([override])
    with pytest.raises(ValueError, match=key if "\\" in key else key.replace(".", r"\.")) as err:
        validate(cfg)
    print(err.value)


@pytest.mark.parametrize(
    ("override", "key"),
    [
        ("optim.batch_sizee=64", "batch_sizee"),
        ("optim.batch_size=abc", "optim.batch_size"),
        ("seedd=1", "seedd"),
        ("sampler.TT=2", "TT"),
    ],
)
def test_typo_or_wrong_type_fails_atcompose(override, key):
    with pytest.raises((ConfigCompositionException, HydraException, OmegaConfBaseException)) as err:
        compose(["sampler=topk", override])
    message = f"{err.value} {err.value.__cause__}"
    print(message)
    assert key in message


def test_sampler_constructor_error_fires_before_any_env():
    cfg = compose(["sampler=topk", "sampler.T=0", *PENDULUM])
    with pytest.raises(ValueError, match="sampler") as err:
        instantiate_groups(cfg)
    assert "T" in str(err.value)
    print(err.value)


def test_unknown_builder_key_names_the_group():
    cfg = compose(["+exploration.sigmaa=0.3", *PENDULUM])
    with pytest.raises(ValueError, match="exploration") as err:
        setup(cfg)
    assert "sigmaa" in str(err.value)


@pytest.mark.parametrize("sampler", ["uniform", "topk", "interval"])
def test_a_key_the_sampler_does_not_take_fails_naming_the_group(sampler):
    # Checked by the sampler's constructor, once torch is imported: +sampler.foo adds a key on
    # purpose (a plain sampler.foo=1 is Hydra's own error, before any import).
    cfg = compose([f"sampler={sampler}", "+sampler.foo=1", *PENDULUM])
    validate(cfg)
    with pytest.raises(ConfigError, match=r"Config group 'sampler' \((torchrl|torchrl_select)\."):
        instantiate_groups(cfg)


def test_an_env_id_is_looked_up_as_gymnasium_make_does_and_a_module_is_not_imported():
    validate(compose(["env.name=Pendulum"]))  # no version: make takes the latest
    # 'module:Env-v0' would import the module, code: left to the job's gymnasium.make (the
    # check also runs on a resumed run's config, which comes from its run directory).
    validate(compose(["env.name=no_such_module_xyz:Pendulum-v1"]))
    assert "no_such_module_xyz" not in sys.modules
    with pytest.raises(ConfigError, match="no such environment. Did you mean Pendulum-v1"):
        make_env(compose(["env.name=Pendulum-v9"]).env, seed=0)  # the job's error, the same


def test_bad_device_names_the_key():
    with pytest.raises(ValueError, match="device"):
        resolve_device("cuda:99")  # a name config.DEVICE allows, no such device here
    assert resolve_device("auto").type in ("cpu", "cuda")


def test_halfcheetah_constructs_and_steps():
    cfg = compose([])
    env = make_env(cfg.env, seed=0)
    rollout = env.rollout(5)
    assert rollout["observation"].shape == (5, 17)
    assert rollout["observation"].dtype == torch.float32
    assert rollout["next", "step_count"][-1].item() == 5
    assert ("next", "episode_reward") in rollout.keys(include_nested=True)
    env.close()


def test_memmap_storage_option(tmp_path):
    cfg = compose(
        [*PENDULUM, "replay_buffer.storage=lazy_memmap", f"replay_buffer.scratch_dir={tmp_path}"]
    )
    parts, _ = setup(cfg)
    data = parts.env.rollout(50, parts.policy)
    parts.replay_buffer.extend(data.reshape(-1))
    assert len(parts.replay_buffer) == 50
    assert parts.replay_buffer.sample()["next", "reward"].shape == (cfg.optim.batch_size, 1)
    assert any(tmp_path.iterdir())  # rows live in files under scratch_dir
    close(parts)


@pytest.mark.parametrize("backend", ["tensorboard", "wandb"])
def test_optional_logger_backends(tmp_path, backend):
    from torchrl_select.training.records import make_logger

    cfg = compose([*PENDULUM, f"logger.backend={backend}", "logger.mode=offline"])
    try:
        __import__(backend)
    except ImportError:
        with pytest.raises(ValueError, match="logger.backend"):
            validate(cfg)  # before anything is built
        with pytest.raises(ValueError, match="logger.backend"):
            make_logger(cfg, tmp_path)
    else:
        validate(cfg)
        logger = make_logger(cfg, tmp_path)
        assert logger is not None
        logger.close()  # else a later wandb.init in this process returns this run


def test_as_many_threads_as_cpus_are_allowed():
    validate(compose([f"threads={os.cpu_count()}"]))


def test_an_algorithms_own_learning_rate_is_checked():
    validate(compose(["algo=sac"]))
    with pytest.raises(ConfigError, match=r"'algo\.alpha_lr' must be a finite number > 0, got inf"):
        validate(compose(["algo=sac", "algo.alpha_lr=inf"]))


def test_top_k_candidates_over_the_cap_are_refused_when_the_config_is_checked():
    assert config.MAX_CANDIDATES == topk.MAX_CANDIDATES  # the sampler's own cap, restated
    at_cap = ["sampler=topk", f"sampler.T={2**16}", "optim.batch_size=256"]  # 2**24 exactly
    validate(compose(at_cap))
    for sampler in ("topk", "interval"):
        cfg = compose([f"sampler={sampler}", "sampler.T=70000", "optim.batch_size=256"])
        with pytest.raises(ConfigError) as err:
            validate(cfg)
        print(err.value)
        assert str(err.value) == (
            "Config keys 'sampler.T' (70000) x 'optim.batch_size' (256) = 17,920,000 candidates "
            "per batch; at most 16,777,216 (2**24) are allowed: lower sampler.T or "
            "optim.batch_size."
        )


def test_the_transition_estimate_is_the_size_of_a_stored_row():
    parts, _ = setup(compose(PENDULUM))
    row = next(iter(parts.collector)).select(*stored_keys(parts), strict=False).reshape(-1)[0]
    print(row)
    assert transition_bytes(parts) == row.bytes() == 34  # obs 2 x 3 floats, action, reward, 2 bools
    close(parts)


def test_a_replay_buffer_too_large_for_memory_is_refused_before_the_random_phase():
    cfg = compose([*PENDULUM, "replay_buffer.size=1000000000000"])
    with pytest.raises(ConfigError) as err:
        setup(cfg)  # the parts are built, nothing collected
    print(err.value)
    assert str(err.value).startswith(
        "Config key 'replay_buffer.size' (1,000,000,000,000 transitions of 34 bytes: 34,000.0 "
        "GB) does not fit in the "
    )
    assert "of memory available; allowed here: at most " in str(err.value)
    assert "replay_buffer.storage=lazy_memmap" in str(err.value)


def test_memmap_files_are_checked_against_the_free_disk_space(tmp_path):
    scratch = f"replay_buffer.scratch_dir={tmp_path / 'not' / 'yet'}"
    rb = compose([*PENDULUM, "replay_buffer.storage=lazy_memmap", scratch]).replay_buffer
    check_buffer_fits(rb, 34)
    rb.size = 10**15
    with pytest.raises(ConfigError, match=f"of free disk space under {tmp_path} ") as err:
        check_buffer_fits(rb, 34)
    print(err.value)


def test_the_memory_check_uses_what_is_available(monkeypatch):
    assert parts_module.available_memory() > 0  # known on Linux
    rb = compose(PENDULUM).replay_buffer
    monkeypatch.setattr(parts_module, "available_memory", lambda: 33_999)
    with pytest.raises(ConfigError, match="at most 999 "):
        check_buffer_fits(rb, 34)  # 1000 rows of 34 bytes
    monkeypatch.setattr(parts_module, "available_memory", lambda: 34_000)
    check_buffer_fits(rb, 34)
    monkeypatch.setattr(parts_module, "available_memory", lambda: None)  # unknown: not refused
    rb.size = 10**15
    check_buffer_fits(rb, 34)
