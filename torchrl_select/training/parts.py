"""The parts of a run, built from the composed config: env, networks, exploration, learner,
replay buffer and collector.

The config groups are instantiated before any environment exists, so a bad option fails in a
second. A network preset (``conf/network/``) is ``(observation_dim, action_spec, **keys) ->
(actor, critic)``; an algorithm (``conf/algo/``) is ``(actor, critic, optim_cfg, *,
action_spec, compile, **keys) -> Learner``.
"""

from __future__ import annotations

import copy
import difflib
import functools
import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from hydra.utils import instantiate
from omegaconf import DictConfig
from tensordict import TensorDictBase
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
    OrnsteinUhlenbeckProcessModule,
    ProbabilisticActor,
    TanhModule,
    TanhNormal,
    ValueOperator,
)
from torchrl.objectives import DDPGLoss, LossModule, SACLoss, SoftUpdate, TD3Loss
from torchrl.objectives.utils import TargetNetUpdater

from torchrl_select.training.config import EVAL_SEED_OFFSET, ConfigError

log = logging.getLogger(__name__)
# Gymnasium's own HalfCheetah asset uses this deprecated MuJoCo attribute; not ours to fix.
_KNOWN_MUJOCO_WARNINGS = ("compiler attribute 'settotalmass' is deprecated",)


def _mujoco_warning(message: str) -> None:
    known = any(message.startswith(k) for k in _KNOWN_MUJOCO_WARNINGS)
    log.log(logging.DEBUG if known else logging.WARNING, "MuJoCo: %s", message)


def route_mujoco_warnings() -> None:
    """Sends MuJoCo's warnings to the run's log (not stderr and a ``MUJOCO_LOG.TXT``)."""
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

    def _reset(
        self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase
    ) -> TensorDictBase:
        return tensordict_reset

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        self.steps_since_reset = [steps + 1 for steps in self.steps_since_reset]
        return next_tensordict


def reset_snapshot(env: EnvBase) -> ResetSnapshot | None:
    """The :class:`ResetSnapshot` among ``env``'s transforms, or ``None``."""
    transform = env.transform if isinstance(env, TransformedEnv) else None
    found = transform if isinstance(transform, Compose) else [transform]
    return next((t for t in found if isinstance(t, ResetSnapshot)), None)


def make_env(
    env_cfg: DictConfig,
    seed: int,
    *,
    device: str = "cpu",
    resumable: bool = False,
    num_envs: int = 1,
) -> EnvBase:
    """``GymEnv(env.name)``, seeded, with ``InitTracker`` (the OU noise resets on it),
    ``StepCounter(env.max_episode_steps)``, float32 observations, ``RewardSum`` and, when
    ``resumable`` (the training env), a :class:`ResetSnapshot` for an exact resume.

    With ``num_envs > 1`` the base is TorchRL's ``GymWrapper`` over Gymnasium's
    ``SyncVectorEnv`` (of TorchRL's batched modes the fastest here: ``benchmarks/
    bench_collection.py --num-envs``), batch size ``[num_envs]``, sub-env ``i`` seeded
    ``seed + i``, resetting only the sub-envs whose episode ended (``AutoresetMode.DISABLED``).
    """
    route_mujoco_warnings()
    try:
        with set_gym_backend(env_cfg.library):
            base = _gym_env(env_cfg, device, num_envs)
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


def _gym_env(env_cfg: DictConfig, device: str, num_envs: int) -> EnvBase:
    if num_envs == 1:
        return GymEnv(env_cfg.name, device=device)
    if env_cfg.library != "gymnasium":
        raise ConfigError(
            f"Config key 'env.library={env_cfg.library}': {num_envs} envs stepped together "
            "(collector.num_envs, logger.eval_episodes) need library=gymnasium."
        )
    import gymnasium

    make = functools.partial(gymnasium.make, env_cfg.name, disable_env_checker=True)
    vector = gymnasium.vector.SyncVectorEnv(
        [make] * num_envs, autoreset_mode=gymnasium.vector.AutoresetMode.DISABLED
    )
    return GymWrapper(vector, device=device)


# --------------------------------------------------------------------------- networks


ACTIVATIONS: dict[str, type[nn.Module]] = {
    "relu": nn.ReLU,
    "tanh": nn.Tanh,
    "leaky_relu": nn.LeakyReLU,
    "elu": nn.ELU,
}


def _activation(name: str) -> type[nn.Module]:
    if name not in ACTIVATIONS:
        raise ValueError(
            f"Config key 'network.activation' must be one of {sorted(ACTIVATIONS)}, got {name!r}."
        )
    return ACTIVATIONS[name]


