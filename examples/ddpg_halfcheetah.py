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

import os
import signal
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

import torchrl_select.training as training  # registers the config schema
from torchrl_select.training.commandline import check_command_line, stop_message
from torchrl_select.training.schema import ConfigError
from torchrl_select.training.submitit_job import end_stopped_job, under_submitit

CONF_DIR = str(Path(__file__).resolve().parent.parent / "conf")


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="config")
def main(cfg: DictConfig) -> None:
    run_dir = HydraConfig.get().runtime.output_dir
    try:
        progress = training.train(cfg, run_dir)
    except ConfigError as err:  # one line, not a traceback (HYDRA_FULL_ERROR=1 shows it)
        if os.environ.get("HYDRA_FULL_ERROR") == "1" or under_submitit():
            raise  # submitit records an exception as the job's failure, not a SystemExit
        print(f"error: {err}", file=sys.stderr)
        raise SystemExit(2) from None
    if progress.stopped_by is not None:  # checkpointed on SIGTERM, Ctrl-C or USR2
        resumed = cfg.resume not in (None, "", "auto")  # continued in the run it resumed
        print(stop_message(cfg.resume if resumed else run_dir, progress, __file__), file=sys.stderr)
        if under_submitit():  # return (a result for the launcher) or requeue on USR2
            end_stopped_job(progress.stopped_by, cfg.resume)
            return
        raise SystemExit(128 + signal.Signals[progress.stopped_by].value)


if __name__ == "__main__":
    check_command_line(CONF_DIR)
    main()
