# @package _global_
# SAC (Haarnoja et al. 2018) from TorchRL's SACLoss: tanh-Normal actor, twin critics, learned
# temperature. Numbers: TorchRL's sota-implementations/sac/config.yaml.
# Package _global_: besides `algo`, this file sets optim.weight_decay, optim.adam_eps and
# logger.exp_name, and picks the `network` (tanh_normal_mlp: SAC needs a stochastic actor)
# and `exploration` (none: the actor explores by sampling its own distribution, the collector
# running it with ExplorationType.RANDOM; evaluation uses ExplorationType.DETERMINISTIC)
# options, because SAC's recipe includes them and they live in other groups. Precedence as
# in td3.yaml: these win over config.yaml, an experiment preset or the command line over these.
defaults:
  - override /network: tanh_normal_mlp
  - override /exploration: none

algo:
  _target_: torchrl_select.training.parts.sac
  _partial_: true
  num_qvalue_nets: 2       # twin critics; the target is their minimum
  alpha_init: 1.0          # initial entropy temperature
  alpha_lr: 3.0e-4         # Adam learning rate of log(alpha)
  fixed_alpha: false       # true: keep the temperature at alpha_init
  target_entropy: auto     # entropy target (nats); auto: -action_dim

optim:
  weight_decay: 0.0
  adam_eps: 1.0e-8

logger:
  exp_name: sac_${env.name}
