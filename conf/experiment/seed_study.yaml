# @package _global_
# The report's comparison: DDPG with the seed_report settings, five sampler arms (uniform,
# top-k T=2/3, interval T=2/3) × five seeds, one frame budget. One command launches it:
#   python examples/ddpg_halfcheetah.py -m experiment=seed_study                 # one job at a time
#   python examples/ddpg_halfcheetah.py -m experiment=seed_study hydra/launcher=local_parallel
#   python examples/ddpg_halfcheetah.py -m experiment=seed_study hydra/launcher=slurm
# and one more analyses it: python -m torchrl_select.analysis multirun/seed_study/<date_time>
# The arms are presets (conf/sampler/topk2.yaml, …): `sampler=uniform,topk sampler.T=2,3`
# cannot be swept (uniform has no T). Command-line values of swept keys replace these lists.
defaults:
  - seed_report
  - _self_

collector:
  total_frames: 200_000          # 50,000 random + 150,000 learning frames (seed_report: 400,000)

hydra:
  sweep:
    dir: multirun/seed_study/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:                      # the first key varies slowest: every arm gets seed 0 first
      seed: 0,1,2,3,4
      sampler: uniform,topk2,topk3,interval2,interval3
