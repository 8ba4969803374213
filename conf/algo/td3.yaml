# @package _global_
# TD3 (Fujimoto et al. 2018) from TorchRL's TD3Loss: twin critics, target policy smoothing,
# delayed actor and target updates. Numbers: TorchRL's sota-implementations/td3/config.yaml.
# Global package: the algorithm also sets its optimiser defaults (config.yaml lists `algo`
# after its own values, so these win; an experiment preset or the command line wins over them).
defaults:
  - override /exploration: gaussian   # sota TD3: a + N(0, 0.1), constant

algo:
  _target_: torchrl_select.training.learner.td3
  _partial_: true
  num_qvalue_nets: 2
  policy_noise: 0.2     # std of the noise on the target action
  noise_clip: 0.5

optim:
  weight_decay: 0.0
  adam_eps: 1.0e-4
  policy_update_delay: 2

logger:
  exp_name: td3_${env.name}
