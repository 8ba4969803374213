"""Builds every part of a training run from the composed config, cheapest first.

Config groups with a ``_target_`` are instantiated before any environment exists, so a bad
sampler, exploration, network or algorithm option fails in a second, not after the
random-fill phase.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import torch
from hydra.utils import instantiate
from omegaconf import DictConfig
from tensordict.nn import TensorDictModuleBase, TensorDictSequential
from torchrl.collectors import Collector
from torchrl.data import TensorDictReplayBuffer
from torchrl.data.replay_buffers import Sampler
from torchrl.envs import EnvBase

from torchrl_select.training.data import make_collector, make_replay_buffer
from torchrl_select.training.env import make_env
from torchrl_select.training.exploration import exploration_parts
from torchrl_select.training.learner import Learner
from torchrl_select.training.schema import EVAL_SEED_OFFSET, ConfigError


def available_devices() -> list[str]:
    """The ``device`` values this machine can run: ``auto``, ``cpu``, and CUDA / MPS if present."""
    names = ["auto", "cpu"]
    if torch.cuda.is_available():
        names += ["cuda", *(f"cuda:{i}" for i in range(torch.cuda.device_count()))]
    if torch.backends.mps.is_available():
        names.append("mps")
    return names


def resolve_device(name: str) -> torch.device:
    """``auto`` picks CUDA, then MPS, then CPU; another value must name a device that exists.

    Raises:
        ConfigError: the device does not exist here (the message lists those that do).
    """
    if name == "auto":
        if torch.cuda.is_available():
            return torch.device("cuda")
        return torch.device("mps" if torch.backends.mps.is_available() else "cpu")
    try:
        device = torch.device(name)
    except RuntimeError as err:
        raise ConfigError(f"Config key 'device={name}': {err}") from err
    allowed = available_devices()
    if str(device) not in allowed:
        raise ConfigError(
            f"Config key 'device={name}': no such device on this machine; allowed here: "
            f"{', '.join(allowed)}."
        )
    return device


def instantiate_group(cfg: DictConfig, group: str, **kwargs: Any) -> Any:
    """``hydra.utils.instantiate(cfg[group])``, re-raising errors with the group's name."""
    try:
        return instantiate(cfg[group], **kwargs)
    except Exception as err:  # Hydra wraps constructor errors; keep the message, add the key
        cause = err.__cause__ if err.__cause__ is not None else err
        raise ConfigError(f"Config group '{group}' ({cfg[group]._target_}): {cause}") from err


def call_builder(group: str, builder: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
    """Calls a partially instantiated builder, naming the config group when it rejects a key."""
    try:
        return builder(*args, **kwargs)
    except TypeError as err:
        raise ConfigError(f"Config group '{group}': {err}") from err


@dataclass
class Parts:
    """Everything a run holds; the unit a checkpoint would save."""

    env: EnvBase
    eval_env: EnvBase
    actor: TensorDictModuleBase
    critic: TensorDictModuleBase
    noise: TensorDictModuleBase
    policy: TensorDictSequential
    learner: Learner
    replay_buffer: TensorDictReplayBuffer
    collector: Collector


@dataclass
class Builders:
    """The config groups, instantiated (samplers fully, the rest as partial builders)."""

    sampler: Sampler
    exploration: functools.partial
    network: functools.partial
    algo: functools.partial


def instantiate_groups(cfg: DictConfig) -> Builders:
    """Instantiates the ``sampler``, ``exploration``, ``network`` and ``algo`` groups (no env)."""
    return Builders(
        sampler=instantiate_group(cfg, "sampler"),
        exploration=instantiate_group(cfg, "exploration"),
        network=instantiate_group(cfg, "network"),
        algo=instantiate_group(cfg, "algo"),
    )


def build(cfg: DictConfig, builders: Builders, device: torch.device) -> Parts:
    """Builds envs, networks, learner, buffer and collector; no environment step is taken.

    Args:
        cfg: the validated config.
        builders: the output of :func:`instantiate_groups`.
        device: device of the networks and of the sampled batches.

    Returns:
        The :class:`Parts` of the run.
    """
    env = make_env(cfg.env, cfg.seed, resumable=True)  # its ResetSnapshot: exact resume
    eval_env = make_env(cfg.env, cfg.seed + EVAL_SEED_OFFSET)
    action_spec = env.action_spec_unbatched
    obs_dim = env.observation_spec["observation"].shape[-1]
    actor, critic = call_builder("network", builders.network, obs_dim, action_spec)
    actor, critic = actor.to(device), critic.to(device)
    noise, policy = call_builder(
        "exploration", exploration_parts, builders.exploration, actor, action_spec, device
    )
    learner = call_builder(
        "algo",
        builders.algo,
        actor,
        critic,
        cfg.optim,
        action_spec=action_spec,
        compile=cfg.compile,
    )
    replay_buffer = make_replay_buffer(
        cfg.replay_buffer, builders.sampler, cfg.optim.batch_size, cfg.seed
    )
    collector = make_collector(env, policy, cfg.collector, device=device)
    return Parts(env, eval_env, actor, critic, noise, policy, learner, replay_buffer, collector)
