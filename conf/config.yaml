# Training config of examples/ddpg_halfcheetah.py and torchrl-select-train: DDPG. The primary
# configs td3.yaml and sac.yaml build on it (--config-name td3|sac). Keys follow TorchRL's sota
# DDPG config (sota-implementations/ddpg/config.yaml) where one exists; the schema
# (torchrl_select/training/schema.py) rejects unknown keys and bad values.
defaults:
  - torchrl_select_train_schema
  - env: halfcheetah
  - sampler: uniform
  - exploration: ou
  - network: sota_mlp
  - _self_
  - algo: ddpg          # after _self_: td3/sac set their optim defaults (conf/algo/*.yaml)
  - experiment: null

seed: 0
device: auto          # auto: CUDA when present, else CPU
threads: 1            # torch threads. Measured (benchmarks/bench_training.py, 2-core CPU): 1 thread
                      # 45 upd/s vs 2 threads 18 upd/s on a shared machine; on an idle one
                      # 2 threads won: 96 vs 73 upd/s (docs/BENCHMARKS.md). Sweeps: 1 per job.
compile: false        # torch.compile the update step; measured no gain here (58 vs 134 upd/s)
flush_denormal: true  # CPU: treat denormal floats as 0 (tiny Adam moments slow float math);
                      # seed_report updates measured 7.0 vs 9.5 ms late in a 25k-frame run
checkpoint_every: 100_000  # frames between checkpoints (<run dir>/checkpoints); 0: only on SIGTERM/Ctrl-C
resume: null          # a run directory: continue that run in place from its latest checkpoint
                      # auto: this job's own directory if it has one (sweeps; README)

collector:
  total_frames: 1_000_000        # includes the init_random_frames
  init_random_frames: 25_000     # random actions, no updates
  frames_per_batch: 1000

replay_buffer:
  size: 1_000_000
  storage: lazy_tensor           # lazy_tensor (RAM) | lazy_memmap (replay_buffer.scratch_dir)
  scratch_dir: null
  prefetch: 0                    # sample() in worker threads; 0 = off (faster here)

optim:
  batch_size: 256
  utd_ratio: 1.0                 # updates per collected frame
  actor_lr: 3.0e-4
  critic_lr: 3.0e-4
  weight_decay: 1.0e-4           # both networks, as in the sota script
  critic_weight_decay: null      # null: use weight_decay
  gamma: 0.99
  loss_function: l2
  target_update_polyak: 0.995    # target ← polyak·target + (1-polyak)·online  (τ = 1 - polyak)
  policy_update_delay: 1         # actor + target update every this many updates (TD3: 2)
  adam_eps: 1.0e-8
  fused: true                    # fused Adam kernel

logger:
  backend: csv                   # csv | tensorboard | wandb | none
  project_name: torchrl_select
  exp_name: ddpg_${env.name}
  mode: offline                  # wandb mode
  eval_iter: 25_000              # evaluate every this many collected frames (and at the end)
  eval_episodes: 10              # noise-free episodes per evaluation
  progress_bar: true
  plot: true
  video: false                   # end of run: video.mp4 + video_strip.png (needs imageio-ffmpeg, OSMesa/EGL)

hydra:
  job:
    name: ddpg_halfcheetah       # the run's log file: <run dir>/ddpg_halfcheetah.log
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
