"""The parts of a run, built from the composed config: env, networks, exploration, learner,
replay buffer and collector.

The config groups are instantiated before any environment exists, so a bad option fails in a
second. A network preset (``conf/network/``) is ``(observation_dim, action_spec, **keys) ->
(actor, critic)``; an algorithm (``conf/algo/``) is ``(actor, critic, optim_cfg, *,
action_spec, compile, **keys) -> Learner``.
"""

from __future__ import annotations

import copy
import functools
import logging
import os
import shutil
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import torch
from hydra.utils import instantiate
from omegaconf import DictConfig
from tensordict import NestedKey, TensorDictBase
from tensordict.nn import (
    NormalParamExtractor,
    TensorDictModule,
    TensorDictModuleBase,
    TensorDictSequential,
)
from torch import nn
from torchrl.collectors import Collector
from torchrl.data import (
    Bounded,
    LazyMemmapStorage,
    LazyTensorStorage,
    TensorDictReplayBuffer,
    TensorSpec,
)
from torchrl.data.replay_buffers import Sampler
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
from torchrl.envs.libs.gym import GymEnv, GymWrapper, set_gym_backend
from torchrl.envs.utils import ExplorationType
from torchrl.modules import (
    MLP,
    AdditiveGaussianModule,
    OrnsteinUhlenbeckProcessModule,
    ProbabilisticActor,
    TanhModule,
    TanhNormal,
    ValueOperator,
)
from torchrl.objectives import DDPGLoss, LossModule, SACLoss, SoftUpdate, TD3Loss
from torchrl.objectives.utils import TargetNetUpdater

from torchrl_select.training.config import EVAL_SEED_OFFSET, GROUPS, ConfigError, unknown_env

log = logging.getLogger(__name__)
REWARD_KEY = ("next", "reward")
# Gymnasium's own HalfCheetah asset uses this deprecated MuJoCo attribute; not ours to fix.
_KNOWN_MUJOCO_WARNING = "compiler attribute 'settotalmass' is deprecated"


def route_mujoco_warnings() -> None:
    """Sends MuJoCo's warnings to the run's log (not stderr and a ``MUJOCO_LOG.TXT``)."""
    try:
        import mujoco
    except ImportError:  # not a MuJoCo task
        return

    def warn(message: str) -> None:
        known = message.startswith(_KNOWN_MUJOCO_WARNING)
        log.log(logging.DEBUG if known else logging.WARNING, "MuJoCo: %s", message)

    mujoco.set_mju_user_warning(warn)


def gym_generators(env: EnvBase) -> list[np.random.Generator]:
    """The NumPy generators of the Gymnasium env inside TorchRL's ``GymEnv`` (transformed or
    not): one, or one per sub-env of a vector env (:func:`make_env` with ``num_envs > 1``)."""
    base = env.base_env if isinstance(env, TransformedEnv) else env
    if base.batch_size:  # Gymnasium's SyncVectorEnv
        return [sub.unwrapped.np_random for sub in base._env.envs]
    return [base._env.unwrapped.np_random]


class ResetSnapshot(Transform):
    """Records each Gymnasium generator's state before its env resets and the steps since, so
    a checkpoint taken right after an episode ended can replay that reset on resume. One entry
    per sub-env of a vector env; a partial reset (``"_reset"``) records the envs it resets. It
    draws nothing: the env's output is unchanged."""

    def __init__(self) -> None:
        super().__init__()
        self.before_reset: list[dict | None] = []
        self.steps_since_reset: list[int] = []

    def _reset_env_preprocess(self, tensordict: TensorDictBase | None) -> TensorDictBase | None:
        generators = gym_generators(self.parent)
        if len(self.before_reset) != len(generators):
            self.before_reset = [None] * len(generators)
            self.steps_since_reset = [0] * len(generators)
        mask = None if tensordict is None else tensordict.get("_reset", None)
        resets = [True] * len(generators) if mask is None else mask.reshape(-1).tolist()
        for i, (generator, reset) in enumerate(zip(generators, resets, strict=True)):
            if reset:
                self.before_reset[i] = copy.deepcopy(generator.bit_generator.state)
                self.steps_since_reset[i] = 0
        return tensordict

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        self.steps_since_reset = [steps + 1 for steps in self.steps_since_reset]
        return next_tensordict


