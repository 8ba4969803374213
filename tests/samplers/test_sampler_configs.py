"""The sampler config group composes and instantiates, beside TorchRL's own ConfigStore."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.errors import ConfigCompositionException, InstantiationException
from hydra.utils import instantiate
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, RandomSampler, TensorDictReplayBuffer
from torchrl.data.replay_buffers import Sampler

import torchrl_select.configs  # noqa: F401  (loads TorchRL's store and registers ours)
from torchrl_select import IntervalSampler, TopKRewardSampler

CONF = Path(__file__).resolve().parents[2] / "conf"
SAMPLER_OPTIONS = sorted(p.stem for p in (CONF / "sampler").glob("*.yaml"))
STORE_NODES = {"topk_reward": TopKRewardSampler, "interval_reward": IntervalSampler}


def compose_sampler(option: str, *overrides: str):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose(overrides=[f"+sampler={option}", *overrides]).sampler


def sample_from(sampler: Sampler) -> TensorDict:
    rb = TensorDictReplayBuffer(storage=LazyTensorStorage(100), sampler=sampler, batch_size=8)
    rb.extend(
        TensorDict(next=TensorDict(reward=torch.randn(100, 1), batch_size=[100]), batch_size=[100])
    )
    return rb.sample()


def test_the_group_has_the_three_arms():
    assert set(SAMPLER_OPTIONS) >= {"uniform", "topk", "interval"}


@pytest.mark.parametrize("option", SAMPLER_OPTIONS)
def test_every_option_composes_and_samples_with_torchrl_store_loaded(option):
    sampler = instantiate(compose_sampler(option))
    assert isinstance(sampler, Sampler)
    assert sample_from(sampler).shape == (8,)


def test_uniform_is_torchrl_random_sampler():
    assert type(instantiate(compose_sampler("uniform"))) is RandomSampler


@pytest.mark.parametrize(("node", "cls"), list(STORE_NODES.items()))
def test_torchrl_store_nodes(node, cls):
    sampler = instantiate(compose_sampler(node, "sampler.T=3"))
    assert type(sampler) is cls and sampler.T == 3 and sampler.reward_key == ("next", "reward")
    assert sample_from(sampler).shape == (8,)


def test_yaml_key_list_becomes_a_nested_key():
    sampler = instantiate(compose_sampler("topk", "sampler.reward_key=[next,reward]"))
    assert sampler.reward_key == ("next", "reward")


@pytest.mark.parametrize("option", ["topk", "interval", "topk_reward"])
def test_bad_value_fails_at_instantiation_naming_it(option):
    with pytest.raises(InstantiationException, match="T must be an int >= 1, got 0"):
        instantiate(compose_sampler(option, "sampler.T=0"))


def test_store_schema_rejects_typos_and_wrong_types():
    with pytest.raises(ConfigCompositionException, match="Could not override 'sampler.TT'"):
        compose_sampler("topk_reward", "sampler.TT=2")
    with pytest.raises(ConfigCompositionException, match="Error merging override sampler.T=two"):
        compose_sampler("topk_reward", "sampler.T=two")


@pytest.mark.parametrize("option", [o for o in SAMPLER_OPTIONS if o[-1].isdigit()])
def test_arm_presets_are_their_base_with_that_T(option):
    base, T = option.rstrip("0123456789"), int(option[len(option.rstrip("0123456789")) :])
    sampler = instantiate(compose_sampler(option))
    reference = instantiate(compose_sampler(base, f"sampler.T={T}"))
    assert repr(sampler) == repr(reference)
