"""Noise-free evaluation of the actor."""

from __future__ import annotations

import torch
from tensordict.nn import TensorDictModuleBase
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type


def evaluate(env: EnvBase, actor: TensorDictModuleBase, episodes: int, max_steps: int) -> float:
    """Mean return of ``episodes`` episodes of the deterministic actor.

    Args:
        env: the evaluation environment (its own seed; never the training env).
        actor: the policy without exploration noise.
        episodes: number of episodes to average.
        max_steps: cap on each episode's length.

    Returns:
        The mean undiscounted return.
    """
    returns = []
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        for _ in range(episodes):
            rollout = env.rollout(max_steps, actor, break_when_any_done=True)
            returns.append(rollout["next", "reward"].sum().item())
    return sum(returns) / len(returns)