def reset_snapshot(env: EnvBase) -> ResetSnapshot | None:
    """The :class:`ResetSnapshot` among ``env``'s transforms, or ``None``."""
    transform = env.transform if isinstance(env, TransformedEnv) else None
    found = transform if isinstance(transform, Compose) else [transform]
    return next((t for t in found if isinstance(t, ResetSnapshot)), None)


def make_env(
    env_cfg: DictConfig, seed: int, *, resumable: bool = False, num_envs: int = 1
) -> EnvBase:
    """``GymEnv(env.name)``, seeded, with ``InitTracker`` (the OU noise resets on it),
    ``StepCounter(env.max_episode_steps)``, float32 observations, ``RewardSum`` and, when
    ``resumable`` (the training env), a :class:`ResetSnapshot` for an exact resume.

    With ``num_envs > 1`` the base is TorchRL's ``GymWrapper`` over Gymnasium's
    ``SyncVectorEnv`` (of TorchRL's batched modes the fastest here: ``benchmarks/
    bench_collection.py --num-envs``), batch size ``[num_envs]``, sub-env ``i`` seeded
    ``seed + i``, resetting only the sub-envs whose episode ended (``AutoresetMode.DISABLED``).
    """
    transforms = [InitTracker(), StepCounter(env_cfg.max_episode_steps), DoubleToFloat()]
    transforms += [RewardSum(), *([ResetSnapshot()] if resumable else [])]
    env = TransformedEnv(_gym_env(env_cfg, num_envs), Compose(*transforms))
    env.set_seed(seed)
    return env


def make_eval_env(env_cfg: DictConfig, seed: int, *, num_envs: int = 1) -> EnvBase:
    """The base env of :func:`make_env` (the same sub-envs and seeds) with float32 observations
    only: :func:`~torchrl_select.training.train.evaluate` bounds and sums its episodes itself,
    and its actor draws no noise, so the training env's other transforms would only add a third
    to an evaluation's overhead (``benchmarks/bench_training.py --eval``); the same returns.

    Example:
        >>> from omegaconf import OmegaConf
        >>> cfg = OmegaConf.create({"name": "Pendulum-v1", "library": "gymnasium"})
        >>> env = make_eval_env(cfg, 5, num_envs=3)
        >>> env.reset()["observation"].dtype, env.batch_size
        (torch.float32, torch.Size([3]))
    """
    env = TransformedEnv(_gym_env(env_cfg, num_envs), DoubleToFloat())
    env.set_seed(seed)
    return env


def _gym_env(env_cfg: DictConfig, num_envs: int) -> EnvBase:
    if num_envs > 1 and env_cfg.library != "gymnasium":
        raise ConfigError(
            f"Config key 'env.library={env_cfg.library}': {num_envs} envs stepped together "
            "(collector.num_envs, logger.eval_episodes) need library=gymnasium."
        )
    route_mujoco_warnings()
    try:
        with set_gym_backend(env_cfg.library):
            if num_envs == 1:
                return GymEnv(env_cfg.name, device="cpu")
            make = functools.partial(gymnasium.make, env_cfg.name, disable_env_checker=True)
            vector = gymnasium.vector.SyncVectorEnv(
                [make] * num_envs, autoreset_mode=gymnasium.vector.AutoresetMode.DISABLED
            )
            return GymWrapper(vector, device="cpu")
    except gymnasium.error.UnregisteredEnv as err:  # NameNotFound, VersionNotFound, …
        raise unknown_env(env_cfg.name, err) from err


ACTIVATIONS = {"relu": nn.ReLU, "tanh": nn.Tanh, "leaky_relu": nn.LeakyReLU, "elu": nn.ELU}


def _mlp(in_features: int, out_features: int, hidden_sizes: Sequence[int], activation: str) -> MLP:
    if activation not in ACTIVATIONS:
        raise ValueError(
            f"Config key 'network.activation' must be one of {sorted(ACTIVATIONS)}, "
            f"got {activation!r}."
        )
    return MLP(
        in_features=in_features,
        out_features=out_features,
        num_cells=list(hidden_sizes),
        activation_class=ACTIVATIONS[activation],
    )


def _tanh_actor(net: nn.Module, action_spec: TensorSpec) -> TensorDictSequential:
    return TensorDictSequential(
        TensorDictModule(net, in_keys=["observation"], out_keys=["param"]),
        TanhModule(in_keys=["param"], out_keys=["action"], spec=action_spec),
    )


