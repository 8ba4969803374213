# TorchRL's own config-driven DDPG trainer (torchrl.trainers.algorithms, marked experimental by
# TorchRL) on Pendulum-v1, with this library's top-k sampler in its replay buffer.
#   python examples/torchrl_trainer/train.py                         # top-k T=2
#   python examples/torchrl_trainer/train.py replay_buffer.sampler.T=3
#   python examples/torchrl_trainer/train.py sampler@replay_buffer.sampler=interval_reward
# The sampler comes from the defaults list below (`sampler@replay_buffer.sampler`), registered in
# TorchRL's ConfigStore by `import torchrl_select.configs`. The body must not set
# `replay_buffer.sampler` itself: a value there (TorchRL's example sets it to null) wins over
# the defaults list and over a command-line `sampler@...` override, silently.
defaults:
  - env@env: transformed_env
  - env@env.base_env: gym
  - transform@env.transform: compose
  - transform@step_counter: step_counter
  - transform@to_float: double_to_float
  - transform@reward_sum: reward_sum
  - network@actor_network: mlp
  - network@value_network: mlp
  - model@value_model: value
  - collector@collector: sync
  - replay_buffer@replay_buffer: base
  - storage@replay_buffer.storage: lazy_tensor
  - writer@replay_buffer.writer: round_robin
  - sampler@replay_buffer.sampler: topk_reward
  - loss@loss: ddpg
  - optimizer@optimizer: adam
  - target_net_updater@target_net_updater: soft
  - logger@logger: csv
  - trainer@trainer: ddpg
  - _self_

env:
  base_env:
    env_name: Pendulum-v1
  transform:
    transforms:
      - ${step_counter}
      - ${to_float}
      - ${reward_sum}         # the trainer logs reward_sum
  _partial_: true

step_counter:
  max_steps: 200
to_float:
  in_keys: null
  out_keys: null
reward_sum:
  in_keys: [reward]
  out_keys: [reward_sum]

actor_network:
  in_features: 3            # Pendulum: observation 3, action 1
  out_features: 1
  num_cells: [64, 64]
value_network:
  in_features: 4            # observation + action
  out_features: 1
  num_cells: [64, 64]

actor_module:
  _target_: torchrl.trainers.algorithms.configs.modules._make_tensordict_module
  module: ${actor_network}
  in_keys: [observation]
  out_keys: [param]
actor_tanh:
  _target_: torchrl.trainers.algorithms.configs.modules._make_tanh_module
  in_keys: [param]
  out_keys: [action]
  low: -2.0
  high: 2.0
actor_model:
  _target_: torchrl.trainers.algorithms.configs.modules._make_tensordict_sequential
  modules:
    - ${actor_module}
    - ${actor_tanh}
value_model:
  in_keys: [observation, action]
  out_keys: [state_action_value]
  network: ${value_network}

loss:
  actor_network: ${actor_model}
  value_network: ${value_model}
  loss_function: l2
  delay_value: true
target_net_updater:
  tau: 0.005
optimizer:
  lr: 3.0e-4

collector:
  create_env_fn: ${env}
  policy: ${actor_model}
  total_frames: 2000
  frames_per_batch: 200
  init_random_frames: 400
  _partial_: true

replay_buffer:
  storage:
    max_size: 10_000
    device: cpu
    ndim: 1
  writer:
    compilable: false
  batch_size: 64            # sampler: see the defaults list, never here

logger:
  exp_name: ddpg_pendulum_topk

trainer:
  collector: ${collector}
  optimizer: ${optimizer}
  replay_buffer: ${replay_buffer}
  target_net_updater: ${target_net_updater}
  loss_module: ${loss}
  logger: ${logger}
  total_frames: ${collector.total_frames}
  optim_steps_per_batch: 16
  clip_grad_norm: false
  progress_bar: false
  seed: 0
  save_trainer_file: null
  save_trainer_interval: 1_000_000
  log_interval: 1000
