"""Hydra config nodes for the samplers, registered in TorchRL's own ConfigStore.

Importing this module imports :mod:`torchrl.trainers.algorithms.configs` (Hydra is needed; it
takes a few seconds) and stores two nodes in its ``sampler`` group, beside TorchRL's ``random``,
``prioritized``, ``slice``…: ``topk_reward`` and ``interval_reward``. A TorchRL config-driven
trainer picks them in its defaults list (``- sampler@replay_buffer.sampler: topk_reward``) or on
the command line (``sampler@replay_buffer.sampler=topk_reward``). A trainer config that sets
``replay_buffer.sampler`` in its own body (TorchRL's DDPG example sets it to null) wins over
both, silently: ``examples/torchrl_trainer/config.yaml`` is a config that does not. The names
are chosen not to clash with TorchRL's nodes (nor with this project's
``conf/sampler/{topk,interval}.yaml``).

Examples:
    >>> from hydra.utils import instantiate
    >>> from omegaconf import OmegaConf
    >>> from torchrl_select.configs import TopKRewardSamplerConfig
    >>> cfg = OmegaConf.structured(TopKRewardSamplerConfig(T=3))
    >>> instantiate(cfg)
    TopKRewardSampler(T=3, reward_key=('next', 'reward'), check_finite=True, return_info=False)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from hydra.core.config_store import ConfigStore
from torchrl.trainers.algorithms.configs.data import SamplerConfig

TOPK_NODE = "topk_reward"
INTERVAL_NODE = "interval_reward"


@dataclass
class TopKRewardSamplerConfig(SamplerConfig):
    """Config of :class:`~torchrl_select.TopKRewardSampler`; every constructor argument a field."""

    _target_: str = "torchrl_select.TopKRewardSampler"
    T: int = 2
    reward_key: Any = field(default_factory=lambda: ["next", "reward"])
    check_finite: bool = True
    return_info: bool = False

    def __post_init__(self) -> None:
        super().__post_init__()


@dataclass
class IntervalSamplerConfig(TopKRewardSamplerConfig):
    """Config of :class:`~torchrl_select.IntervalSampler`; every constructor argument a field."""

    _target_: str = "torchrl_select.IntervalSampler"
    selected_batches: int = 1
    uniform_batches: int = 1


def register_configs(cs: ConfigStore | None = None) -> None:
    """Stores the sampler nodes in the ``sampler`` group of ``cs`` (Hydra's global store)."""
    cs = ConfigStore.instance() if cs is None else cs
    cs.store(group="sampler", name=TOPK_NODE, node=TopKRewardSamplerConfig)
    cs.store(group="sampler", name=INTERVAL_NODE, node=IntervalSamplerConfig)


register_configs()
