# Arm preset for sweeps: interval selection with T=2.
defaults:
  - interval
  - _self_

T: 2
