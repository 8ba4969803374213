"""The training entry point: one Hydra app, and config and resume errors as one line.

.. code-block:: bash

    torchrl-select-train sampler=topk sampler.T=2            # installed (wheel or editable)
    torchrl-select-train --config-name td3 sampler=topk2     # TD3 (conf/td3.yaml); sac: SAC
    python examples/ddpg_halfcheetah.py sampler=topk sampler.T=2   # the same app, from a clone

Before Hydra starts, :func:`check_command_line` turns a config that cannot run into one line on
stderr and exit status 2, before torch, TorchRL and MuJoCo are imported (only the job imports
them), so such an error comes in seconds. Hydra then writes the run directory
(``outputs/<date>/<time>``; ``hydra.job.chdir`` stays off) and its log, ``<algo>_<env>.log``
(``conf/hydra/job_logging/run_log.yaml``).
"""

from __future__ import annotations

import contextlib
import difflib
import json
import logging
import os
import re
import shlex
import signal
import sys
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import hydra
from hydra import compose, initialize_config_dir
from hydra.core.hydra_config import HydraConfig
from hydra.errors import HydraException
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from torchrl_select import rundir
from torchrl_select.training.config import AUTO_RESUME, CONF_DIR, PRIMARY_CONFIGS, ConfigError
from torchrl_select.training.slurm import end_stopped_job, under_submitit

CONSOLE_SCRIPT = "torchrl-select-train"
ANALYSIS_COMMAND = "python -m torchrl_select.analysis sweep"
# Named, not __name__ (``__main__`` under ``python -m``): conf/hydra/job_logging/run_log.yaml
# sends "torchrl_select" to stdout and the run's log file, "torchrl_select.run_log" to the file.
log = logging.getLogger("torchrl_select.training.app")
run_log = logging.getLogger("torchrl_select.run_log")


def _launch_command() -> str:
    """How to start this app again, for the resume hint: the script or the console script."""
    launched = Path(sys.argv[0]) if sys.argv and sys.argv[0] else None
    if under_submitit() or launched is None or launched.name == "__main__.py":
        return CONSOLE_SCRIPT
    if launched.suffix == ".py":
        return f"python {os.path.relpath(launched)}"
    return launched.name


def run_summary(run_dir: str | Path, progress: Any, log_name: str) -> str:
    """What a finished run prints last: its last eval, its wall time, where its files are."""
    run_dir = Path(run_dir)
    last = (f"; last eval return {progress.eval_returns[-1]:.2f} at frame "
            f"{progress.eval_frames[-1]:,}") if progress.eval_returns else ""  # fmt: skip
    try:
        wall = json.loads((run_dir / rundir.FINISHED).read_text())["wall_time_s"]
        last += f"; {wall / 60:.1f} min"
    except (OSError, ValueError, KeyError, TypeError):
        pass
    where = [("metrics", run_dir / "metrics"), ("curve", run_dir / rundir.CURVE),
             ("checkpoints", run_dir / "checkpoints"), ("log", run_dir / log_name)]  # fmt: skip
    found = "\n".join(f"  {name}: {path}" for name, path in where if path.exists())
    return f"finished: {progress.frames:,} frames{last}\n{found}".rstrip()


@contextlib.contextmanager
def _run_logging() -> Iterator[None]:
    """The run's lines above the progress bar (tqdm's redirect), and TorchRL's own log lines
    in the run's log file too: TorchRL's logger propagates to no handler Hydra configures."""
    from tqdm.contrib.logging import logging_redirect_tqdm

    ours, torchrl = logging.getLogger("torchrl_select"), logging.getLogger("torchrl")
    files = [h for h in ours.handlers if isinstance(h, logging.FileHandler)]
    for handler in files:
        torchrl.addHandler(handler)
    try:
        with logging_redirect_tqdm(loggers=[ours]):
            yield
    finally:
        for handler in files:  # the next job of a sweep in this process has its own file
            torchrl.removeHandler(handler)


