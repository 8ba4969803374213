"""The training entry point: one Hydra app, run by the console script and the example scripts.

.. code-block:: bash

    torchrl-select-train sampler=topk sampler.T=2            # installed (wheel or editable)
    torchrl-select-train --config-name td3 sampler=topk2     # TD3 (conf/td3.yaml); sac: SAC
    python examples/ddpg_halfcheetah.py sampler=topk sampler.T=2   # the same app, from a clone
    python -m torchrl_select.training.app experiment=quick   # the same app, without the script

The primary configs are ``config`` (DDPG), ``td3`` and ``sac`` in this install's config
directory (:data:`~torchrl_select.training.configdir.CONF_DIR`); ``--config-name`` picks one,
and :func:`entry_point` makes an entry whose default is another (``examples/td3_halfcheetah.py``).
Before Hydra starts, :func:`~torchrl_select.training.commandline.check_command_line` turns a
config that cannot run into one line on stderr and exit status 2. Hydra then writes the run
directory (``outputs/<date>/<time>`` under the working directory; ``hydra.job.chdir`` stays
off, so relative paths on the command line mean what they say).
"""

from __future__ import annotations

import os
import signal
import sys
from collections.abc import Callable
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

import torchrl_select.training as training  # registers the config schema
from torchrl_select.training.commandline import check_command_line, stop_message
from torchrl_select.training.configdir import CONF_DIR, PRIMARY_CONFIGS
from torchrl_select.training.schema import ConfigError
from torchrl_select.training.submitit_job import end_stopped_job, under_submitit

__all__ = ["entry_point", "main"]

CONSOLE_SCRIPT = "torchrl-select-train"


def _launch_command() -> str:
    """How to start this app again, for the resume hint: the script or the console script."""
    launched = Path(sys.argv[0]) if sys.argv and sys.argv[0] else None
    if under_submitit() or launched is None or launched.name == "__main__.py":
        return CONSOLE_SCRIPT
    if launched.suffix == ".py":
        return f"python {os.path.relpath(launched)}"
    return launched.name


def _train_job(cfg: DictConfig) -> None:
    """One Hydra job: train in Hydra's run directory; a config error ends it with one line."""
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
        where = cfg.resume if resumed else run_dir
        print(stop_message(where, progress, _launch_command()), file=sys.stderr)
        if under_submitit():  # return (a result for the launcher) or requeue on USR2
            end_stopped_job(progress.stopped_by, cfg.resume)
            return
        raise SystemExit(128 + signal.Signals[progress.stopped_by].value)


def entry_point(config_name: str = "config") -> Callable[[], None]:
    """The training command with ``config_name`` as its default primary config.

    Args:
        config_name: one of ``"config"`` (DDPG), ``"td3"``, ``"sac"``. Defaults to ``"config"``.
            ``--config-name`` on the command line still chooses another.

    Returns:
        A function of no arguments that reads ``sys.argv`` as a Hydra app does.

    Raises:
        ValueError: ``config_name`` is not one of the primary configs.

    Examples:
        >>> td3 = entry_point("td3")  # what examples/td3_halfcheetah.py runs
        >>> entry_point("ddpg")
        Traceback (most recent call last):
        ...
        ValueError: config_name must be one of 'config', 'td3', 'sac', got 'ddpg'.
    """
    if config_name not in PRIMARY_CONFIGS:
        allowed = ", ".join(repr(name) for name in PRIMARY_CONFIGS)
        raise ValueError(f"config_name must be one of {allowed}, got {config_name!r}.")
    app = hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name=config_name)
    hydra_main = app(_train_job)

    def run() -> None:
        check_command_line(str(CONF_DIR), config_name=config_name)
        hydra_main()

    run.__doc__ = f"Trains with the primary config {config_name!r} (a Hydra app; see the module)."
    return run


#: The console script ``torchrl-select-train`` and ``examples/ddpg_halfcheetah.py``.
main = entry_point("config")

if __name__ == "__main__":
    main()
