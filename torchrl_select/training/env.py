"""Environment builders: a Gymnasium task with TorchRL's usual transforms.

The training env also carries a :class:`ResetSnapshot`, which an exact resume needs
(:mod:`~torchrl_select.training.checkpoint`); it is added here, where the env is built, so
that checkpointing a run changes nothing in it.
"""

from __future__ import annotations

import copy
import difflib
import logging

import numpy as np
from omegaconf import DictConfig
from tensordict import TensorDictBase
from torchrl.envs import (
    Compose,
    DoubleToFloat,
    EnvBase,
    InitTracker,
    RewardSum,
    StepCounter,
    Transform,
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


def gym_generator(env: EnvBase) -> np.random.Generator:
    """The NumPy generator of the Gymnasium env inside TorchRL's ``GymEnv`` (transformed or not)."""
    base = env.base_env if isinstance(env, TransformedEnv) else env
    return base._env.unwrapped.np_random


class ResetSnapshot(Transform):
    """Records the Gymnasium generator's state before each reset and the steps since it.

    With it, a checkpoint taken right after an episode ended (the collector has already
    reset the env) can replay that reset on resume: same first observation, same generator.
    It reads the generator's state and draws nothing, so the env's output is unchanged.
    """

    def __init__(self) -> None:
        super().__init__()
        self.before_reset: dict | None = None
        self.steps_since_reset = 0

    def _reset_env_preprocess(self, tensordict: TensorDictBase | None) -> TensorDictBase | None:
        self.before_reset = copy.deepcopy(gym_generator(self.parent).bit_generator.state)
        self.steps_since_reset = 0
        return tensordict

    def _reset(
        self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase
    ) -> TensorDictBase:
        return tensordict_reset

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        self.steps_since_reset += 1
        return next_tensordict


def reset_snapshot(env: EnvBase) -> ResetSnapshot | None:
    """The :class:`ResetSnapshot` among ``env``'s transforms, or ``None``."""
    transform = env.transform if isinstance(env, TransformedEnv) else None
    found = transform if isinstance(transform, Compose) else [transform]
    return next((t for t in found if isinstance(t, ResetSnapshot)), None)


def make_env(
    env_cfg: DictConfig, seed: int, *, device: str = "cpu", resumable: bool = False
) -> EnvBase:
    """Builds ``GymEnv(env.name)`` with float32 observations, a step counter and a return sum.

    ``InitTracker`` marks episode starts (the OU noise resets on it); ``StepCounter`` cuts
    episodes at ``env.max_episode_steps``; ``RewardSum`` writes ``episode_reward``; with
    ``resumable``, a last :class:`ResetSnapshot` lets a checkpoint resume exactly.

    Args:
        env_cfg: the ``env`` config node (``name``, ``library``, ``max_episode_steps``).
        seed: seed of the environment's random generator.
        device: device of the environment's output tensors.
        resumable: add the :class:`ResetSnapshot` (the training env). Defaults to ``False``.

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
            *([ResetSnapshot()] if resumable else []),
        ),
    )
    env.set_seed(seed)
    return env
