# @package _global_
# SAC (Haarnoja et al. 2018) from TorchRL's SACLoss: tanh-Normal actor, twin critics, learned
# temperature. Numbers: TorchRL's sota-implementations/sac/config.yaml.
# Global package: see td3.yaml. The actor explores by sampling its own distribution (the
# collector runs it with ExplorationType.RANDOM), so no exploration module is added;
# evaluation runs it with ExplorationType.DETERMINISTIC.
defaults:
  - override /network: tanh_normal_mlp
  - override /exploration: none

algo:
  _target_: torchrl_select.training.learner.sac
  _partial_: true
  num_qvalue_nets: 2
  alpha_init: 1.0
  alpha_lr: 3.0e-4
  fixed_alpha: false
  target_entropy: auto   # -action_dim

optim:
  weight_decay: 0.0
  adam_eps: 1.0e-8

logger:
  exp_name: sac_${env.name}
