# @package _global_
# The sota study (docs/runs/sota_study/PREREGISTRATION.md): does top-k T=2 help TD3 and SAC at
# TorchRL's sota settings? Uniform against topk2 on HalfCheetah-v5, Hopper-v5 and Walker2d-v5.
# Each job is `--config-name td3|sac env=<env> sampler=<arm>` exactly (TorchRL's sota numbers:
# batch 256, [256, 256] networks, rates 3e-4, polyak 0.995, 25,000 random frames), plus this
# file's budget, eval cadence and checkpoints; tests/training/test_sweeps.py pins that. The first key
# varies slowest and the basic sweeper launches two jobs at a time, so both arms of one
# (seed, algorithm, environment) run side by side on one host. Job n is seed 200 + n // 12,
# then algorithm (td3, sac), environment (halfcheetah, hopper, walker2d) and arm (uniform,
# topk2) in that order.
#   python examples/ddpg_halfcheetah.py -m experiment=sota_study hydra/launcher=local_parallel \
#       logger.progress_bar=false resume=auto
collector:
  total_frames: 100_000          # 25,000 random (the algo default) + 75,000 learning frames

logger:
  eval_iter: 5_000               # 20 points on the eval curve: the primary score is its area
  eval_episodes: 10

checkpoint_every: 25_000

hydra:
  sweep:
    dir: multirun/sota_study/main
  sweeper:
    max_batch_size: 2            # one (seed, algorithm, environment) pair of arms per launch
    params:                      # the first key varies slowest
      seed: range(200,206)
      algo: td3,sac
      env: halfcheetah,hopper,walker2d
      sampler: uniform,topk2
