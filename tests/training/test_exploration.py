"""The collector's policy: the OU and Gaussian noise without TorchRL's ``safe=True`` hook give
the values of its projection onto the action box, a ``safe`` set in the config is obeyed, and
the collector's state (policy weights, no trajectory ids) loads as an older checkpoint saved
it."""

from __future__ import annotations

import pytest
import torch
from _tiny import TINY_PENDULUM, compose
from tensordict import TensorDict
from tensordict.nn import TensorDictSequential
from torchrl.collectors import Collector
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import AdditiveGaussianModule, OrnsteinUhlenbeckProcessModule

from torchrl_select.training.parts import exploration_parts, instantiate_groups
from torchrl_select.training.train import close, setup

# sigma 5 on Pendulum's [-2, 2] box: a good share of the noisy actions leave the box
LOUD = ["exploration=ou", "exploration.sigma=5.0", "logger.backend=none"]
LOUD_NOISE = {
    "ou": (OrnsteinUhlenbeckProcessModule, ["exploration=ou", "exploration.sigma=5.0"], 3),
    "gaussian": (AdditiveGaussianModule, ["exploration=gaussian", "exploration.std=5.0"], 2),
}


@pytest.fixture(scope="module")
def parts():
    parts, _ = setup(compose([*TINY_PENDULUM, *LOUD]))
    yield parts
    close(parts)


def noisy_actions(policy, observations: torch.Tensor, seed: int) -> torch.Tensor:
    """Actions of ``policy`` over 50 steps of one OU process per observation row."""
    torch.manual_seed(seed)
    td = TensorDict(
        observation=observations, is_init=torch.zeros(len(observations), 1, dtype=torch.bool)
    )
    td["is_init"][:] = True
    actions = []
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        for _ in range(50):
            td = policy(td)
            actions.append(td["action"].clone())
            td["is_init"][:] = False
    return torch.stack(actions)


@pytest.mark.parametrize("name", sorted(LOUD_NOISE))
def test_unhooked_policy_gives_the_actions_of_the_safe_hook(parts, name):
    module_class, overrides, policy_length = LOUD_NOISE[name]
    spec = parts.env.action_spec_unbatched
    cfg = compose([*TINY_PENDULUM, *overrides, "logger.backend=none"])
    builder = instantiate_groups(cfg)["exploration"]
    safe = TensorDictSequential(parts.actor, builder(spec=spec, safe=True))
    noise, unhooked = exploration_parts(builder, parts.actor, spec)
    assert isinstance(noise, module_class) and not noise.safe
    assert len(unhooked.module) == policy_length  # the OU policy ends with its clamp
    observations = torch.randn(64, 3, generator=torch.Generator().manual_seed(0))
    expected = noisy_actions(safe, observations, seed=1)
    got = noisy_actions(unhooked, observations, seed=1)
    at_bound = (expected.abs() == 2.0).float().mean().item()
    print(f"{name}: share of actions projected onto the box: {at_bound:.3f}")
    assert at_bound > 0.2  # the projection is exercised
    assert torch.equal(got, expected)
    assert sorted(unhooked.state_dict()) == sorted(safe.state_dict())


@pytest.mark.parametrize("safe", [True, False])
def test_safe_set_in_the_config_is_obeyed(parts, safe):
    cfg = compose([*TINY_PENDULUM, *LOUD, f"+exploration.safe={str(safe).lower()}"])
    builder = instantiate_groups(cfg)["exploration"]
    noise, policy = exploration_parts(builder, parts.actor, parts.env.action_spec_unbatched)
    assert noise.safe is safe and len(policy.module) == 2  # actor and noise, no clamp
    actions = noisy_actions(policy, torch.randn(64, 3), seed=2)
    assert (actions.abs().max().item() <= 2.0) is safe


def test_collector_state_with_trajectory_ids_still_loads(parts):
    # Checkpoints written before the collector stopped tracking trajectory ids hold traj_pool.
    tracking = Collector(
        parts.env, parts.policy, frames_per_batch=10, total_frames=-1, track_traj_ids=True
    )
    saved = tracking.state_dict()
    assert "traj_pool" in saved and "traj_pool" not in parts.collector.state_dict()
    parts.collector.load_state_dict(saved)
    assert ("collector", "traj_ids") not in next(iter(parts.collector)).keys(True)