def _train_job(cfg: DictConfig) -> None:
    """One Hydra job: train in Hydra's run directory; a config error ends it with one line."""
    run_dir = HydraConfig.get().runtime.output_dir
    log.info("run directory: %s", run_dir)
    from torchrl_select.training.train import train  # torch: after the command-line check

    try:
        with _run_logging():
            progress = train(cfg, run_dir)
    except ConfigError as err:  # one line, not a traceback (HYDRA_FULL_ERROR=1 shows it)
        run_log.error("error: %s", err)
        if os.environ.get("HYDRA_FULL_ERROR") == "1" or under_submitit():
            raise  # submitit records an exception as the job's failure, not a SystemExit
        print(f"error: {err}", file=sys.stderr)
        raise SystemExit(2) from None
    except Exception:
        run_log.exception("The run failed:")  # the log of a failed run says why
        raise
    if progress.stopped_by is not None:  # checkpointed on SIGTERM, Ctrl-C or USR2
        resumed = cfg.resume not in (None, "", "auto")  # continued in the run it resumed
        where = cfg.resume if resumed else run_dir
        message = stop_message(where, progress, _launch_command())
        run_log.warning(message)
        print(message, file=sys.stderr)
        if under_submitit():  # return (a result for the launcher) or requeue on USR2
            end_stopped_job(progress.stopped_by, cfg.resume)
            return
        raise SystemExit(128 + signal.Signals[progress.stopped_by].value)
    log.info(run_summary(run_dir, progress, f"{HydraConfig.get().job.name}.log"))


class SweepEnd(Callback):
    """Hydra callback (``hydra.callbacks`` in conf/config.yaml): a multirun ends by printing
    its sweep directory and the command that analyses it."""

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        print(sweep_end_message(config.hydra.sweep.dir), flush=True)


def sweep_end_message(sweep_dir: str | Path) -> str:
    """What a finished sweep prints: where it is, and how to analyse it."""
    return (
        f"sweep directory: {sweep_dir}\n"
        f"analyse it with: {ANALYSIS_COMMAND} {shlex.quote(str(sweep_dir))}"
    )


def resume_in_place(args: Sequence[str]) -> list[str]:
    """``args`` with Hydra's run directory set to the run that ``resume=<run dir>`` names, and
    Hydra's ``.hydra/`` output off there: a resume leaves no stray ``outputs/`` directory, keeps
    the run's ``.hydra/`` as launched, and logs to the run's one ``*.log`` (``hydra.job.name``).
    ``resume=auto``, sweeps and a ``hydra.run.dir`` of the user's are left as they are.

    Examples:
        >>> resume_in_place(["resume=runs/a", "collector.total_frames=2000"])[-2:]
        ['hydra.run.dir=runs/a', 'hydra.output_subdir=null']
        >>> resume_in_place(["resume=auto"])
        ['resume=auto']
    """
    args = list(args)
    values = [a.partition("=")[2] for a in args if a.startswith("resume=")]
    own = any(a.startswith(("hydra.run.dir=", "hydra.output_subdir=")) for a in args)
    if not values or values[-1] in ("", "auto", "null") or own or set(args) & set(_MULTIRUN_FLAGS):
        return args
    logs = [p.stem for p in Path(values[-1]).glob("*.log") if _LOG_NAME.fullmatch(p.stem)]
    named = any(a.startswith("hydra.job.name=") for a in args) or len(logs) != 1
    log_name = [] if named else [f"hydra.job.name={logs[0]}"]
    return [*args, f"hydra.run.dir={values[-1]}", "hydra.output_subdir=null", *log_name]


_LOG_NAME = re.compile(r"[A-Za-z0-9_.-]+")


def entry_point(config_name: str = "config") -> Callable[[], None]:
    """The training command (a function of no arguments that reads ``sys.argv`` as a Hydra
    app does) with ``config_name`` as its default primary config: ``"config"`` (DDPG),
    ``"td3"`` or ``"sac"`` (``examples/td3_halfcheetah.py``). ``--config-name`` still wins.

    Examples:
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
        sys.argv[1:] = resume_in_place(sys.argv[1:])
        hydra_main()

    run.__doc__ = f"Trains with the primary config {config_name!r} (a Hydra app; see the module)."
    return run


#: The console script ``torchrl-select-train`` and ``examples/ddpg_halfcheetah.py``.
main = entry_point("config")


_COULD_NOT_OVERRIDE = re.compile(r"Could not override '([^']+)'")
_MULTIRUN_FLAGS = ("-m", "--multirun")
_CONFIG_NAME_FLAGS = ("--config-name", "-cn")


def _keys(node: Any, prefix: str = "") -> list[str]:
    if not isinstance(node, DictConfig):
        return [prefix[:-1]]
    return [k for key in node for k in _keys(node._get_node(key), f"{prefix}{key}.")]


def _unknown_key(key: str, overrides: Sequence[str], config_name: str) -> str:
    """What to say about an override of ``key``, which the composed config does not have."""
    others = [o for o in overrides if not o.lstrip("+~").startswith(key + "=")]
    cfg = compose(config_name, overrides=others)
    parent, _, leaf = key.rpartition(".")
    node = OmegaConf.select(cfg, parent) if parent else cfg
    siblings = sorted(k for k in node if k != "_target_") if isinstance(node, DictConfig) else []
    valid = [k for k in _keys(cfg) if not k.endswith("_target_")]
    near = difflib.get_close_matches(key, valid, n=3, cutoff=0.75)
    message = f"Config key '{key}' does not exist."
    if near:
        message += f" Did you mean {', '.join(repr(k) for k in near)}?"
    if isinstance(node, DictConfig):
        choice = OmegaConf.select(cfg, f"{parent}._target_", default=None) if parent else None
        where = f"'{parent}'" + (f" ({choice})" if choice else "") if parent else "The top level"
        has = f"has the keys {', '.join(siblings)}" if siblings else "takes no keys"
        message += f" {where} {has}."
        if choice:
            message += f" Another option of the group may have it: {parent}=<option>."
    return message


def _one_line(err: Exception) -> str:
    """Hydra's message without its search-path listing, options on one line, plus the cause."""
    text = str(err).split("\nConfig search path")[0].removeprefix("In 'config': ").strip()
    head, _, options = text.partition("\n\nAvailable options in ")
    if options:
        group, _, names = options.partition(":")
        head += f". Available options in {group}: {', '.join(names.split())}."
    cause = str(err.__cause__).split("\n")[0] if err.__cause__ else ""
    return f"{head}: {cause}" if cause else head


