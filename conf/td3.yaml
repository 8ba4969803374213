# Primary config of TD3: config.yaml with algo=td3 (conf/algo/td3.yaml), nothing else changed.
#   torchrl-select-train --config-name td3 sampler=topk2
#   python examples/td3_halfcheetah.py sampler=topk2      # the same, from a clone
defaults:
  - config
  - override algo: td3
  - _self_