def _tanh_actor(net: nn.Module, action_spec: TensorSpec) -> TensorDictSequential:
    # TanhModule maps (-inf, inf) onto the spec's [low, high] box.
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
    act = _activation(activation)
    action_dim = action_spec.shape[-1]
    actor_net = MLP(
        in_features=observation_dim,
        out_features=action_dim,
        num_cells=list(hidden_sizes),
        activation_class=act,
    )
    return _tanh_actor(actor_net, action_spec), _mlp_critic(
        observation_dim + action_dim, hidden_sizes, act
    )


def _mlp_critic(
    in_features: int, hidden_sizes: Sequence[int], act: type[nn.Module]
) -> ValueOperator:
    net = MLP(
        in_features=in_features, out_features=1, num_cells=list(hidden_sizes), activation_class=act
    )
    return ValueOperator(net, in_keys=["observation", "action"])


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
    action box. It samples under ``ExplorationType.RANDOM`` and acts deterministically under
    ``ExplorationType.DETERMINISTIC``.
    """
    act = _activation(activation)
    action_dim = action_spec.shape[-1]
    actor_net = nn.Sequential(
        MLP(
            in_features=observation_dim,
            out_features=2 * action_dim,
            num_cells=list(hidden_sizes),
            activation_class=act,
        ),
        NormalParamExtractor(
            scale_mapping=f"biased_softplus_{default_policy_scale}", scale_lb=scale_lb
        ),
    )
    actor = ProbabilisticActor(
        TensorDictModule(actor_net, in_keys=["observation"], out_keys=["loc", "scale"]),
        in_keys=["loc", "scale"],
        spec=action_spec,
        distribution_class=TanhNormal,
        distribution_kwargs={
            "low": action_spec.space.low,
            "high": action_spec.space.high,
            "tanh_loc": False,
        },
        default_interaction_type=ExplorationType.RANDOM,
    )
    return actor, _mlp_critic(observation_dim + action_dim, hidden_sizes, act)


class PaperCritic(nn.Module):
    """DDPG-paper critic: the state through one layer, the action joining at the second.

    ``Q(s, a) = W3 · relu(W2 · [relu(W1 · s), a])``.
    """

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
    actor_net = MLP(
        in_features=observation_dim,
        out_features=action_dim,
        num_cells=list(actor_hidden_sizes),
        activation_class=nn.ReLU,
    )
    critic_net = PaperCritic(observation_dim, action_dim, critic_state_hidden, critic_hidden)
    with torch.no_grad():
        for layer in (actor_net[-1], critic_net.out):
            layer.weight.uniform_(-final_layer_init, final_layer_init)
            layer.bias.uniform_(-final_layer_init, final_layer_init)
    return _tanh_actor(actor_net, action_spec), ValueOperator(
        critic_net, in_keys=["observation", "action"]
    )


# --------------------------------------------------------------------------- exploration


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

    TorchRL's OU module keeps its action in the box with a forward hook (``safe=True``):
    ``spec.is_in``, then ``spec.project`` (a clamp). Where the config leaves ``safe`` unset,
    the policy ends with that clamp instead: the same values for 0.02 ms per frame, against
    0.13 ms for the hook (HalfCheetah, 1 thread), and no state.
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


# --------------------------------------------------------------------------- learner


ACTOR_LOSS = "loss_actor"


class Learner:
    """One gradient step on a sampled batch, then a soft target update.

    Actor and critic are stepped together on the sum of their ``loss_*`` outputs, as in
    TorchRL's sota DDPG and SAC scripts (the actor loss reads a detached critic). TorchRL's
    sota TD3 steps the critic first, then the actor on the updated critic; this does not.

    Args:
        loss_module: a TorchRL loss whose ``loss_*`` outputs are summed and minimised.
        optimizer: optimizer over the loss module's trainable parameters.
        target_updater: TorchRL target-network updater (e.g. :class:`SoftUpdate`).

    Keyword Args:
        policy_update_delay (int, optional): the actor and the targets move on every ``d``-th
            update, the critic on every one. Defaults to ``1``.
        compile (bool, optional): wrap the step in :func:`torch.compile`. Defaults to ``False``.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.modules import MLP, Actor, ValueOperator
        >>> from torchrl.objectives import DDPGLoss, SoftUpdate
        >>> actor = Actor(MLP(in_features=3, out_features=1, num_cells=[8]))
        >>> critic = ValueOperator(
        ...     MLP(in_features=4, out_features=1, num_cells=[8]), in_keys=["observation", "action"]
        ... )
        >>> loss = DDPGLoss(actor, critic, delay_actor=True, delay_value=True)
        >>> learner = Learner(
        ...     loss, torch.optim.Adam(loss.parameters()), SoftUpdate(loss, eps=0.99),
        ...     policy_update_delay=2,
        ... )
        >>> batch = TensorDict(
        ...     observation=torch.randn(8, 3), action=torch.randn(8, 1),
        ...     next=TensorDict(observation=torch.randn(8, 3), reward=torch.randn(8, 1),
        ...                     done=torch.zeros(8, 1, dtype=torch.bool),
        ...                     terminated=torch.zeros(8, 1, dtype=torch.bool), batch_size=[8]),
        ...     batch_size=[8],
        ... )
        >>> _ = learner.update(batch), learner.update(batch)
        >>> learner.state_dict()
        {'updates': 2, 'policy_update_delay': 2}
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
        if isinstance(policy_update_delay, bool) or not isinstance(policy_update_delay, int):
            raise TypeError(
                "policy_update_delay must be an int >= 1, got "
                f"{policy_update_delay!r} of type {type(policy_update_delay).__name__}."
            )
        if policy_update_delay < 1:
            raise ValueError(f"policy_update_delay must be an int >= 1, got {policy_update_delay}.")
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


