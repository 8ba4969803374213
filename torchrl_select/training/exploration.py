"""Exploration: the collector's policy (actor, then noise), and the ``exploration=none`` option.

SAC's tanh-Normal actor samples its action when the collector runs it
(``ExplorationType.RANDOM``) and returns its mode at evaluation
(``ExplorationType.DETERMINISTIC``), so it needs no noise module. The loop anneals every
exploration module with ``step(frames)``; this one has nothing to anneal.
"""

from __future__ import annotations

import functools

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictModuleBase, TensorDictSequential
from torchrl.data import Bounded, TensorSpec
from torchrl.modules import OrnsteinUhlenbeckProcessModule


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


def exploration_parts(
    builder: functools.partial,
    actor: TensorDictModuleBase,
    action_spec: TensorSpec,
    device: torch.device | None = None,
) -> tuple[TensorDictModuleBase, TensorDictSequential]:
    """Builds the exploration module and the collector's policy: ``actor``, then the noise.

    TorchRL's OrnsteinUhlenbeckProcessModule keeps its noisy action inside the action box with
    a forward hook (``safe=True``, its default): ``spec.is_in``, then ``spec.project``, which
    is ``torch.clamp`` into the box. Where the config leaves ``safe`` unset, the module is
    built with ``safe=False`` and the policy ends with that clamp instead: the same values (a
    clamp leaves an action inside the box as it is) for 0.02 ms per frame, where the hook took
    0.13 (HalfCheetah, 1 thread, thread CPU time). The clamp holds no state, so the policy's
    ``state_dict`` does not change. A ``safe`` set in the config is obeyed as it is.

    Args:
        builder: the instantiated ``exploration`` group (a partial taking ``spec``, ``device``).
        actor: the deterministic actor (writes ``action``).
        action_spec: the environment's unbatched action spec.
        device: device of the policy.

    Returns:
        The exploration module (``noise.step(frames)`` anneals it) and the policy.
    """
    clamp_here = (
        getattr(builder, "func", None) is OrnsteinUhlenbeckProcessModule
        and "safe" not in builder.keywords
        and isinstance(action_spec, Bounded)
    )
    if not clamp_here:
        noise = builder(spec=action_spec, device=device)
        return noise, TensorDictSequential(actor, noise)
    noise = builder(spec=action_spec, device=device, safe=False)
    low, high = (bound.to(device) for bound in (action_spec.space.low, action_spec.space.high))
    key = noise.in_keys[0]
    clamp = functools.partial(torch.clamp, min=low, max=high)
    return noise, TensorDictSequential(
        actor, noise, TensorDictModule(clamp, in_keys=[key], out_keys=[key])
    )
