"""The run's files and counters (names and layout: :mod:`torchrl_select.rundir`)."""

from __future__ import annotations

import csv
import json
import os
import platform
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf
from tensordict import NestedKey, TensorDictBase
from torchrl.record.loggers import Logger, get_logger

from torchrl_select import rundir
from torchrl_select._keys import normalize_key
from torchrl_select.rundir import code_commit
from torchrl_select.training.config import ConfigError


def make_logger(cfg: DictConfig, run_dir: str | Path, point: Any = None) -> Logger | None:
    """TorchRL logger for ``logger.backend`` (``none``: ``None``), writing to ``run_dir``; a
    ``ValueError`` if it needs a missing package. A resume (``point``, a ``ResumePoint``) rebuilds
    it from the checkpoint's saved state (``get_logger(..., state_dict=...)``): W&B continues the
    saved run id, TensorBoard hides the steps logged after the checkpoint, CSV keeps its counters.
    """
    backend = cfg.logger.backend
    if backend in (None, "", "none"):
        return None
    state = point.component("logger") if point is not None else None
    if state is not None:  # config.LOGGER_BACKENDS holds only backends TorchRL can rebuild
        # Where the logger writes follows the run directory, not the saved absolute path:
        # a run directory may have moved, and TensorBoard saves its writer's own directory.
        state = {**state, "log_dir": str(run_dir), "exp_name": rundir.METRICS}
    wandb_kwargs = {
        "project": cfg.logger.project_name,
        "mode": cfg.logger.mode,
        "config": OmegaConf.to_container(cfg, resolve=True),
        "name": cfg.logger.exp_name,
    }
    try:
        logger = get_logger(
            backend,
            logger_name=str(run_dir),
            experiment_name=rundir.METRICS,
            state_dict=state,
            wandb_kwargs=wandb_kwargs,
        )
    except ImportError as err:
        raise ValueError(f"Config key 'logger.backend={backend}' needs a package: {err}") from err
    if backend == "tensorboard" and state is not None:
        # What SummaryWriter(purge_step=frame + 1) does (TorchRL's writer has none): on a
        # SessionLog.START event TensorBoard drops the later steps read before it.
        from tensorboard.compat.proto.event_pb2 import Event, SessionLog

        start = Event(step=point.frame + 1, session_log=SessionLog(status=SessionLog.START))
        logger.experiment.file_writer.add_event(start)
    return logger


class BatchRewardWriter:
    """Appends rows of ``frame`` and one batch's ``|key|`` values (``batch_size`` of them) to
    ``batch_rewards.csv``, whose header names the key; ``append`` keeps an existing file."""

    def __init__(
        self,
        run_dir: str | Path,
        batch_size: int,
        *,
        key: NestedKey = ("next", "reward"),
        append: bool = False,
    ) -> None:
        self.path = Path(run_dir) / rundir.BATCH_REWARDS
        self.batch_size = batch_size
        self.key = normalize_key(key)
        if append and self.path.is_file():
            return
        with self.path.open("w", newline="") as f:
            csv.writer(f).writerow(rundir.batch_record_header(self.key, batch_size))

    def write(self, frame: int, rewards: torch.Tensor) -> None:
        """Writes one row: ``frame`` and the N absolute values of ``rewards`` (any shape)."""
        values = rewards.detach().abs().reshape(-1).tolist()
        if len(values) != self.batch_size:
            got = len(values)
            raise ValueError(f"expected {self.batch_size} values of {self.key!r}, got {got}")
        with self.path.open("a", newline="") as f:
            csv.writer(f).writerow([frame, *(f"{v:.6g}" for v in values)])

    def write_batches(self, frame: int, batches: Sequence[TensorDictBase]) -> None:
        """Writes one row per sampled batch."""
        for batch in batches:
            self.write(frame, batch[self.key])


