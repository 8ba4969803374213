"""torchrl_select: reward-based data selection for TorchRL replay buffers.

The samplers plug into any :class:`~torchrl.data.ReplayBuffer` /
:class:`~torchrl.data.TensorDictReplayBuffer` and hence into any off-policy loss:

- :class:`TopKRewardSampler`: draw ``T`` batches' worth uniformly, keep the largest |reward|.
- :class:`IntervalSampler`: top-k and uniform batches take turns.
- :class:`TopKSampler`: the same selection over any stored scalar (e.g. a TD error).

Hydra config nodes for TorchRL's own ConfigStore live in :mod:`torchrl_select.configs`, which
is imported explicitly (Hydra is an optional dependency).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from torchrl_select.interval import IntervalSampler
    from torchrl_select.topk import TopKRewardSampler, TopKSampler

__all__ = ["IntervalSampler", "TopKRewardSampler", "TopKSampler"]
__version__ = "0.1.0"

# Imported on first use, so that `python -m torchrl_select.analysis` does not pay for torchrl.
_HOMES = {
    "IntervalSampler": "torchrl_select.interval",
    "TopKRewardSampler": "torchrl_select.topk",
    "TopKSampler": "torchrl_select.topk",
}


def __getattr__(name: str):
    if name in _HOMES:
        return getattr(importlib.import_module(_HOMES[name]), name)
    raise AttributeError(f"module 'torchrl_select' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
