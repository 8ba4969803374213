"""Hopper and Walker2d end episodes on falls: the buffer keeps ``terminated`` apart from
``done``, and every loss bootstraps through a truncation but not through a termination.

The losses would still run if ``("next", "terminated")`` went missing (TorchRL's TD(0)
estimator then falls back to ``done``) or if SAC's ``skip_done_states`` were switched on (it
masks on ``done``): the targets would quietly stop bootstrapping at every time limit. These
tests compare the critic loss on batches that differ only in those flags.
"""

from __future__ import annotations

import pytest
import torch
from _tiny import compose

from torchrl_select.training.train import setup

CRITIC_LOSS = {"ddpg": "loss_value", "td3": "loss_qvalue", "sac": "loss_qvalue"}
SMALL = [
    "logger.backend=none",
    "replay_buffer.size=1000",
    "collector.total_frames=400",
    "collector.init_random_frames=200",
    "optim.batch_size=32",
]


def _rollout(env: str, *overrides: str):
    parts, _ = setup(compose([f"env={env}", *SMALL, *overrides]))
    with torch.no_grad():
        return parts, parts.env.rollout(300, parts.policy, break_when_any_done=False)


@pytest.mark.parametrize("env", ["hopper", "walker2d"])
def test_falls_terminate_and_time_limits_only_truncate(env):
    _, data = _rollout(env)  # random actions: the body falls within a few dozen steps
    terminated, done = data["next", "terminated"], data["next", "done"]
    assert terminated.any(), f"{env}: no fall in 300 random steps"
    assert torch.equal(terminated, done)  # 1,000-step limit not reached: every end is a fall
    _, data = _rollout(env, "env.max_episode_steps=5")  # the limit comes before any fall
    truncated, done = data["next", "truncated"], data["next", "done"]
    assert truncated.any() and not data["next", "terminated"].any()
    assert torch.equal(truncated, done)


def _critic_loss(parts, algo: str, batch, *, done: bool, terminated: bool) -> float:
    """The critic loss with the flags set on the first half of ``batch``, cleared on the rest."""
    batch = batch.clone()
    half = batch.shape[0] // 2
    for key, value in (
        ("done", done),
        ("terminated", terminated),
        ("truncated", done and not terminated),
    ):
        batch["next", key].zero_()
        batch["next", key][:half] = value
    torch.manual_seed(0)  # TD3's target noise and SAC's next action: the same draws each time
    losses = parts.learner.loss_module(batch)
    return losses[CRITIC_LOSS[algo]].item()


@pytest.mark.parametrize("algo", sorted(CRITIC_LOSS))
def test_losses_bootstrap_through_truncation_not_termination(algo):
    parts, data = _rollout("hopper", f"algo={algo}")
    batch = data[:32]
    running = _critic_loss(parts, algo, batch, done=False, terminated=False)
    truncated = _critic_loss(parts, algo, batch, done=True, terminated=False)
    fell = _critic_loss(parts, algo, batch, done=True, terminated=True)
    assert truncated == running, (
        f"{algo}: a time limit stopped the bootstrap: {truncated} != {running}"
    )
    assert fell != running, f"{algo}: a fall did not stop the bootstrap"
