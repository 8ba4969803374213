# @package _global_
# A small real sweep for a 2-core machine: DDPG (sota-like defaults) on Pendulum-v1, uniform
# vs top-k T=2, three seeds, 8,000 frames each (run time: docs/BENCHMARKS.md).
#   python examples/ddpg_halfcheetah.py -m experiment=pendulum_study hydra/launcher=local_parallel
# Its analysis is committed in docs/sweeps/pendulum_study/.
defaults:
  - override /env: pendulum

collector:
  total_frames: 8_000
  init_random_frames: 1_000
  frames_per_batch: 200

replay_buffer:
  size: 10_000

optim:
  batch_size: 128

logger:
  eval_iter: 1_000
  eval_episodes: 3
  progress_bar: false

hydra:
  sweep:
    dir: multirun/pendulum_study/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      sampler: uniform,topk2
      seed: 0,1,2
