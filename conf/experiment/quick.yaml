# @package _global_
# README quick start: HalfCheetah-v5, sota-like networks and rates with Gaussian exploration
# (sigma 0.1) and batch 128, 50,000 frames: about 5-6 minutes on a quiet 2-core CPU
# (46,000 updates; it took 9.1 min wall, 5.1 min of CPU, on the machine shared 3-4 ways).
# Measured (one seed, sampler=topk T=2): eval return -542 at 10k frames, +41 at 50k,
# against about -280 for the random policy. DDPG's first ~50k frames are noisy (the
# cheetah often flips first): with batch 256 / 30k frames / OU or Gaussian noise
# three tries ended at -290 to -440, not above random.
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
