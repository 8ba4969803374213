"""TorchRL's own config-driven DDPG trainer runs with our sampler (examples/torchrl_trainer/)."""

from __future__ import annotations

import os

import pytest
import torch
from _tiny import ROOT
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate

import torchrl_select.configs  # noqa: F401  (registers topk_reward / interval_reward)
from torchrl_select import IntervalSampler, TopKRewardSampler

CONFIG_DIR = str(ROOT / "examples" / "torchrl_trainer")


def _trainer(overrides: list[str], tmp_path):
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        cfg = compose("config", overrides=overrides)
    cwd = os.getcwd()
    os.chdir(tmp_path)  # the CSV logger writes below the working directory
    try:
        return instantiate(cfg.trainer)
    finally:
        os.chdir(cwd)


@pytest.mark.slow
def test_torchrl_ddpg_trainer_trains_with_topk_selected_batches(tmp_path):
    torch.manual_seed(0)  # the trainer's config sets no seed: without this, earlier tests decide
    trainer = _trainer(["collector.total_frames=800", "replay_buffer.sampler.T=4"], tmp_path)
    rb = trainer.replay_buffer
    assert type(rb.sampler) is TopKRewardSampler and rb.sampler.T == 4
    trainer.train()
    stored = rb.storage[: len(rb)]["next", "reward"].abs()
    sampled = sum(rb.sample()["next", "reward"].abs().mean().item() for _ in range(50)) / 50
    gain = (sampled - stored.mean().item()) / stored.std().item()
    print(f"{len(rb)} rows: mean |reward| {stored.mean():.3f}, top-k {sampled:.3f}, {gain:.2f} SD")
    # The best quarter of the candidates lies about 1.2 SD above the mean for a bell-shaped
    # |reward|; uniform batches of 50 x 64 rows stay within ~0.05 SD of it.
    assert len(rb) >= 600 and gain > 0.5, gain  # it stored 600 of its 800 frames here


def test_interval_sampler_is_one_override_away(tmp_path):
    trainer = _trainer(["sampler@replay_buffer.sampler=interval_reward"], tmp_path)
    assert type(trainer.replay_buffer.sampler) is IntervalSampler
