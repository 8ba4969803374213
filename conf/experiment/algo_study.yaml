# @package _global_
# Does top-k selection carry over to other off-policy losses? TD3 and SAC, uniform vs top-k
# T=2, five seeds, on the frame budget and replay settings of seed_study (200,000 frames of
# which 50,000 random, batch 64, memory 500,000, one update per frame, 10 noise-free episodes
# every 10,000 frames). Networks, learning rates, noise and target rates are each algorithm's
# own TorchRL sota defaults (conf/algo/{td3,sac}.yaml): only the replay side is shared.
# How the seed plan came to five seeds: docs/runs/algo_study/README.md.
#   python examples/ddpg_halfcheetah.py -m experiment=algo_study hydra/launcher=local_parallel
collector:
  total_frames: 200_000
  init_random_frames: 50_000
  frames_per_batch: 1000

replay_buffer:
  size: 500_000

optim:
  batch_size: 64
  utd_ratio: 1.0

logger:
  eval_iter: 10_000
  eval_episodes: 10

hydra:
  sweep:
    dir: multirun/algo_study/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:                      # the first key varies slowest
      seed: 0,1,2,3,4
      algo: td3,sac
      sampler: uniform,topk2