def config_error(
    overrides: Sequence[str], conf_dir: str, config_name: str = "config"
) -> str | None:
    """The one-line error that the run of these overrides of ``config_name`` (in the config
    directory ``conf_dir``) would end with, or ``None``."""
    from torchrl_select.training.config import validate

    with initialize_config_dir(config_dir=conf_dir, version_base="1.3"):
        try:
            cfg = compose(config_name, overrides=list(overrides))
        except (HydraException, OmegaConfBaseException) as err:
            found = _COULD_NOT_OVERRIDE.search(str(err))
            if found:
                return _unknown_key(found.group(1), overrides, config_name)
            return _one_line(err)
    if cfg.get("resume") not in (None, "", AUTO_RESUME):
        return None  # resume=<run dir>: the saved config governs, checked when it is read
    try:
        validate(cfg)  # before torch is imported: most errors show in a second
        from torchrl_select.training.parts import instantiate_groups, resolve_device

        resolve_device(cfg.device)
        instantiate_groups(cfg)  # the samplers' and builders' own argument checks
    except ConfigError as err:
        return str(err)
    return None


def _without_config_name(args: list[str], config_name: str) -> tuple[list[str], str]:
    """``args`` less Hydra's ``--config-name``/``-cn`` flag, and the primary config it names."""
    rest: list[str] = []
    words = iter(args)
    for arg in words:
        flag, equals, value = arg.partition("=")
        if flag in _CONFIG_NAME_FLAGS:
            config_name = value if equals else next(words, config_name)
        else:
            rest.append(arg)
    return rest, config_name


def check_command_line(
    conf_dir: str, argv: Sequence[str] | None = None, config_name: str = "config"
) -> None:
    """Exits with status 2 and one line on stderr if the config of ``argv`` (defaults to
    ``sys.argv[1:]``; its ``--config-name``/``-cn`` wins over ``config_name``) cannot run.

    Sweeps (``-m``), Hydra's other flags (``--cfg``, ``--help``, …) and ``hydra.*`` overrides
    are left to Hydra; ``HYDRA_FULL_ERROR=1`` turns the check off (Hydra's full traceback).
    """
    args = list(sys.argv[1:] if argv is None else argv)
    if os.environ.get("HYDRA_FULL_ERROR") == "1" or any(a in _MULTIRUN_FLAGS for a in args):
        return
    args, config_name = _without_config_name(args, config_name)
    if any(a.startswith("-") for a in args):
        return
    overrides = [a for a in args if not a.lstrip("+~").startswith(("hydra.", "hydra/"))]
    message = config_error(overrides, conf_dir, config_name)
    if message is not None:
        print(f"error: {message}", file=sys.stderr)
        raise SystemExit(2)


def stop_message(run_dir: str, progress: Any, command: str) -> str:
    """What a run stopped by a signal tells the user: where it stopped, and the ``command``
    (how it was launched) that resumes ``run_dir``."""
    from torchrl_select.training.resume import latest_checkpoint

    try:
        saved = f"checkpoint {latest_checkpoint(run_dir)}"
    except ValueError:
        saved = "no checkpoint (it was not written)"
    return (
        f"Stopped by {progress.stopped_by} at frame {progress.frames:,}; {saved}. Resume with:\n"
        f"  {command} resume={run_dir}"
    )


if __name__ == "__main__":
    main()
