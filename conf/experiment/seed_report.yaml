# @package _global_
# The method report's settings (report §2.1 and §3; networks and rates of its reference [7],
# Lillicrap et al. 2016).
#
# Readings we had to make:
# * Frames: the report's figures run to 400 episodes; HalfCheetah episodes are 1000 steps, so
#   400 episodes = 400,000 frames (the 50,000 random frames included). Its table's
#   "Maximum Interaction Episode 100" cannot be reconciled with that axis; we read the axis.
# * Exploration: "Gaussian noise" with no sigma given: we use sigma = 0.1 (constant), the
#   common choice for DDPG on MuJoCo (Fujimoto et al. 2018).
# * Weight decay: reference [7] puts L2 1e-2 on the critic only.
# * Updates: one update per collected frame (utd 1), done in blocks of frames_per_batch.
defaults:
  - override /network: ddpg_paper
  - override /exploration: gaussian

collector:
  total_frames: 400_000
  init_random_frames: 50_000     # 10% of the 500,000-transition memory
  frames_per_batch: 1000

replay_buffer:
  size: 500_000

optim:
  batch_size: 64
  utd_ratio: 1.0
  actor_lr: 1.0e-4
  critic_lr: 1.0e-3
  weight_decay: 0.0
  critic_weight_decay: 1.0e-2
  gamma: 0.99
  target_update_polyak: 0.999    # tau = 0.001

exploration:
  std: 0.1
  sigma_init: 1.0
  sigma_end: 1.0

logger:
  eval_iter: 10_000
  eval_episodes: 10
