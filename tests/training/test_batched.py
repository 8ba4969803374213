"""``collector.num_envs=K``: K Gymnasium envs stepped together (a SyncVectorEnv behind TorchRL's
GymWrapper); frames count over all envs, each env has its own seed, noise and episode sums."""

from __future__ import annotations

import gymnasium as gym
import pytest
import torch
from _tiny import TINY_PENDULUM, compose

from torchrl_select.training.config import ConfigError, validate
from torchrl_select.training.parts import gym_generators, make_env, make_eval_env
from torchrl_select.training.train import close, evaluate, run, setup

# 4 Pendulum envs, 200-step episodes: a 1600-frame run is two episodes per env.
BATCHED = [
    *(o for o in TINY_PENDULUM if not o.startswith("collector.")),
    "collector.num_envs=4",
    "collector.frames_per_batch=400",
    "collector.init_random_frames=800",
    "collector.total_frames=1600",
]


def test_frames_per_batch_must_be_a_multiple_of_num_envs():
    cfg = compose([*TINY_PENDULUM, "collector.num_envs=3"])  # 100 frames per batch
    with pytest.raises(
        ConfigError, match=r"'collector.frames_per_batch' \(100\) must be a multiple"
    ):
        validate(cfg)


def test_each_env_is_seeded_with_seed_plus_its_index():
    cfg = compose(TINY_PENDULUM)
    env = make_env(cfg.env, 7, num_envs=3)
    first = env.reset()["observation"]  # the reset after the seeding one
    for i in range(3):
        alone = gym.make("Pendulum-v1")
        alone.reset(seed=7 + i)
        observation, _ = alone.reset()
        assert torch.allclose(first[i], torch.as_tensor(observation, dtype=torch.float32))
    states = [g.bit_generator.state["state"]["state"] for g in gym_generators(env)]
    assert len(set(states)) == 3


@pytest.mark.slow
def test_frames_updates_episodes_and_noise_are_per_env(tmp_path):
    cfg = compose(BATCHED)
    parts, device = setup(cfg)
    batches = iter(parts.collector)
    data = next(batches)
    assert data.batch_size == torch.Size([4, 100])  # frames_per_batch over 4 envs
    steps = data["step_count"].squeeze(-1)
    assert (steps[:, 0] == 0).all() and (steps[:, -1] == 99).all()  # each env its own counter
    assert not torch.equal(data["action"][0], data["action"][1])  # each env its own actions
    close(parts)

    parts, device = setup(cfg)
    progress = run(cfg, parts, device, tmp_path)
    close(parts)
    # One update per collected frame once learning started: the batches at 800, 1200, 1600.
    assert (progress.frames, progress.updates) == (1600, 1200)
    rewards = (tmp_path / "metrics/scalars/train/episode_reward.csv").read_text().splitlines()
    lengths = (tmp_path / "metrics/scalars/train/episode_length.csv").read_text().splitlines()
    # Every env ends an episode at 800 and at 1600 frames (200 steps each); the mean of four.
    assert [line.split(",")[0] for line in rewards] == ["800", "1600"]
    assert [float(line.split(",")[1]) for line in lengths] == [200.0, 200.0]


def test_ou_noise_is_per_env_and_restarts_with_each_episode():
    parts, _ = setup(compose(BATCHED))
    td = parts.policy(parts.env.reset())  # every env starts an episode: the noise starts
    first = td["_ou_prev_noise"].reshape(4, -1)
    assert len({tuple(row.tolist()) for row in first}) == 4  # a process per env
    td["is_init"] = torch.tensor([[True], [False], [False], [False]])  # env 0 starts anew
    td = parts.policy(td)
    assert td["_ou_steps"].reshape(-1).tolist() == [1, 2, 2, 2]
    close(parts)


@pytest.mark.parametrize("env", ["pendulum", "hopper"])  # fixed-length / falls at any step
def test_batched_evaluation_is_the_mean_of_each_envs_first_episode(env):
    cfg = compose([f"env={env}", "logger.backend=none", "replay_buffer.size=1000"])
    parts, _ = setup(cfg)
    steps = cfg.env.max_episode_steps
    batched = evaluate(make_eval_env(cfg.env, 5, num_envs=3), parts.actor, 3, steps)
    alone = [evaluate(make_eval_env(cfg.env, 5 + i), parts.actor, 1, steps) for i in range(3)]
    print(f"{env}: batched {batched:.4f}, one by one {alone}")
    assert len(set(alone)) == 3  # three different episodes
    assert batched == pytest.approx(sum(alone) / 3, rel=1e-5)
    close(parts)
