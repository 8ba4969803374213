seed: 205
device: auto
threads: 1
compile: false
flush_denormal: true
checkpoint_every: 25000
resume: auto
env:
  name: HalfCheetah-v5
  library: gymnasium
  max_episode_steps: 1000
collector:
  total_frames: 100000
  init_random_frames: 25000
  frames_per_batch: 1000
replay_buffer:
  size: 1000000
  storage: lazy_tensor
  scratch_dir: null
  prefetch: 0
optim:
  batch_size: 256
  utd_ratio: 1.0
  actor_lr: 0.0003
  critic_lr: 0.0003
  weight_decay: 0.0
  critic_weight_decay: null
  gamma: 0.99
  loss_function: l2
  target_update_polyak: 0.995
  policy_update_delay: 2
  adam_eps: 0.0001
  fused: true
logger:
  backend: csv
  project_name: torchrl_select
  exp_name: td3_${env.name}
  mode: offline
  eval_iter: 5000
  eval_episodes: 10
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
  _target_: torchrl_select.training.learner.td3
  _partial_: true
  num_qvalue_nets: 2
  policy_noise: 0.2
  noise_clip: 0.5
