# @package _global_
# README quick start: HalfCheetah-v5 with the sota-like setup, about 5 minutes on a
# 2-core CPU; ends clearly above the random policy (about -280 per episode).
collector:
  total_frames: 30_000
  init_random_frames: 5_000
  frames_per_batch: 1000

replay_buffer:
  size: 30_000

optim:
  batch_size: 256
  utd_ratio: 1.0

logger:
  eval_iter: 5_000
  eval_episodes: 3
