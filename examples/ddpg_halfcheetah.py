"""DDPG on HalfCheetah-v5 from TorchRL's parts, with a configurable replay sampler.

    python examples/ddpg_halfcheetah.py                           # uniform replay
    python examples/ddpg_halfcheetah.py sampler=topk sampler.T=2  # report §2.2 top-k
    python examples/ddpg_halfcheetah.py experiment=quick          # ~5 min on a 2-core CPU
    python examples/ddpg_halfcheetah.py experiment=seed_report sampler=interval
    python examples/ddpg_halfcheetah.py -m seed=0,1,2 sampler=uniform,topk
    python examples/ddpg_halfcheetah.py resume=outputs/<date>/<time>  # continue a stopped run

The Hydra app is torchrl_select/training/app.py (installed, the console script
``torchrl-select-train`` runs it). Config: conf/config.yaml (groups env, sampler, exploration,
network, algo, experiment). The run directory (outputs/… or multirun/…) receives the files
listed in torchrl_select/rundir.py.
"""

from torchrl_select.training.app import main

if __name__ == "__main__":
    main()
