"""Environment builders: a Gymnasium task with TorchRL's usual transforms."""

from __future__ import annotations

from omegaconf import DictConfig
from torchrl.envs import (
    Compose,
    DoubleToFloat,
    EnvBase,
    InitTracker,
    RewardSum,
    StepCounter,
    TransformedEnv,
)
from torchrl.envs.libs.gym import GymEnv, set_gym_backend


def make_env(env_cfg: DictConfig, seed: int, *, device: str = "cpu") -> EnvBase:
    """Builds ``GymEnv(env.name)`` with float32 observations, a step counter and a return sum.

    ``InitTracker`` marks episode starts (the OU noise resets on it); ``StepCounter`` cuts
    episodes at ``env.max_episode_steps``; ``RewardSum`` writes ``episode_reward``.

    Args:
        env_cfg: the ``env`` config node (``name``, ``library``, ``max_episode_steps``).
        seed: seed of the environment's random generator.
        device: device of the environment's output tensors.

    Returns:
        The transformed, seeded environment.
    """
    with set_gym_backend(env_cfg.library):
        base = GymEnv(env_cfg.name, device=device)
    env = TransformedEnv(
        base,
        Compose(
            InitTracker(),
            StepCounter(env_cfg.max_episode_steps),
            DoubleToFloat(),
            RewardSum(),
        ),
    )
    env.set_seed(seed)
    return env
