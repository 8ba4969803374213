# Slurm sweeps through hydra-submitit-launcher (one Slurm array task per run):
#   python examples/ddpg_halfcheetah.py -m experiment=seed_study hydra/launcher=slurm
# Edit the keys marked EDIT for your cluster, or override them on the command line
# (hydra.launcher.partition=cpu hydra.launcher.timeout_min=600). Check what will be
# submitted with --cfg hydra. A run uses one core (synchronous collector, `threads: 1`);
# a 1M-frame HalfCheetah run takes about 5 h on one CPU core, a 200k-frame one under 1 h.
defaults:
  - submitit_slurm

partition: null          # EDIT: null = the cluster's default partition
account: null            # EDIT: billing account, if your cluster needs one
qos: null                # EDIT
timeout_min: 720         # EDIT: wall-clock limit per run, minutes
cpus_per_task: 1         # EDIT: = the config key `threads` (+1 if you raise it)
mem_gb: 4                # EDIT: a 1M-row HalfCheetah buffer is ~0.2 GB; torch + MuJoCo ~1 GB
gpus_per_node: 0         # EDIT: 1 with device=cuda (or auto on GPU nodes)
array_parallelism: 32    # at most this many runs at once
setup: []                # EDIT: shell lines before each run, e.g. ["source .venv/bin/activate"]
