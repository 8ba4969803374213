"""An exact resume with ``collector.num_envs > 1``: a run checkpointed where every env's episode
has just ended, then resumed, ends with the metrics of its uninterrupted twin."""

from __future__ import annotations

import pytest
from _tiny import TINY, compose, metrics

import torchrl_select.training.train as training
from torchrl_select.training.resume import latest_checkpoint

# 2 Pendulum envs, 400-frame batches: each env steps 200 times per batch, an episode.
BATCHED = [
    *(o for o in TINY if not o.startswith(("collector.", "checkpoint", "replay_buffer."))),
    "collector.num_envs=2",
    "collector.frames_per_batch=400",
    "collector.init_random_frames=400",
    "replay_buffer.size=2000",
    "logger.eval_iter=400",
    "checkpoint_every=400",
]


@pytest.mark.slow
def test_a_batched_run_resumes_to_the_metrics_of_its_twin(tmp_path):
    twin, run_dir = tmp_path / "twin", tmp_path / "run"
    training.train(compose([*BATCHED, "collector.total_frames=1200"]), twin)
    training.train(compose([*BATCHED, "collector.total_frames=800"]), run_dir)
    assert latest_checkpoint(run_dir).name.endswith("800")
    cfg = compose([*BATCHED, "collector.total_frames=1200", f"resume={run_dir}"])
    progress = training.train(cfg, run_dir)
    assert (progress.frames, progress.updates) == (1200, 1200)
    ours, theirs = metrics(run_dir), metrics(twin)
    print("eval/reward resumed:", ours["eval/reward"])
    print("eval/reward twin:   ", theirs["eval/reward"])
    assert ours == theirs
    assert (run_dir / "batch_rewards.csv").read_text() == (twin / "batch_rewards.csv").read_text()


@pytest.mark.slow
def test_a_batched_run_checkpointed_mid_episode_resumes_with_new_episodes(tmp_path, caplog):
    mid = [*BATCHED, "collector.frames_per_batch=200", "checkpoint_every=200"]  # 100 steps each
    training.train(compose([*mid, "collector.total_frames=600"]), tmp_path)
    cfg = compose([*mid, "collector.total_frames=800", f"resume={tmp_path}"])
    with caplog.at_level("WARNING"):
        progress = training.train(cfg, tmp_path)
    assert "taken mid-episode" in caplog.text
    assert progress.frames == 800
