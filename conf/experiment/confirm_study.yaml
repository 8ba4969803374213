# @package _global_
# The confirmatory study (docs/runs/confirm/PREREGISTRATION.md): is DDPG with top-k T=2 faster
# than with uniform replay on HalfCheetah-v5? The seed_study settings exactly; only the arms,
# the seeds (34 fresh ones, none of the pilot's 0-4) and the sweep directory differ
# (tests/training/test_sweeps.py pins that). Both arms of one seed run side by side and the seeds one
# after another: the basic sweeper hands the launcher two jobs at a time, in seed order, and
# waits for both. Job n is seed 100 + n // 2, arm n % 2 (uniform, topk2).
#   python examples/ddpg_halfcheetah.py -m experiment=confirm_study hydra/launcher=local_parallel \
#       logger.progress_bar=false checkpoint_every=50000 resume=auto
defaults:
  - seed_study
  - _self_

hydra:
  sweep:
    dir: multirun/confirm_study/main
  sweeper:
    max_batch_size: 2            # one seed (both arms) per launch
    params:                      # the first key varies slowest
      seed: range(100,134)
      sampler: uniform,topk2
