"""The learner: a TorchRL loss, one Adam over actor and critic, and a target updater.

An algorithm is a builder ``(actor, critic, optim_cfg, **yaml_keys) -> Learner`` named by
``_target_`` in ``conf/algo/<name>.yaml`` (``ddpg`` here); TD3 or SAC are one more builder
and one more YAML file.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from omegaconf import DictConfig
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.objectives import DDPGLoss, LossModule, SoftUpdate
from torchrl.objectives.utils import TargetNetUpdater


class Learner:
    """One gradient step on a sampled batch, then a soft target update.

    Args:
        loss_module: a TorchRL loss whose output keys ``loss_*`` are summed and minimised.
        optimizer: optimizer over the loss module's trainable parameters.
        target_updater: TorchRL target-network updater (e.g. :class:`SoftUpdate`).
        compile: wrap the step in :func:`torch.compile`. Defaults to ``False``.
    """

    def __init__(
        self,
        loss_module: LossModule,
        optimizer: torch.optim.Optimizer,
        target_updater: TargetNetUpdater,
        *,
        compile: bool = False,
    ) -> None:
        self.loss_module = loss_module
        self.optimizer = optimizer
        self.target_updater = target_updater
        self._step: Callable[[TensorDictBase], TensorDictBase] = (
            torch.compile(self._update) if compile else self._update
        )

    def _update(self, batch: TensorDictBase) -> TensorDictBase:
        self.optimizer.zero_grad(set_to_none=True)
        losses = self.loss_module(batch)
        total = sum(v for k, v in losses.items() if k.startswith("loss_"))
        total.backward()
        self.optimizer.step()
        self.target_updater.step()
        return losses.detach()

    def update(self, batch: TensorDictBase) -> TensorDictBase:
        """Runs one optimisation step on ``batch`` and returns the detached loss values."""
        return self._step(batch)


def _adam(loss_module: DDPGLoss, optim: DictConfig) -> torch.optim.Adam:
    critic_wd = optim.critic_weight_decay
    groups = [
        {
            "params": list(loss_module.actor_network_params.values(True, True)),
            "lr": optim.actor_lr,
            "weight_decay": optim.weight_decay,
        },
        {
            "params": list(loss_module.value_network_params.values(True, True)),
            "lr": optim.critic_lr,
            "weight_decay": optim.weight_decay if critic_wd is None else critic_wd,
        },
    ]
    return torch.optim.Adam(groups, fused=optim.fused or None)


def ddpg(
    actor: TensorDictModuleBase,
    critic: TensorDictModuleBase,
    optim: DictConfig,
    *,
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
    loss_module.make_value_estimator(gamma=optim.gamma)
    target_updater = SoftUpdate(loss_module, eps=optim.target_update_polyak)
    return Learner(loss_module, _adam(loss_module, optim), target_updater, compile=compile)
