"""TD3 and SAC: presets with TorchRL's sota numbers, the delayed actor update, SAC's stochastic
actor and learned temperature, and a tiny Pendulum run through examples/td3_halfcheetah.py.

(SAC's script runs for real through the submitit_local sweep in tests/training/test_sweeps.py.)
"""

from __future__ import annotations

import json

import pytest
import torch
from _tiny import ROOT, TINY_PENDULUM, compose, run_forked
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import ProbabilisticActor

from torchrl_select.training.parts import NoExploration
from torchrl_select.training.train import close, run, setup


def _filled(algo: str, *overrides: str):
    """``setup`` for ``algo`` on tiny Pendulum, with 200 random transitions in the buffer."""
    parts, _ = setup(compose([f"algo={algo}", *TINY_PENDULUM, "logger.backend=none", *overrides]))
    with torch.no_grad():  # as in the collector: stored actions carry no autograd graph
        data = parts.env.rollout(200, parts.policy, break_when_any_done=False)
    parts.replay_buffer.extend(data.reshape(-1))
    return parts


def _moved(a: TensorDict, b: TensorDict) -> float:
    pairs = zip(a.values(True, True), b.values(True, True), strict=True)
    return sum((x - y).abs().sum().item() for x, y in pairs)


def test_td3_preset_has_the_sota_numbers():
    cfg = compose(["algo=td3"])
    assert cfg.algo._target_.endswith("parts.td3")
    assert cfg.algo.policy_noise == 0.2 and cfg.algo.noise_clip == 0.5
    assert cfg.algo.num_qvalue_nets == 2
    assert cfg.optim.policy_update_delay == 2
    assert cfg.optim.weight_decay == 0.0 and cfg.optim.adam_eps == 1e-4
    assert cfg.optim.actor_lr == cfg.optim.critic_lr == 3e-4
    assert cfg.optim.batch_size == 256 and cfg.optim.target_update_polyak == 0.995
    assert cfg.exploration._target_.endswith("AdditiveGaussianModule")
    assert cfg.exploration.std == 0.1 and cfg.exploration.sigma_end == 1.0
    assert list(cfg.network.hidden_sizes) == [256, 256]


def test_sac_preset_has_the_sota_numbers_and_no_exploration_module():
    cfg = compose(["algo=sac"])
    assert cfg.algo._target_.endswith("parts.sac")
    assert cfg.algo.alpha_init == 1.0 and cfg.algo.alpha_lr == 3e-4 and not cfg.algo.fixed_alpha
    assert cfg.optim.weight_decay == 0.0 and cfg.optim.policy_update_delay == 1
    assert cfg.network._target_.endswith("tanh_normal_mlp")
    assert cfg.network.scale_lb == 0.1 and cfg.network.default_policy_scale == 1.0
    assert cfg.exploration._target_.endswith("no_exploration")


def test_command_line_and_experiment_win_over_the_algo_defaults():
    cfg = compose(["algo=td3", "optim.policy_update_delay=3", "exploration=ou"])
    assert cfg.optim.policy_update_delay == 3
    assert cfg.exploration._target_.endswith("OrnsteinUhlenbeckProcessModule")
    cfg = compose(["algo=td3", "experiment=seed_report"])
    assert cfg.optim.critic_weight_decay == 1e-2 and cfg.optim.batch_size == 64
    assert cfg.optim.policy_update_delay == 2  # seed_report does not touch it


def test_td3_critic_step_leaves_actor_and_targets_alone():
    parts = _filled("td3")
    loss = parts.learner.loss_module
    before = {
        name: getattr(loss, name).clone()
        for name in (
            "actor_network_params",
            "qvalue_network_params",
            "target_actor_network_params",
            "target_qvalue_network_params",
        )
    }
    batch = parts.replay_buffer.sample()
    assert parts.learner.policy_update_delay == 2  # the preset's: the first update is critic-only
    out = parts.learner.update(batch)
    assert {"loss_actor", "loss_qvalue"} <= set(out.keys())
    assert _moved(loss.qvalue_network_params, before["qvalue_network_params"]) > 0
    for name in ("actor_network_params", "target_actor_network_params"):
        assert _moved(getattr(loss, name), before[name]) == 0, name
    assert _moved(loss.target_qvalue_network_params, before["target_qvalue_network_params"]) == 0

    parts.learner.update(batch)  # the second: actor and targets too
    for name in ("actor_network_params", "target_actor_network_params"):
        assert _moved(getattr(loss, name), before[name]) > 0, name
    assert _moved(loss.target_qvalue_network_params, before["target_qvalue_network_params"]) > 0
    close(parts)


