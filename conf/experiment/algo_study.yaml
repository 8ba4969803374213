# @package _global_
# Does top-k selection carry over to other off-policy losses? TD3 and SAC, uniform vs top-k
# T=2, five seeds, on the frame budget and replay settings of seed_study (200,000 frames of
# which 50,000 random, batch 64, memory 500,000, one update per frame, 10 noise-free episodes
# every 10,000 frames). Networks, learning rates, noise and target rates are each algorithm's
# own TorchRL sota defaults (conf/algo/{td3,sac}.yaml): only the replay side is shared.
# Planned with seeds 0-2 (the issue's minimum). Seeds 3 and 4 were added on 2026-12-16, when
# jobs 0-5 had finished (TD3 seeds 0-1, SAC seed 0) and before any result of jobs 6-11: the
# total is fixed at five, whatever the results, and docs/results/discussion.md reports the
# three-seed verdicts as the planned ones.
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