def _adam(
    loss_module: LossModule,
    critic_params: TensorDictBase,
    optim: DictConfig,
    extra_groups: tuple[dict, ...] = (),
) -> torch.optim.Adam:
    """Adam with the actor at ``optim.actor_lr`` and the critic at ``optim.critic_lr``."""
    critic_wd = optim.critic_weight_decay
    groups = [
        {
            "params": list(loss_module.actor_network_params.values(True, True)),
            "lr": optim.actor_lr,
            "weight_decay": optim.weight_decay,
        },
        {
            "params": list(critic_params.values(True, True)),
            "lr": optim.critic_lr,
            "weight_decay": optim.weight_decay if critic_wd is None else critic_wd,
        },
        *extra_groups,
    ]
    return torch.optim.Adam(groups, eps=optim.adam_eps, fused=optim.fused or None)


def _learner(
    loss_module: LossModule,
    critic_params: TensorDictBase,
    optim: DictConfig,
    extra_groups: tuple[dict, ...] = (),
    *,
    compile: bool,
) -> Learner:
    """What every algorithm shares: the value estimator, SoftUpdate, the Adam groups and the
    policy-update delay (``optim.policy_update_delay``)."""
    loss_module.make_value_estimator(gamma=optim.gamma)
    target_updater = SoftUpdate(loss_module, eps=optim.target_update_polyak)
    optimizer = _adam(loss_module, critic_params, optim, extra_groups)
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
    """DDPG: TorchRL's :class:`DDPGLoss` with target actor and critic, and :class:`SoftUpdate`.

    Args:
        actor: deterministic policy writing ``action``.
        critic: Q network writing ``state_action_value``.
        optim: the ``optim`` config node (``gamma``, ``loss_function``, learning rates,
            weight decays, ``target_update_polyak``, ``fused``, ``policy_update_delay``).
        action_spec: unused; part of the builder signature.
        delay_actor: keep a target actor. Defaults to ``True``.
        delay_value: keep a target critic. Defaults to ``True``.
        compile: compile the update step. Defaults to ``False``.
    """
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
    learned from ``alpha_init`` at ``alpha_lr`` unless ``fixed_alpha``.

    Raises:
        ValueError: ``actor`` is not a :class:`~torchrl.modules.ProbabilisticActor` (use
            ``network=tanh_normal_mlp``).
    """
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
    alpha_group = (
        ()
        if fixed_alpha
        else ({"params": [loss_module.log_alpha], "lr": alpha_lr, "weight_decay": 0.0},)
    )
    critic_params = loss_module.qvalue_network_params
    return _learner(loss_module, critic_params, optim, alpha_group, compile=compile)


# --------------------------------------------------------------------------- data


def make_collector(
    env: EnvBase,
    policy: TensorDictModuleBase,
    collector_cfg: DictConfig,
    *,
    device: torch.device,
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


def make_storage(rb_cfg: DictConfig) -> LazyTensorStorage:
    """``replay_buffer.storage``: ``lazy_tensor`` (RAM) or ``lazy_memmap``, of ``size`` rows."""
    if rb_cfg.storage == "lazy_memmap":
        return LazyMemmapStorage(rb_cfg.size, scratch_dir=rb_cfg.scratch_dir)
    return LazyTensorStorage(rb_cfg.size)


def make_replay_buffer(
    rb_cfg: DictConfig, sampler: Sampler, batch_size: int, seed: int
) -> TensorDictReplayBuffer:
    """Replay buffer over :func:`make_storage` with ``sampler``, its own generator seeded."""
    return TensorDictReplayBuffer(
        storage=make_storage(rb_cfg),
        sampler=sampler,
        batch_size=batch_size,
        prefetch=rb_cfg.prefetch or None,
        generator=torch.Generator().manual_seed(seed),
    )


# --------------------------------------------------------------------------- build


def available_devices() -> list[str]:
    """The ``device`` values this machine can run: ``auto``, ``cpu``, and CUDA / MPS if present."""
    names = ["auto", "cpu"]
    if torch.cuda.is_available():
        names += ["cuda", *(f"cuda:{i}" for i in range(torch.cuda.device_count()))]
    if torch.backends.mps.is_available():
        names.append("mps")
    return names


def resolve_device(name: str) -> torch.device:
    """``auto`` picks CUDA, then MPS, then CPU; another value must name a device that exists.

    Raises:
        ConfigError: the device does not exist here (the message lists those that do).
    """
    if name == "auto":
        if torch.cuda.is_available():
            return torch.device("cuda")
        return torch.device("mps" if torch.backends.mps.is_available() else "cpu")
    try:
        device = torch.device(name)
    except RuntimeError as err:
        raise ConfigError(f"Config key 'device={name}': {err}") from err
    allowed = available_devices()
    if str(device) not in allowed:
        raise ConfigError(
            f"Config key 'device={name}': no such device on this machine; allowed here: "
            f"{', '.join(allowed)}."
        )
    return device


def instantiate_group(cfg: DictConfig, group: str, **kwargs: Any) -> Any:
    """``hydra.utils.instantiate(cfg[group])``, re-raising errors with the group's name."""
    try:
        return instantiate(cfg[group], **kwargs)
    except Exception as err:  # Hydra wraps constructor errors; keep the message, add the key
        cause = err.__cause__ if err.__cause__ is not None else err
        raise ConfigError(f"Config group '{group}' ({cfg[group]._target_}): {cause}") from err


