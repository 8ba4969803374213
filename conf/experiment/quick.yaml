# @package _global_
# README quick start: DDPG on HalfCheetah-v5 with sota-like networks and rates, Gaussian
# exploration (std 0.1) and batch 128, for 50,000 frames of which 5,000 random, so 46,000
# updates. Its run time and eval returns are in the README (Training); the preset's history
# is in docs/runs/quick_topk_T2_seed0/README.md.
defaults:
  - override /exploration: gaussian

collector:
  total_frames: 50_000
  init_random_frames: 5_000
  frames_per_batch: 1000

replay_buffer:
  size: 50_000

optim:
  batch_size: 128
  utd_ratio: 1.0

logger:
  eval_iter: 10_000
  eval_episodes: 3
