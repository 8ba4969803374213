"""DDPG on HalfCheetah-v5 from TorchRL's parts, with a configurable replay sampler.

    python examples/ddpg_halfcheetah.py                           # uniform replay
    python examples/ddpg_halfcheetah.py sampler=topk sampler.T=2  # report §2.2 top-k
    python examples/ddpg_halfcheetah.py experiment=quick          # ~5 min on a 2-core CPU
    python examples/ddpg_halfcheetah.py experiment=seed_report sampler=interval
    python examples/ddpg_halfcheetah.py -m seed=0,1,2 sampler=uniform,topk
    python examples/ddpg_halfcheetah.py resume=outputs/<date>/<time>  # continue a stopped run

Config: conf/config.yaml (groups env, sampler, exploration, network, algo, experiment).
The run directory (outputs/… or multirun/…) receives the files listed in
torchrl_select/training/records.py.
"""

import signal
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

import torchrl_select.training as training  # registers the config schema

CONF_DIR = str(Path(__file__).resolve().parent.parent / "conf")


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="config")
def main(cfg: DictConfig) -> None:
    progress = training.train(cfg, HydraConfig.get().runtime.output_dir)
    if progress.stopped_by is not None:  # checkpointed on SIGTERM/Ctrl-C: resume=<run dir>
        raise SystemExit(128 + signal.Signals[progress.stopped_by].value)


if __name__ == "__main__":
    main()
