"""Environment builders: a Gymnasium task with TorchRL's usual transforms."""

from __future__ import annotations

import difflib
import logging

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

from torchrl_select.training.schema import ConfigError

log = logging.getLogger(__name__)
# Gymnasium's own HalfCheetah asset uses this deprecated MuJoCo attribute; not ours to fix.
_KNOWN_MUJOCO_WARNINGS = ("compiler attribute 'settotalmass' is deprecated",)


def _mujoco_warning(message: str) -> None:
    known = any(message.startswith(k) for k in _KNOWN_MUJOCO_WARNINGS)
    log.log(logging.DEBUG if known else logging.WARNING, "MuJoCo: %s", message)


def route_mujoco_warnings() -> None:
    """Sends MuJoCo's warnings to this module's logger (the run's log) instead of stderr and a
    ``MUJOCO_LOG.TXT`` in the working directory; the one known deprecation goes to DEBUG."""
    try:
        import mujoco
    except ImportError:  # not a MuJoCo task
        return
    mujoco.set_mju_user_warning(_mujoco_warning)


def _unknown_env(name: str, err: Exception) -> ConfigError:
    try:
        from gymnasium.envs.registration import registry
    except ImportError:
        return ConfigError(f"Config key 'env.name={name}': {err}")
    near = difflib.get_close_matches(name, list(registry), n=3, cutoff=0.6)
    hint = f"Did you mean {', '.join(near)}?" if near else f"({err})"
    return ConfigError(f"Config key 'env.name={name}': Gymnasium has no such environment. {hint}")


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
    route_mujoco_warnings()
    try:
        with set_gym_backend(env_cfg.library):
            base = GymEnv(env_cfg.name, device=device)
    except Exception as err:
        if type(err).__module__.startswith("gymnasium") and "NotFound" in type(err).__name__:
            raise _unknown_env(env_cfg.name, err) from err
        raise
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
