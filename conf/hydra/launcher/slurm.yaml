# Slurm sweeps through hydra-submitit-launcher (one Slurm array task per run):
#   python examples/ddpg_halfcheetah.py -m experiment=seed_study hydra/launcher=slurm \
#       hydra.sweep.dir=multirun/seed_study/main resume=auto
# Edit the keys marked EDIT for your cluster, or override them on the command line
# (hydra.launcher.partition=cpu hydra.launcher.timeout_min=600). Check what will be
# submitted with --cfg hydra. A run uses one core (synchronous collector, `threads: 1`);
# a 1M-frame HalfCheetah run takes about 5 h on one CPU core, a 200k-frame one under 1 h.
# tests/slow/test_slurm.py submits this preset to a one-node Slurm (sbatch accepts its script).
#
# Time limit: Slurm sends USR2 `signal_delay_s` before `timeout_min`; the run finishes its
# collector batch, checkpoints, and submitit requeues the job (at most `max_num_timeout`
# times). The requeued job runs the same command line: with `resume=auto` it continues from
# that checkpoint (without, it is not requeued). See torchrl_select/training/slurm.py.
defaults:
  - submitit_slurm

partition: null          # EDIT: null = the cluster's default partition (sinfo lists them)
account: null            # EDIT: billing account, if your cluster needs one
qos: null                # EDIT
timeout_min: 720         # EDIT: wall-clock limit per job, minutes (≤ the partition's MaxTime)
cpus_per_task: 1         # EDIT: = the config key `threads` (+1 if you raise it)
mem_gb: 4                # EDIT: must fit a node's memory (sbatch refuses more than its RealMemory);
                         # a 1M-row HalfCheetah buffer is ~0.2 GB, torch + MuJoCo ~1 GB
gpus_per_node: 0         # EDIT: must fit the node too: 1 with device=cuda (or auto) on GPU nodes
array_parallelism: 32    # at most this many runs at once
signal_delay_s: 120      # USR2 this long before the time limit: time for a batch and a checkpoint
max_num_timeout: 3       # requeues after a time limit (the plugin's default, 0, never requeues)
setup: []                # EDIT: shell lines before each run, e.g. to activate the environment:
                         #   ["source /path/to/torchrl_select/.venv/bin/activate"]
                         # (the tests' cluster: "source <clone>/.venv/bin/activate", as .ci/run makes it)