def plot_curve(
    run_dir: str | Path, frames: Sequence[int], returns: Sequence[float], title: str
) -> Path:
    """Saves the eval-return curve as ``learning_curve.png`` and returns its path."""
    from matplotlib.figure import Figure  # no pyplot: leaves a notebook's backend alone

    fig = Figure(figsize=(6, 4))
    ax = fig.subplots()
    ax.plot(frames, returns, marker="o", markersize=3)
    ax.set_xlabel("collected frames")
    ax.set_ylabel("eval return (mean of noise-free episodes)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    path = Path(run_dir) / rundir.CURVE
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    return path


def write_run_record(
    run_dir: str | Path,
    cfg: DictConfig,
    choices: tuple[str, Sequence[str]] | None = None,
    run_id: str | None = None,
) -> Path:
    """Writes ``run.json`` from the composed config, with ``choices`` (the primary config and
    command-line overrides a resume rebuilds the config from; ``None`` for a config built in
    code) and ``run_id`` (which each checkpoint carries too); touches no random stream."""
    config = OmegaConf.to_container(cfg, resolve=True)
    record = {"run": rundir.describe(config), **rundir.this_machine(code_commit())}
    if choices is not None:
        choices = {"config_name": choices[0], "overrides": list(choices[1])}
    record.update(id=run_id, choices=choices, source="training")
    return rundir.write_record(run_dir, record)


def write_finished(run_dir: str | Path, frames: int, updates: int, wall_time_s: float) -> Path:
    """Writes ``finished.json`` atomically; call it as the very last step of a completed run."""
    payload = {"frames": frames, "updates": updates, "wall_time_s": round(wall_time_s, 3)}
    return rundir.write_atomic(Path(run_dir) / rundir.FINISHED, json.dumps(payload) + "\n")


def log_attempt(run_dir: str | Path, event: str, frame: int, **details: object) -> Path:
    """Adds a line to ``attempts.jsonl`` atomically (read, then written whole): ``event``
    (``start``, ``resume``, ``stopped``, ``finished``) at ``frame``, with the UTC time, host,
    process id and code commit; an unreadable file is a :class:`ConfigError` of one line.

    Examples:
        >>> import json, tempfile
        >>> path = log_attempt(tempfile.mkdtemp(), "start", 0)
        >>> sorted(json.loads(path.read_text()))
        ['code', 'event', 'frame', 'host', 'pid', 'time']
    """
    path = Path(run_dir) / rundir.ATTEMPTS
    try:
        lines = path.read_text(encoding="utf-8").splitlines() if path.is_file() else []
        for line in lines:
            json.loads(line)
    except (OSError, ValueError) as err:
        why = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise ConfigError(
            f"{str(path)!r} is unreadable ({why}); it is written whole or not at all, so it was "
            "damaged outside the run: restore it from a copy of the run, or move it aside."
        ) from None
    entry = {
        "time": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "event": event,
        "frame": frame,
        "host": platform.node(),
        "pid": os.getpid(),
        "code": code_commit(),
        **details,
    }
    return rundir.write_atomic(path, "".join(f"{x}\n" for x in [*lines, json.dumps(entry)]))


@dataclass
class Timings:
    """Wall-clock measurements of this process's learning phase (evaluation excluded), never
    checkpointed: a resumed run reports its own speed."""

    learn_time_s: float = 0.0  #: seconds of learning iterations (collection included)
    learn_frames: int = 0  #: frames collected in those iterations
    learn_updates: int = 0  #: updates made in those iterations
    split: dict[str, float] = field(default_factory=dict)  #: seconds per ``timeit`` split
    iteration_s: list[float] = field(default_factory=list)  #: per learning iteration

    def add_iteration(self, seconds: float, *, frames: int, updates: int) -> None:
        """Adds one learning iteration (collect, store, learn)."""
        self.iteration_s.append(seconds)
        self.learn_time_s += seconds
        self.learn_frames += frames
        self.learn_updates += updates

    def add_splits(self, splits: dict[str, float]) -> None:
        """Adds a learning iteration's ``timeit`` splits (seconds per name, eval included)."""
        for name, value in splits.items():
            self.split[name] = self.split.get(name, 0.0) + value

    @property
    def updates_per_s(self) -> float:
        return self.learn_updates / self.learn_time_s if self.learn_time_s else 0.0

    @property
    def frames_per_s(self) -> float:
        return self.learn_frames / self.learn_time_s if self.learn_time_s else 0.0


@dataclass
class Progress:
    """Counters of a run; :meth:`state_dict` (the :attr:`CHECKPOINTED` fields, no timing, no
    stop signal) is what a checkpoint saves of the loop."""

    frames: int = 0  #: frames collected
    updates: int = 0  #: optimizer steps made
    evals: int = 0  #: evaluations made (``frames // logger.eval_iter`` at the last one)
    eval_frames: list[int] = field(default_factory=list)  #: frame of each evaluation
    eval_returns: list[float] = field(default_factory=list)  #: mean return of each
    stopped_by: str | None = None  #: the signal that stopped the run after a checkpoint
    timings: Timings = field(default_factory=Timings, compare=False, repr=False)

    CHECKPOINTED = ("frames", "updates", "evals", "eval_frames", "eval_returns")

    def state_dict(self) -> dict[str, Any]:
        return {name: getattr(self, name) for name in self.CHECKPOINTED}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Sets the counters saved in ``state`` (its other keys are ignored)."""
        for name in self.CHECKPOINTED:
            setattr(self, name, state[name])
