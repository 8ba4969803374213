# Arm preset for sweeps: top-k selection with T=3.
defaults:
  - topk
  - _self_

T: 3
