"""The run-directory contract (torchrl_select/rundir.py): arm names, and the record a run writes."""

from __future__ import annotations

import importlib.metadata
import inspect
import json
import random

import numpy as np
import pytest
import torch
from _tiny import CONF, compose
from omegaconf import OmegaConf

import torchrl_select.training  # noqa: F401  (registers the config schema)
from torchrl_select import IntervalSampler, TopKRewardSampler, TopKSampler, rundir
from torchrl_select.training.records import write_run_record


@pytest.mark.parametrize("cls", [TopKRewardSampler, TopKSampler, IntervalSampler])
def test_sampler_defaults_are_the_constructors_defaults(cls):
    for name, param in inspect.signature(cls).parameters.items():
        if param.default is inspect.Parameter.empty:
            continue
        default = list(param.default) if isinstance(param.default, tuple) else param.default
        assert rundir.SAMPLER_DEFAULTS[name] == default, name


@pytest.mark.parametrize("preset", sorted(p.stem for p in (CONF / "sampler").glob("*.yaml")))
def test_every_sampler_preset_is_named_by_what_it_is(preset):
    cfg = compose([f"sampler={preset}"])
    expected = {"topk": "topk2", "interval": "interval2"}.get(preset, preset)  # T defaults to 2
    assert rundir.arm_name(OmegaConf.to_container(cfg.sampler)) == expected
    described = rundir.describe(OmegaConf.to_container(cfg, resolve=True))
    assert described["algorithm"] == "ddpg" and described["env"] == "HalfCheetah-v5"


def test_a_preset_and_its_explicit_arguments_are_one_arm():
    explicit = compose(["sampler=topk", "sampler.T=3"]).sampler
    assert rundir.arm_name(explicit) == rundir.arm_name(compose(["sampler=topk3"]).sampler)
    odd = compose(["sampler=interval", "sampler.selected_batches=2"]).sampler
    assert rundir.arm_name(odd) == "interval2,selected_batches=2"


def test_writing_the_run_record_touches_no_random_stream(tmp_path):
    cfg = compose(["env=pendulum", "sampler=topk2", "seed=5"])
    random.seed(0), np.random.seed(0), torch.manual_seed(0)
    before = random.getstate(), np.random.get_state()[1].copy(), torch.random.get_rng_state()
    path = write_run_record(tmp_path, cfg)
    after = random.getstate(), np.random.get_state()[1], torch.random.get_rng_state()
    assert before[0] == after[0] and np.array_equal(before[1], after[1])
    assert torch.equal(before[2], after[2])
    record = json.loads(path.read_text())
    assert record["run"] == {
        "algorithm": "ddpg", "env": "Pendulum-v1", "arm": "topk2", "seed": 5,
        "sampler": {"class": "torchrl_select.TopKRewardSampler",
                    "args": {"T": 2, "reward_key": ["next", "reward"], "check_finite": True,
                             "return_info": False}},
        "total_frames": 1_000_000, "eval_episodes": 10,
    }  # fmt: skip
    assert record["machine"]["cpu_count"] >= 1 and record["software"]["packages"]["torchrl"]
    own_version = importlib.metadata.version("torchrl_select")
    assert record["software"]["packages"]["torchrl_select"] == own_version
    assert rundir.read_record(tmp_path) == record


def test_a_run_made_before_run_json_is_described_from_its_config():
    config = OmegaConf.to_container(compose(["algo=td3", "sampler=interval3", "seed=2"]))
    machine = {"cpu": "c", "cpu_count": 2, "platform": "p"}
    env = {"packages": {"torch": "2"}, "python": "3.11", **machine}
    record = rundir.record_from_config(config, env, "abc")
    assert (record["run"]["algorithm"], record["run"]["arm"], record["run"]["seed"]) == (
        "td3", "interval3", 2
    )  # fmt: skip
    assert record["software"] == {"packages": {"torch": "2"}, "python": "3.11", "code": "abc"}
    assert record["machine"] == machine