def sota_mlp(
    observation_dim: int,
    action_spec: TensorSpec,
    *,
    hidden_sizes: Sequence[int] = (256, 256),
    activation: str = "relu",
) -> tuple[TensorDictSequential, ValueOperator]:
    """TorchRL's sota DDPG networks ``(actor, critic)``: MLPs of ``hidden_sizes`` with
    ``activation`` (a key of :data:`ACTIVATIONS`), the critic on ``[observation, action]``."""
    action_dim = action_spec.shape[-1]
    actor = _tanh_actor(_mlp(observation_dim, action_dim, hidden_sizes, activation), action_spec)
    critic_net = _mlp(observation_dim + action_dim, 1, hidden_sizes, activation)
    return actor, ValueOperator(critic_net, in_keys=["observation", "action"])


def tanh_normal_mlp(
    observation_dim: int,
    action_spec: TensorSpec,
    *,
    hidden_sizes: Sequence[int] = (256, 256),
    activation: str = "relu",
    default_policy_scale: float = 1.0,
    scale_lb: float = 0.1,
) -> tuple[ProbabilisticActor, ValueOperator]:
    """TorchRL's sota SAC networks: a tanh-Normal actor and the :func:`sota_mlp` critic.

    The actor MLP writes ``loc`` and ``scale`` (``biased_softplus``, ``default_policy_scale``
    at zero, floored at ``scale_lb``); :class:`TanhNormal` squashes the Gaussian into the
    action box. It samples, except under ``ExplorationType.DETERMINISTIC``.
    """
    action_dim, box = action_spec.shape[-1], action_spec.space
    actor_net = nn.Sequential(
        _mlp(observation_dim, 2 * action_dim, hidden_sizes, activation),
        NormalParamExtractor(
            scale_mapping=f"biased_softplus_{default_policy_scale}", scale_lb=scale_lb
        ),
    )
    actor = ProbabilisticActor(
        TensorDictModule(actor_net, in_keys=["observation"], out_keys=["loc", "scale"]),
        in_keys=["loc", "scale"],
        spec=action_spec,
        distribution_class=TanhNormal,
        distribution_kwargs={"low": box.low, "high": box.high, "tanh_loc": False},
        default_interaction_type=ExplorationType.RANDOM,
    )
    critic_net = _mlp(observation_dim + action_dim, 1, hidden_sizes, activation)
    return actor, ValueOperator(critic_net, in_keys=["observation", "action"])


