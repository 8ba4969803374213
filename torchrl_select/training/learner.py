"""The learner: a TorchRL loss, one Adam over its parameter groups, and a target updater.

An algorithm is a builder ``(actor, critic, optim_cfg, *, action_spec, compile, **yaml_keys)
-> Learner`` named by ``_target_`` in ``conf/algo/<name>.yaml``: :func:`ddpg`, :func:`td3`,
:func:`sac`. A new algorithm is one more builder and one more YAML file.

The learner owns the algorithm's schedule: with a policy-update delay ``d`` (TD3's
``optim.policy_update_delay``), only every ``d``-th call of :meth:`Learner.update` steps the
actor and the target networks; on the calls in between the actor loss is left out of the
backward pass (its parameters get no gradient, so Adam skips them) and the targets stay, as in
Fujimoto et al. (2018). The count of calls is the learner's state (:meth:`Learner.state_dict`),
checkpointed with the run, so a training loop only calls ``update(batch)``.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from omegaconf import DictConfig
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.data import TensorSpec
from torchrl.modules import ProbabilisticActor
from torchrl.objectives import DDPGLoss, LossModule, SACLoss, SoftUpdate, TD3Loss
from torchrl.objectives.utils import TargetNetUpdater

ACTOR_LOSS = "loss_actor"


class Learner:
    """One gradient step on a sampled batch, then a soft target update.

    Actor and critic are stepped together, on the sum of their losses: a simultaneous update,
    as in TorchRL's sota DDPG and SAC scripts (the actor loss reads the critic through a
    detached copy of its parameters, so it sends no gradient into the critic). TorchRL's sota
    TD3 script steps the critic first and then the actor on the updated critic; ours does not.

    Args:
        loss_module: a TorchRL loss whose output keys ``loss_*`` are summed and minimised.
        optimizer: optimizer over the loss module's trainable parameters.
        target_updater: TorchRL target-network updater (e.g. :class:`SoftUpdate`).

    Keyword Args:
        policy_update_delay (int, optional): the actor and the targets move on every this
            many-th update (the ``d``-th, ``2d``-th, ...), the critic on every update.
            Defaults to ``1`` (every update).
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
        """Runs one optimisation step on ``batch`` and returns the detached loss values.

        The critic (and SAC's temperature) is stepped every time; the actor and the target
        networks when this is a ``policy_update_delay``-th update.

        Args:
            batch: the sampled transitions.
        """
        self.updates += 1
        return self._step(batch, self.updates % self.policy_update_delay == 0)

    def state_dict(self) -> dict[str, int]:
        """The schedule's position: ``updates`` done and the ``policy_update_delay``.

        The networks and the optimizer are checkpointed as modules of their own.
        """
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
    """DDPG from TorchRL's :class:`DDPGLoss` with target actor and critic and :class:`SoftUpdate`.

    Args:
        actor: deterministic policy writing ``action``.
        critic: Q network writing ``state_action_value``.
        optim: the ``optim`` config node (``gamma``, ``loss_function``, learning rates,
            weight decays, ``target_update_polyak``, ``fused``).
        action_spec: unused (DDPG needs no action bounds); part of the builder signature.
        delay_actor: keep a target actor. Defaults to ``True``.
        delay_value: keep a target critic. Defaults to ``True``.
        compile: compile the update step. Defaults to ``False``.

    Returns:
        The :class:`Learner`.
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
    """TD3 from TorchRL's :class:`TD3Loss`: twin critics, target policy smoothing, targets.

    The actor and the targets move every ``optim.policy_update_delay`` updates (the
    :class:`Learner`'s schedule; ``conf/algo/td3.yaml`` sets 2).

    Args:
        actor: deterministic policy writing ``action``.
        critic: Q network writing ``state_action_value``; TD3Loss keeps
            ``num_qvalue_nets`` independently initialised copies of it.
        optim: the ``optim`` config node.
        action_spec: the bounded action spec; the smoothed target action is clamped to it.
        num_qvalue_nets: number of critics (the minimum is the target). Defaults to ``2``.
        policy_noise: std of the Gaussian added to the target action. Defaults to ``0.2``.
        noise_clip: that noise is clipped to ``±noise_clip``. Defaults to ``0.5``.
        compile: compile the update step. Defaults to ``False``.

    Returns:
        The :class:`Learner`.
    """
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
    """SAC from TorchRL's :class:`SACLoss` (v2: twin critics, no value net), learned temperature.

    Args:
        actor: a :class:`~torchrl.modules.ProbabilisticActor` (e.g. a tanh-Normal one,
            ``network=tanh_normal_mlp``).
        critic: Q network writing ``state_action_value``.
        optim: the ``optim`` config node.
        action_spec: the action spec (``target_entropy="auto"`` is ``-action_dim``).
        num_qvalue_nets: number of critics. Defaults to ``2``.
        alpha_init: initial temperature. Defaults to ``1.0``.
        alpha_lr: Adam learning rate of ``log_alpha``. Defaults to ``3e-4``.
        fixed_alpha: keep the temperature at ``alpha_init``. Defaults to ``False``.
        target_entropy: entropy target of the temperature loss. Defaults to ``"auto"``.
        compile: compile the update step. Defaults to ``False``.

    Returns:
        The :class:`Learner`.

    Raises:
        ValueError: when ``actor`` is not stochastic.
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
