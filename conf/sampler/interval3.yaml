# Arm preset for sweeps: interval selection with T=3.
defaults:
  - interval
  - _self_

T: 3
