seed: 116
device: auto
threads: 1
compile: false
flush_denormal: true
checkpoint_every: 50000
resume: auto
env:
  name: HalfCheetah-v5
  library: gymnasium
  max_episode_steps: 1000
collector:
  total_frames: 200000
  init_random_frames: 50000
  frames_per_batch: 1000
replay_buffer:
  size: 500000
  storage: lazy_tensor
  scratch_dir: null
  prefetch: 0
optim:
  batch_size: 64
  utd_ratio: 1.0
  actor_lr: 0.0001
  critic_lr: 0.001
  weight_decay: 0.0
  critic_weight_decay: 0.01
  gamma: 0.99
  loss_function: l2
  target_update_polyak: 0.999
  policy_update_delay: 1
  adam_eps: 1.0e-08
  fused: true
logger:
  backend: csv
  project_name: torchrl_select
  exp_name: ddpg_${env.name}
  mode: offline
  eval_iter: 10000
  eval_episodes: 10
  progress_bar: false
  plot: true
  video: false
sampler:
  _target_: torchrl.data.RandomSampler
exploration:
  _target_: torchrl.modules.AdditiveGaussianModule
  _partial_: true
  mean: 0.0
  std: 0.1
  sigma_init: 1.0
  sigma_end: 1.0
  annealing_num_steps: 1000000
network:
  _target_: torchrl_select.training.networks.ddpg_paper
  _partial_: true
  actor_hidden_sizes:
  - 400
  - 300
  critic_state_hidden: 400
  critic_hidden: 300
  final_layer_init: 0.003
algo:
  _target_: torchrl_select.training.learner.ddpg
  _partial_: true
  delay_actor: true
  delay_value: true
