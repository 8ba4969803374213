# Primary config of SAC: config.yaml with algo=sac (conf/algo/sac.yaml), nothing else changed.
#   torchrl-select-train --config-name sac sampler=topk2
#   python examples/sac_halfcheetah.py sampler=topk2      # the same, from a clone
defaults:
  - config
  - override algo: sac
  - _self_
