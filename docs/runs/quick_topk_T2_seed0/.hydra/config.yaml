seed: 0
device: auto
threads: 1
compile: false
checkpoint_every: 100000
resume: null
env:
  name: HalfCheetah-v5
  library: gymnasium
  max_episode_steps: 1000
collector:
  total_frames: 50000
  init_random_frames: 5000
  frames_per_batch: 1000
replay_buffer:
  size: 50000
  storage: lazy_tensor
  scratch_dir: null
  prefetch: 0
optim:
  batch_size: 128
  utd_ratio: 1.0
  actor_lr: 0.0003
  critic_lr: 0.0003
  weight_decay: 0.0001
  critic_weight_decay: null
  gamma: 0.99
  loss_function: l2
  target_update_polyak: 0.995
  policy_update_delay: 1
  adam_eps: 1.0e-08
  fused: true
logger:
  backend: csv
  project_name: torchrl_select
  exp_name: ddpg_${env.name}
  mode: offline
  eval_iter: 10000
  eval_episodes: 3
  progress_bar: false
  plot: true
  video: false
sampler:
  _target_: torchrl_select.TopKRewardSampler
  T: 2
  reward_key:
  - next
  - reward
  check_finite: true
  return_info: false
exploration:
  _target_: torchrl.modules.AdditiveGaussianModule
  _partial_: true
  mean: 0.0
  std: 0.1
  sigma_init: 1.0
  sigma_end: 1.0
  annealing_num_steps: 1000000
network:
  _target_: torchrl_select.training.networks.sota_mlp
  _partial_: true
  hidden_sizes:
  - 256
  - 256
  activation: relu
algo:
  _target_: torchrl_select.training.learner.ddpg
  _partial_: true
  delay_actor: true
  delay_value: true
