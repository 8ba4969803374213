# Training config of examples/ddpg_halfcheetah.py and torchrl-select-train: DDPG. The primary
# configs td3.yaml and sac.yaml build on it (--config-name td3|sac). Keys follow TorchRL's sota
# DDPG config (sota-implementations/ddpg/config.yaml) where one exists; the schema
# (torchrl_select/training/config.py) rejects unknown keys and bad values.
defaults:
  - torchrl_select_train_schema
  - env: halfcheetah
  - sampler: uniform
  - exploration: ou
  - network: sota_mlp
  - _self_
  - algo: ddpg          # after _self_: td3/sac set their optim defaults (conf/algo/*.yaml)
  - experiment: null
  - override hydra/job_logging: run_log  # conf/hydra/job_logging/run_log.yaml

seed: 0               # seeds torch, NumPy and the training env; the eval env gets seed + 10000
device: auto          # device of the networks: cpu, cuda[:i], mps; auto: CUDA, else MPS, else CPU
threads: 1            # torch intra-op threads of the run (sweeps: 1 per job; why: docs/BENCHMARKS.md)
compile: false        # torch.compile the update step (off by default: docs/BENCHMARKS.md)
flush_denormal: true  # CPU: denormal floats computed as 0 (torch.set_flush_denormal; docs/BENCHMARKS.md)
checkpoint_every: 100_000  # collected frames between checkpoints (<run dir>/checkpoints); 0: only on SIGTERM/Ctrl-C/USR2
resume: null          # a run directory: continue that run in place from its latest checkpoint;
                      # auto: this job's own directory if it holds one, else a fresh start

collector:
  total_frames: 1_000_000        # frames (env steps) collected in the run, the random ones included
  # Frames collected with uniformly random actions before the policy acts. Learning starts with
  # the collector batch that brings the count to this value (frames >= init_random_frames, as
  # TorchRL's sota scripts count): that batch already learns. A run therefore makes
  # (total_frames - init_random_frames + frames_per_batch) * utd_ratio updates when
  # init_random_frames is a multiple of frames_per_batch.
  init_random_frames: 25_000
  frames_per_batch: 1000         # frames per collector batch; the updates follow each batch
  num_envs: 1                    # envs stepped together (a multiple of it per batch); >1 changes the data stream (docs/training.md)

replay_buffer:
  size: 1_000_000                # capacity in transitions; the oldest are overwritten first
  storage: lazy_tensor           # lazy_tensor (RAM) | lazy_memmap (files in replay_buffer.scratch_dir)
  scratch_dir: null              # directory of the lazy_memmap files; null: a temporary one
  prefetch: 0                    # batches sampled ahead in worker threads; 0: none

optim:
  batch_size: 256                # transitions per sampled batch (one update each)
  utd_ratio: 1.0                 # updates per collected frame, once learning has started
  actor_lr: 3.0e-4               # Adam learning rate of the actor
  critic_lr: 3.0e-4              # Adam learning rate of the critic(s)
  weight_decay: 1.0e-4           # Adam L2 weight decay of both networks, as in the sota script
  critic_weight_decay: null      # the critic's L2 weight decay; null: weight_decay
  gamma: 0.99                    # discount factor per env step
  loss_function: l2              # critic regression loss: l1 | l2 | smooth_l1
  target_update_polyak: 0.995    # target ← polyak·target + (1-polyak)·online per target update (τ = 1 - polyak)
  policy_update_delay: 1         # the actor and the targets move on every this many-th update (the learner's schedule); TD3: 2
  adam_eps: 1.0e-8               # Adam's epsilon
  fused: true                    # fused Adam kernel (one kernel for all parameters)

logger:
  backend: csv                   # csv | tensorboard | wandb | none (metrics files under <run dir>/metrics)
  project_name: torchrl_select   # wandb project
  exp_name: ddpg_${env.name}     # wandb run name
  mode: offline                  # wandb mode: offline | online
  eval_iter: 25_000              # evaluate every this many collected frames (and at the end)
  eval_episodes: 10              # noise-free episodes per evaluation
  progress_bar: true             # tqdm bar on stderr (frames, updates/s, last eval return)
  plot: true                     # end of run: learning_curve.png
  video: false                   # end of run: video.mp4 + video_strip.png (needs imageio-ffmpeg, OSMesa/EGL)

hydra:                           # the run's log name, and where run and sweep directories go
  job:
    # the run's log file: <run dir>/<algo>_<env>.log, e.g. ddpg_halfcheetah.log, td3_hopper.log
    name: ${hydra.runtime.choices.algo}_${hydra.runtime.choices.env}
  callbacks:
    sweep_end:                   # a sweep ends by printing its directory and the analysis command
      _target_: torchrl_select.training.app.SweepEnd
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