class PaperCritic(nn.Module):
    """DDPG-paper critic, the action joining at the second layer:
    ``Q(s, a) = W3 · relu(W2 · [relu(W1 · s), a])``."""

    def __init__(self, observation_dim: int, action_dim: int, state_hidden: int, hidden: int):
        super().__init__()
        self.state_layer = nn.Linear(observation_dim, state_hidden)
        self.joint_layer = nn.Linear(state_hidden + action_dim, hidden)
        self.out = nn.Linear(hidden, 1)

    def forward(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        h = torch.relu(self.state_layer(observation))
        h = torch.relu(self.joint_layer(torch.cat([h, action], dim=-1)))
        return self.out(h)


def ddpg_paper(
    observation_dim: int,
    action_spec: TensorSpec,
    *,
    actor_hidden_sizes: Sequence[int] = (400, 300),
    critic_state_hidden: int = 400,
    critic_hidden: int = 300,
    final_layer_init: float = 3e-3,
) -> tuple[TensorDictSequential, ValueOperator]:
    """Networks of Lillicrap et al. (2016), without batch norm: the actor ``observation →
    400 → 300 → tanh(action)``, the critic a :class:`PaperCritic`; both output layers start
    uniform in ``±final_layer_init``."""
    action_dim = action_spec.shape[-1]
    actor_net = _mlp(observation_dim, action_dim, actor_hidden_sizes, "relu")
    critic_net = PaperCritic(observation_dim, action_dim, critic_state_hidden, critic_hidden)
    with torch.no_grad():
        for layer in (actor_net[-1], critic_net.out):
            layer.weight.uniform_(-final_layer_init, final_layer_init)
            layer.bias.uniform_(-final_layer_init, final_layer_init)
    critic = ValueOperator(critic_net, in_keys=["observation", "action"])
    return _tanh_actor(actor_net, action_spec), critic


class NoExploration(TensorDictModuleBase):
    """Returns its input unchanged; :meth:`step` does nothing."""

    in_keys: list = []
    out_keys: list = []

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        return tensordict

    def step(self, frames: int = 1) -> None:
        pass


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
    """The exploration module (``noise.step(frames)`` anneals it) and the collector's policy:
    ``actor``, then the noise.

    TorchRL's noise modules keep their action in the box with a forward hook (``safe=True``):
    ``spec.is_in``, then ``spec.project`` (a clamp). Where the config leaves ``safe`` unset and
    the box is bounded, the hook is left out for the same values at less cost:

    - OU: the policy ends with that clamp instead, 0.02 ms per frame against 0.13 ms for the
      hook (HalfCheetah, 1 thread), and no state;
    - Gaussian: its noise step projects onto the box already, so the hook's second projection
      never moves an action; leaving it out saves about 0.12 ms per frame (HalfCheetah's
      actor, 1 thread, CPU clock, median of 5 rounds on a loaded machine).
    """
    func = getattr(builder, "func", None)
    unhooked = (
        func in (OrnsteinUhlenbeckProcessModule, AdditiveGaussianModule)
        and "safe" not in builder.keywords
        and isinstance(action_spec, Bounded)
    )
    noise = builder(spec=action_spec, device=device, **({"safe": False} if unhooked else {}))
    if not (unhooked and func is OrnsteinUhlenbeckProcessModule):
        return noise, TensorDictSequential(actor, noise)
    low, high = (bound.to(device) for bound in (action_spec.space.low, action_spec.space.high))
    key = noise.in_keys[0]
    clamp = functools.partial(torch.clamp, min=low, max=high)
    return noise, TensorDictSequential(
        actor, noise, TensorDictModule(clamp, in_keys=[key], out_keys=[key])
    )


ACTOR_LOSS = "loss_actor"


class Learner:
    """One gradient step on a sampled batch, then a soft target update.

    Actor and critic are stepped together on the sum of their ``loss_*`` outputs, as in
    TorchRL's sota DDPG and SAC scripts (the actor loss reads a detached critic). TorchRL's
    sota TD3 steps the critic first, then the actor on the updated critic; this does not. With
    ``policy_update_delay=d`` the actor and the targets (``target_updater``) move on every
    ``d``-th update, the critic on every one; ``compile`` wraps the step in :func:`torch.compile`.

    Examples:
        >>> actor, critic = sota_mlp(3, Bounded(-1.0, 1.0, shape=(1,)), hidden_sizes=[8])
        >>> loss = DDPGLoss(actor, critic, delay_actor=True, delay_value=True)
        >>> optimizer = torch.optim.Adam(loss.parameters())
        >>> learner = Learner(loss, optimizer, SoftUpdate(loss, eps=0.99), policy_update_delay=2)
        >>> learner.state_dict()
        {'updates': 0, 'policy_update_delay': 2}
    """

    def __init__(
        self,
        loss_module: LossModule,
        optimizer: torch.optim.Optimizer,
        target_updater: TargetNetUpdater,
        *,
        policy_update_delay: int = 1,
        compile: bool = False,
    ) -> None:
        if not isinstance(policy_update_delay, int) or policy_update_delay < 1:
            raise ValueError(
                f"policy_update_delay must be an int >= 1, got {policy_update_delay!r}."
            )
        self.loss_module = loss_module
        self.optimizer = optimizer
        self.target_updater = target_updater
        self.policy_update_delay = policy_update_delay
        self.updates = 0  #: calls of :meth:`update` so far (checkpointed)
        self._step: Callable[[TensorDictBase, bool], TensorDictBase] = (
            torch.compile(self._update) if compile else self._update
        )

    def _update(self, batch: TensorDictBase, update_actor: bool) -> TensorDictBase:
        self.optimizer.zero_grad(set_to_none=True)
        losses = self.loss_module(batch)
        total = sum(
            v
            for k, v in losses.items()
            if k.startswith("loss_") and (update_actor or k != ACTOR_LOSS)
        )
        total.backward()
        self.optimizer.step()
        if update_actor:
            self.target_updater.step()
        return losses.detach()

    def update(self, batch: TensorDictBase) -> TensorDictBase:
        """One optimisation step on ``batch`` (the actor and targets only on a
        ``policy_update_delay``-th update); returns the detached losses."""
        self.updates += 1
        return self._step(batch, self.updates % self.policy_update_delay == 0)

    def state_dict(self) -> dict[str, int]:
        """The schedule (the networks and optimizer are checkpointed on their own)."""
        return {"updates": self.updates, "policy_update_delay": self.policy_update_delay}

    def load_state_dict(self, state: dict[str, int]) -> None:
        """Restores the update count; refuses a state saved with another delay."""
        if state["policy_update_delay"] != self.policy_update_delay:
            raise ValueError(
                f"The learner state was saved with policy_update_delay="
                f"{state['policy_update_delay']}, this learner has {self.policy_update_delay}."
            )
        self.updates = int(state["updates"])


def _learner(
    loss_module: LossModule,
    critic_params: TensorDictBase,
    optim: DictConfig,
    extra_groups: tuple[dict, ...] = (),
    *,
    compile: bool,
) -> Learner:
    """What every algorithm shares: the value estimator, SoftUpdate, Adam with the actor at
    ``optim.actor_lr`` and the critic at ``optim.critic_lr``, and ``optim.policy_update_delay``."""
    loss_module.make_value_estimator(gamma=optim.gamma)
    target_updater = SoftUpdate(loss_module, eps=optim.target_update_polyak)
    critic_wd = (
        optim.weight_decay if optim.critic_weight_decay is None else optim.critic_weight_decay
    )
    actor_weights = list(loss_module.actor_network_params.values(True, True))
    critic_weights = list(critic_params.values(True, True))
    groups = [
        {"params": actor_weights, "lr": optim.actor_lr, "weight_decay": optim.weight_decay},
        {"params": critic_weights, "lr": optim.critic_lr, "weight_decay": critic_wd},
        *extra_groups,
    ]
    optimizer = torch.optim.Adam(groups, eps=optim.adam_eps, fused=optim.fused or None)
    delay = optim.policy_update_delay
    return Learner(
        loss_module, optimizer, target_updater, policy_update_delay=delay, compile=compile
    )


def ddpg(
    actor: TensorDictModuleBase,
    critic: TensorDictModuleBase,
    optim: DictConfig,
    *,
    action_spec: TensorSpec | None = None,
    delay_actor: bool = True,
    delay_value: bool = True,
    compile: bool = False,
) -> Learner:
    """DDPG: TorchRL's :class:`DDPGLoss` with target actor and critic (``delay_actor``,
    ``delay_value``) and :class:`SoftUpdate`; ``action_spec`` is unused (the builder signature)."""
    loss_module = DDPGLoss(
        actor_network=actor,
        value_network=critic,
        loss_function=optim.loss_function,
        delay_actor=delay_actor,
        delay_value=delay_value,
    )
    return _learner(loss_module, loss_module.value_network_params, optim, compile=compile)


def td3(
    actor: TensorDictModuleBase,
    critic: TensorDictModuleBase,
    optim: DictConfig,
    *,
    action_spec: TensorSpec,
    num_qvalue_nets: int = 2,
    policy_noise: float = 0.2,
    noise_clip: float = 0.5,
    compile: bool = False,
) -> Learner:
    """TD3: TorchRL's :class:`TD3Loss` (``num_qvalue_nets`` critics, the target action
    smoothed by Gaussian ``policy_noise`` clipped to ``±noise_clip``); the actor and targets
    move every ``optim.policy_update_delay`` updates (``conf/algo/td3.yaml`` sets 2)."""
    loss_module = TD3Loss(
        actor_network=actor,
        qvalue_network=critic,
        action_spec=action_spec,
        num_qvalue_nets=num_qvalue_nets,
        policy_noise=policy_noise,
        noise_clip=noise_clip,
        loss_function=optim.loss_function,
        delay_actor=True,
        delay_qvalue=True,
    )
    return _learner(loss_module, loss_module.qvalue_network_params, optim, compile=compile)


def sac(
    actor: TensorDictModuleBase,
    critic: TensorDictModuleBase,
    optim: DictConfig,
    *,
    action_spec: TensorSpec,
    num_qvalue_nets: int = 2,
    alpha_init: float = 1.0,
    alpha_lr: float = 3e-4,
    fixed_alpha: bool = False,
    target_entropy: str | float = "auto",
    compile: bool = False,
) -> Learner:
    """SAC: TorchRL's :class:`SACLoss` (v2: twin critics, no value net), the temperature
    learned from ``alpha_init`` at ``alpha_lr`` unless ``fixed_alpha``. The actor must be a
    :class:`~torchrl.modules.ProbabilisticActor` (``network=tanh_normal_mlp``)."""
    if not isinstance(actor, ProbabilisticActor):
        raise ValueError(
            f"SAC needs a stochastic actor (a ProbabilisticActor, e.g. network=tanh_normal_mlp), "
            f"got {type(actor).__name__}."
        )
    loss_module = SACLoss(
        actor_network=actor,
        qvalue_network=critic,
        num_qvalue_nets=num_qvalue_nets,
        loss_function=optim.loss_function,
        alpha_init=alpha_init,
        fixed_alpha=fixed_alpha,
        target_entropy=target_entropy,
        action_spec=action_spec,
        delay_actor=False,
        delay_qvalue=True,
    )
    alpha = {"params": [loss_module.log_alpha], "lr": alpha_lr, "weight_decay": 0.0}
    extra = () if fixed_alpha else (alpha,)
    return _learner(loss_module, loss_module.qvalue_network_params, optim, extra, compile=compile)


def make_collector(
    env: EnvBase, policy: TensorDictModuleBase, collector_cfg: DictConfig, *, device: torch.device
) -> Collector:
    """Synchronous collector of ``frames_per_batch`` frames, random actions for the first
    ``init_random_frames``. It tracks no trajectory ids: the buffer never stores them, and
    tracking cost about 10 % of the collection time (benchmarks/bench_collection.py)."""
    return Collector(
        env,
        policy,
        frames_per_batch=collector_cfg.frames_per_batch,
        total_frames=collector_cfg.total_frames,
        init_random_frames=collector_cfg.init_random_frames,
        device=device,
        track_traj_ids=False,
    )


def make_replay_buffer(
    rb_cfg: DictConfig, sampler: Sampler, batch_size: int, seed: int
) -> TensorDictReplayBuffer:
    """A buffer of ``replay_buffer.size`` rows in RAM (``storage=lazy_tensor``) or in files
    (``lazy_memmap``) with ``sampler``, its own generator seeded."""
    if rb_cfg.storage == "lazy_memmap":
        storage = LazyMemmapStorage(rb_cfg.size, scratch_dir=rb_cfg.scratch_dir)
    else:
        storage = LazyTensorStorage(rb_cfg.size)
    return TensorDictReplayBuffer(
        storage=storage,
        sampler=sampler,
        batch_size=batch_size,
        prefetch=rb_cfg.prefetch or None,
        generator=torch.Generator().manual_seed(seed),
    )


def record_key(sampler: Sampler) -> NestedKey:
    """The key ``batch_rewards.csv`` records: the sampler's ``selection_key``, else the reward."""
    return getattr(sampler, "selection_key", None) or REWARD_KEY


def stored_keys(parts: Parts) -> list[NestedKey]:
    """Keys kept in the replay buffer, each once: what the loss reads, and :func:`record_key`."""
    keys = [k if isinstance(k, str) else tuple(k) for k in parts.learner.loss_module.in_keys]
    return list(dict.fromkeys([*keys, record_key(parts.replay_buffer.sampler)]))


def transition_bytes(parts: Parts) -> int:
    """Bytes of one stored transition: the :func:`stored_keys` of the env's fake transition."""
    return parts.env.fake_tensordict().select(*stored_keys(parts), strict=False).bytes()


def available_memory() -> int | None:
    """Bytes this process may still allocate, or ``None`` where that is unknown: Linux's
    ``MemAvailable``, lowered to the room left under a cgroup v2 memory limit (a container's,
    a Slurm job's); elsewhere the free pages ``os.sysconf`` knows."""
    room = None
    try:
        meminfo = Path("/proc/meminfo").read_text().splitlines()
        room = next(
            int(line.split()[1]) * 1024 for line in meminfo if line.startswith("MemAvailable:")
        )
    except (OSError, ValueError, IndexError, StopIteration):
        try:
            room = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (ValueError, OSError, AttributeError):
            return None
    try:
        limit = Path("/sys/fs/cgroup/memory.max").read_text().strip()
        if limit != "max":
            left = int(limit) - int(Path("/sys/fs/cgroup/memory.current").read_text())
            room = min(room, left)
    except (OSError, ValueError):
        pass
    return room


def check_buffer_fits(rb_cfg: DictConfig, transition_bytes: int) -> None:
    """Refuses a replay buffer that cannot fit where its storage puts it (both storages
    allocate the whole capacity at the first ``extend``): ``lazy_memmap`` files in the free
    disk space under ``scratch_dir``, else RAM in :func:`available_memory`.

    Raises:
        ConfigError: ``replay_buffer.size`` transitions of ``transition_bytes`` exceed the room.
    """
    need = rb_cfg.size * transition_bytes
    disk = " (or on disk: replay_buffer.storage=lazy_memmap replay_buffer.scratch_dir=<dir>)"
    if rb_cfg.storage == "lazy_memmap" and rb_cfg.scratch_dir:
        where = Path(rb_cfg.scratch_dir).expanduser().absolute()
        while not where.exists() and where != where.parent:
            where = where.parent
        room: int | None = shutil.disk_usage(where).free
        what, disk = f"free disk space under {where} (replay_buffer.scratch_dir)", ""
    else:
        room, what = available_memory(), "memory available"
    if room is None or need <= room:
        return
    raise ConfigError(
        f"Config key 'replay_buffer.size' ({rb_cfg.size:,} transitions of {transition_bytes} "
        f"bytes: {need / 1e9:,.1f} GB) does not fit in the {room / 1e9:,.1f} GB of {what}; "
        f"allowed here: at most {room // transition_bytes:,}{disk}."
    )


def resolve_device(name: str) -> torch.device:
    """``auto`` picks CUDA, then MPS, then CPU; another value must name a device that exists.

    Raises:
        ConfigError: the device does not exist here (the message lists those that do).
    """
    cuda, mps = torch.cuda.is_available(), torch.backends.mps.is_available()
    if name == "auto":
        return torch.device("cuda" if cuda else "mps" if mps else "cpu")
    device = torch.device(name)  # a name config.DEVICE allows
    allowed = ["auto", "cpu"]
    allowed += ["cuda", *(f"cuda:{i}" for i in range(torch.cuda.device_count()))] if cuda else []
    allowed += ["mps"] if mps else []
    if str(device) not in allowed:
        raise ConfigError(
            f"Config key 'device={name}': no such device on this machine; allowed here: "
            f"{', '.join(allowed)}."
        )
    return device


def instantiate_groups(cfg: DictConfig) -> dict[str, Any]:
    """The ``sampler``, ``exploration``, ``network`` and ``algo`` groups, instantiated (the
    sampler whole, the rest as partial builders) with no env; an error names the group."""
    groups = {}
    for group in GROUPS:
        try:
            groups[group] = instantiate(cfg[group])
        except Exception as err:  # Hydra wraps constructor errors; keep the message, add the key
            cause = err.__cause__ if err.__cause__ is not None else err
            raise ConfigError(f"Config group '{group}' ({cfg[group]._target_}): {cause}") from err
    return groups


def _call(group: str, builder: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
    """Calls a group's builder, naming the group when it rejects a key."""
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


def build(cfg: DictConfig, device: torch.device) -> Parts:
    """The run's :class:`Parts` from the validated config, the groups instantiated before any
    env; no env step is taken, and the replay buffer must fit (:func:`check_buffer_fits`)."""
    groups = instantiate_groups(cfg)
    env = make_env(cfg.env, cfg.seed, resumable=True, num_envs=cfg.collector.num_envs)
    eval_seed = cfg.seed + EVAL_SEED_OFFSET
    eval_env = make_eval_env(cfg.env, eval_seed, num_envs=cfg.logger.eval_episodes)
    spec = env.action_spec_unbatched
    obs_dim = env.observation_spec["observation"].shape[-1]
    actor, critic = _call("network", groups["network"], obs_dim, spec)
    actor, critic = actor.to(device), critic.to(device)
    noise, policy = _call(
        "exploration", exploration_parts, groups["exploration"], actor, spec, device
    )
    learner = _call(
        "algo", groups["algo"], actor, critic, cfg.optim, action_spec=spec, compile=cfg.compile
    )
    replay_buffer = make_replay_buffer(
        cfg.replay_buffer, groups["sampler"], cfg.optim.batch_size, cfg.seed
    )
    collector = make_collector(env, policy, cfg.collector, device=device)
    parts = Parts(env, eval_env, actor, critic, noise, policy, learner, replay_buffer, collector)
    check_buffer_fits(cfg.replay_buffer, transition_bytes(parts))
    return parts
