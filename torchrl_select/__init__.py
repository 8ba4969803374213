"""torchrl_select: reward-based data selection for TorchRL replay buffers.

The samplers plug into any :class:`~torchrl.data.ReplayBuffer` /
:class:`~torchrl.data.TensorDictReplayBuffer` and hence into any off-policy loss:

- :class:`TopKRewardSampler`: draw ``T`` batches' worth uniformly, keep the largest |reward|.
- :class:`IntervalSampler`: top-k and uniform batches take turns.
- :class:`TopKSampler`: the same selection over any stored scalar (e.g. a TD error).

Hydra config nodes for TorchRL's own ConfigStore live in :mod:`torchrl_select.configs`, which
is imported explicitly (Hydra is an optional dependency).
"""

from torchrl_select.interval import IntervalSampler
from torchrl_select.topk import TopKRewardSampler, TopKSampler

__all__ = ["IntervalSampler", "TopKRewardSampler", "TopKSampler"]
__version__ = "0.1.0"
