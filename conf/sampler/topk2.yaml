# Arm preset for sweeps: top-k selection with T=2.
defaults:
  - topk
  - _self_

T: 2
