# @package _global_
# TD3 (Fujimoto et al. 2018) from TorchRL's TD3Loss: twin critics, target policy smoothing,
# delayed actor and target updates. Numbers: TorchRL's sota-implementations/td3/config.yaml.
# Package _global_: besides `algo`, this file sets optim.weight_decay, optim.adam_eps,
# optim.policy_update_delay and logger.exp_name, and picks the `exploration` option, because
# TD3's recipe includes them and they live in other groups. config.yaml lists `algo` after
# its own values, so these win over config.yaml; an experiment preset or the command line
# wins over these.
defaults:
  - override /exploration: gaussian   # sota TD3: a + N(0, 0.1), constant

algo:
  _target_: torchrl_select.training.parts.td3
  _partial_: true
  num_qvalue_nets: 2    # twin critics; the target is their minimum
  policy_noise: 0.2     # std of the Gaussian noise on the target action (action units)
  noise_clip: 0.5       # that noise is clipped to ±noise_clip (action units)

optim:
  weight_decay: 0.0
  adam_eps: 1.0e-4
  policy_update_delay: 2   # actor and targets on every 2nd update (the Learner's schedule)

logger:
  exp_name: td3_${env.name}