def test_td3_twin_critics_are_initialised_apart():
    parts = _filled("td3")
    weights = next(iter(parts.learner.loss_module.qvalue_network_params.values(True, True)))
    assert weights.shape[0] == 2
    print(f"|critic0 - critic1| = {(weights[0] - weights[1]).abs().mean().item():.4f}")
    assert not torch.allclose(weights[0], weights[1])
    close(parts)


def test_learner_updates_the_actor_every_policy_update_delay_steps(tmp_path):
    cfg = compose(
        ["algo=td3", *TINY_PENDULUM, "logger.backend=none", "optim.policy_update_delay=3"]
    )
    parts, device = setup(cfg)
    learner, flags, moved_at = parts.learner, [], []
    update, step_targets = learner.update, learner.target_updater.step

    def spy(batch):  # the loop hands the batch only: the learner keeps the schedule
        assert not batch["action"].requires_grad  # collected under no_grad
        before = len(moved_at)
        out = update(batch)
        flags.append(len(moved_at) > before)
        return out

    def spy_targets():
        moved_at.append(learner.updates)
        step_targets()

    learner.update, learner.target_updater.step = spy, spy_targets
    progress = run(cfg, parts, device, tmp_path)
    close(parts)
    assert progress.updates == len(flags) == learner.updates == 300
    assert flags[:6] == [False, False, True, False, False, True]
    assert sum(flags) == 100 and moved_at[:3] == [3, 6, 9]


def test_sac_explores_by_sampling_and_evaluates_deterministically():
    parts = _filled("sac")
    assert isinstance(parts.actor, ProbabilisticActor)
    assert isinstance(parts.noise, NoExploration)
    td = parts.env.reset()
    with set_exploration_type(ExplorationType.RANDOM):
        sampled = torch.stack([parts.policy(td.clone())["action"] for _ in range(8)])
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        modes = torch.stack([parts.actor(td.clone())["action"] for _ in range(2)])
    print(f"sampled action std {sampled.std().item():.3f}")
    assert sampled.std().item() > 0 and torch.equal(modes[0], modes[1])
    assert parts.env.action_spec.is_in(sampled[0]) and parts.env.action_spec.is_in(modes[0])
    close(parts)


def test_sac_learns_its_temperature():
    parts = _filled("sac")
    loss = parts.learner.loss_module
    log_alpha = loss.log_alpha.detach().clone()
    out = parts.learner.update(parts.replay_buffer.sample())
    assert {"loss_actor", "loss_qvalue", "loss_alpha"} <= set(out.keys())
    assert loss.log_alpha.item() != log_alpha.item()
    close(parts)


def test_sac_with_a_deterministic_actor_fails_naming_the_fix():
    cfg = compose(["algo=sac", "network=sota_mlp", *TINY_PENDULUM])
    with pytest.raises(ValueError, match="tanh_normal_mlp") as err:
        setup(cfg)
    print(err.value)


def test_no_exploration_returns_the_action_unchanged():
    td = TensorDict({"action": torch.randn(4, 1)}, [4])
    module = NoExploration()
    assert torch.equal(module(td.clone())["action"], td["action"])
    module.step(100)  # the loop anneals every exploration module; this one has nothing to do


@pytest.mark.slow
def test_tiny_td3_pendulum_run_through_the_script(tmp_path):
    run_dir = tmp_path / "run"
    script = ROOT / "examples" / "td3_halfcheetah.py"  # a real subprocess: test_entry_points.py
    out = run_forked(script, [*TINY_PENDULUM, f"hydra.run.dir={run_dir}"], cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    hydra_yaml = (run_dir / ".hydra" / "hydra.yaml").read_text()
    assert "config_name: td3\n" in hydra_yaml  # conf/td3.yaml, not an argv edit
    assert "algo=td3" not in (run_dir / ".hydra" / "overrides.yaml").read_text()
    assert (
        "_target_: torchrl_select.training.parts.td3"
        in (run_dir / ".hydra" / "config.yaml").read_text()
    )
    assert (run_dir / "td3_pendulum.log").stat().st_size > 0  # <algo>_<env>.log, not empty
    scalars = run_dir / "metrics" / "scalars"
    for name in ("eval/reward", "train/loss_actor", "train/loss_qvalue"):
        assert (scalars / f"{name}.csv").is_file(), name
    evals = [line.split(",") for line in (scalars / "eval" / "reward.csv").read_text().split()]
    assert [int(step) for step, _ in evals] == [200, 400]
    assert json.loads((run_dir / "finished.json").read_text())["updates"] == 300
