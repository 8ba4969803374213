"""The ``exploration=none`` option: an identity module for actors that explore on their own.

SAC's tanh-Normal actor samples its action when the collector runs it
(``ExplorationType.RANDOM``) and returns its mode at evaluation
(``ExplorationType.DETERMINISTIC``), so it needs no noise module. The loop anneals every
exploration module with ``step(frames)``; this one has nothing to anneal.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.data import TensorSpec


class NoExploration(TensorDictModuleBase):
    """Returns its input unchanged; :meth:`step` does nothing.

    Examples:
        >>> from tensordict import TensorDict
        >>> module = NoExploration()
        >>> td = TensorDict({"action": torch.ones(2)})
        >>> (module(td)["action"] == 1).all().item()
        True
    """

    in_keys: list = []
    out_keys: list = []

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Returns ``tensordict`` as it is."""
        return tensordict

    def step(self, frames: int = 1) -> None:
        """Nothing to anneal."""


def no_exploration(
    spec: TensorSpec | None = None, device: torch.device | None = None
) -> NoExploration:
    """Builder of the ``exploration`` group; ``spec`` and ``device`` are accepted and unused."""
    return NoExploration()