def call_builder(group: str, builder: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
    """Calls a partially instantiated builder, naming the config group when it rejects a key."""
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


@dataclass
class Builders:
    """The config groups, instantiated (samplers fully, the rest as partial builders)."""

    sampler: Sampler
    exploration: functools.partial
    network: functools.partial
    algo: functools.partial


def instantiate_groups(cfg: DictConfig) -> Builders:
    """Instantiates the ``sampler``, ``exploration``, ``network`` and ``algo`` groups (no env)."""
    return Builders(
        sampler=instantiate_group(cfg, "sampler"),
        exploration=instantiate_group(cfg, "exploration"),
        network=instantiate_group(cfg, "network"),
        algo=instantiate_group(cfg, "algo"),
    )


def build(cfg: DictConfig, builders: Builders, device: torch.device) -> Parts:
    """The run's :class:`Parts` from the validated config and :func:`instantiate_groups`'
    builders; no environment step is taken."""
    k = cfg.collector.num_envs
    env = make_env(cfg.env, cfg.seed, resumable=True, num_envs=k)  # ResetSnapshot: exact resume
    # one env per eval episode, stepped together (train.evaluate)
    eval_env = make_env(cfg.env, cfg.seed + EVAL_SEED_OFFSET, num_envs=cfg.logger.eval_episodes)
    action_spec = env.action_spec_unbatched
    obs_dim = env.observation_spec["observation"].shape[-1]
    actor, critic = call_builder("network", builders.network, obs_dim, action_spec)
    actor, critic = actor.to(device), critic.to(device)
    noise, policy = call_builder(
        "exploration", exploration_parts, builders.exploration, actor, action_spec, device
    )
    learner = call_builder(
        "algo",
        builders.algo,
        actor,
        critic,
        cfg.optim,
        action_spec=action_spec,
        compile=cfg.compile,
    )
    replay_buffer = make_replay_buffer(
        cfg.replay_buffer, builders.sampler, cfg.optim.batch_size, cfg.seed
    )
    collector = make_collector(env, policy, cfg.collector, device=device)
    return Parts(env, eval_env, actor, critic, noise, policy, learner, replay_buffer, collector)
