"""Checkpoints of a training run and its exact resume, on TorchRL's ``torchrl.checkpoint``.

A checkpoint is a :class:`~torchrl.checkpoint.Checkpoint` written by a
:class:`~torchrl.checkpoint.RunCheckpointer` into ``<run dir>/checkpoints/checkpoint-<frame>``
every ``checkpoint_every`` collected frames, when the run ends, and when the process gets
SIGTERM or Ctrl-C (:class:`~torchrl.checkpoint.StopOnSignal`: the loop finishes its batch,
saves and stops). TorchRL stages each checkpoint in a hidden directory and renames it into
place, and its rotation keeps the last :data:`KEEP_LAST`, so a half-written checkpoint is
never the one resumed. It holds:

* ``config`` — the run's config, unresolved (what :func:`resume_run_config` resumes);
* ``learner.<name>`` — every module (the loss: actor, critic and their targets) and optimizer
  of the learner;
* ``noise`` — the exploration module (its annealing position);
* ``collector`` — frame and iteration counters, env transforms, policy weights;
* ``replay_buffer`` — ``rb.dumps``: storage, sampler and writer state, the buffer's generator;
* ``rng`` — Python, NumPy and torch generators (:class:`~torchrl.checkpoint.GlobalRNGState`);
* ``envs`` — the Gymnasium generators of the training and evaluation envs (:class:`EnvStates`);
* ``progress`` — the loop's :class:`~torchrl_select.training.loop.Progress` record;
* ``logger`` — the TorchRL logger's position (its in-memory scalar history).

The collector's live env state (the carrier) is not serialisable in general. A checkpoint
taken where an episode has just ended (a batch boundary that is an episode boundary) is
restored exactly: the training env's generator is set back to its state before that reset
and the reset is replayed, which reproduces the first observation and everything after it.
A checkpoint taken mid-episode resumes with a fresh episode (a warning says so): the run
then continues correctly but no longer matches an uninterrupted run step for step.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import logging
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf
from tensordict import TensorDictBase
from torch import nn
from torch.optim import Optimizer
from torchrl.checkpoint import (
    Checkpoint,
    CheckpointError,
    CheckpointRotation,
    GlobalRNGState,
    RunCheckpointer,
    resume_config,
)
from torchrl.envs import EnvBase, Transform, TransformedEnv

from torchrl_select import rundir

log = logging.getLogger(__name__)

CHECKPOINT_DIR = rundir.CHECKPOINTS
KEEP_LAST = 2  # checkpoints kept by the rotation: the newest and one spare
#: Keys a resume may change; any other difference from the checkpoint's config is an error.
RESUME_MAY_CHANGE = (
    "resume",
    "checkpoint_every",
    "collector.total_frames",
    "threads",
    "logger.progress_bar",
    "logger.plot",
    "logger.video",
)


# --------------------------------------------------------------------------- config


def _override_key(override: str) -> str:
    return override.partition("=")[0].lstrip("+~")


def _flat(node: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(node, dict):
        out: dict[str, Any] = {}
        for key, value in node.items():
            out.update(_flat(value, f"{prefix}{key}."))
        return out
    return {prefix[:-1]: node}


def checkpoint_dir(run_dir: str | Path) -> Path:
    """``<run_dir>/checkpoints``, the rotation directory of a run."""
    return Path(run_dir) / CHECKPOINT_DIR


def latest_checkpoint(run_dir: str | Path) -> Path:
    """The newest complete checkpoint of ``run_dir``; raises ``ValueError`` when it has none.

    Args:
        run_dir: a run directory (the value of ``resume``) or its ``checkpoints`` folder.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ValueError(f"Config key 'resume': run directory {str(run_dir)!r} does not exist.")
    directory = run_dir if run_dir.name == CHECKPOINT_DIR else checkpoint_dir(run_dir)
    latest = CheckpointRotation(directory, keep_last=KEEP_LAST).latest()  # complete ones only
    if latest is None:
        found = sorted(p.name for p in directory.glob("*")) if directory.is_dir() else []
        raise ValueError(
            f"Config key 'resume': no complete checkpoint in {str(directory)!r} "
            f"(found {found or 'nothing'}); a run writes one every 'checkpoint_every' "
            "frames and on SIGTERM/Ctrl-C."
        )
    return latest


AUTO_RESUME = "auto"  #: ``resume=auto``: continue this run directory if it holds a checkpoint


def auto_resume_decision(run_dir: str | Path, total_frames: int) -> str:
    """What ``resume=auto`` does in ``run_dir``: ``"finished"``, ``"resume"`` or ``"fresh"``.

    ``resume=auto`` makes a job idempotent, so a sweep relaunched into the same sweep directory
    (after the session, the node or a Slurm requeue ended it) continues where it stopped: a run
    whose ``finished.json`` covers ``total_frames`` is left as it is, one with a complete
    checkpoint resumes from it, any other starts afresh.

    Args:
        run_dir: the job's run directory.
        total_frames: the ``collector.total_frames`` asked for.

    Examples:
        >>> import tempfile
        >>> auto_resume_decision(tempfile.mkdtemp(), 1000)
        'fresh'
    """
    finished = Path(run_dir) / rundir.FINISHED
    if finished.is_file():
        try:
            frames = json.loads(finished.read_text())["frames"]
        except (ValueError, KeyError, TypeError) as err:
            raise ValueError(f"resume=auto: unreadable {str(finished)!r} ({err}).") from err
        if frames >= total_frames:
            return "finished"
    try:
        latest_checkpoint(run_dir)
    except ValueError:
        return "fresh"
    return "resume"


def resume_run_config(cfg: DictConfig, overrides: Sequence[str] | None = None) -> DictConfig:
    """The config of the run ``cfg.resume`` names: its saved config plus allowed overrides.

    Under Hydra, ``resume=<run dir>`` alone continues the run as it was configured, and a
    command line that repeats the original overrides is accepted too. Outside Hydra (no
    ``overrides``), ``cfg`` itself is the request. Either way, a value that differs from the
    saved config, other than the keys in :data:`RESUME_MAY_CHANGE`, raises ``ValueError``
    naming each key with its saved and requested value.

    Args:
        cfg: the config composed for this invocation (``resume`` set).
        overrides: this invocation's command-line overrides. Defaults to Hydra's task
            overrides; outside a Hydra app, ``None`` means "all of ``cfg``".

    Returns:
        The config to run, with ``resume`` set.
    """
    path = latest_checkpoint(cfg.resume)
    try:
        saved = Checkpoint.read_component(path, "config")
    except (KeyError, CheckpointError, OSError, ValueError) as err:
        raise ValueError(f"Checkpoint {str(path)!r} has no readable config: {err}") from err
    if overrides is None:
        from hydra.core.hydra_config import HydraConfig

        if HydraConfig.initialized():
            overrides = list(HydraConfig.get().overrides.task)
    if overrides is None:  # a config built in code: all of it is the request
        _check_same_config(saved, OmegaConf.to_container(cfg, resolve=False), path)
        resumed = OmegaConf.create(saved)
        for key in RESUME_MAY_CHANGE:
            OmegaConf.update(resumed, key, OmegaConf.select(cfg, key), merge=False)
        return resumed
    allowed = [o for o in overrides if _override_key(o) in RESUME_MAY_CHANGE]
    if len(allowed) < len(overrides):  # the command line restates a config: it must agree
        requested = _requested(cfg, allowed)
        _check_same_config(
            {k: v for k, v in _flat(saved).items() if k in requested}, requested, path
        )
    resumed = resume_config(cfg, path, overrides=allowed)
    resumed.resume = str(cfg.resume)
    return resumed


def _requested(cfg: DictConfig, allowed: list[str]) -> dict[str, Any]:
    """The flat keys the command line sets: ``cfg`` against the defaults it was composed from."""
    asked = _flat(OmegaConf.to_container(cfg, resolve=False))
    from hydra import compose
    from hydra.core.hydra_config import HydraConfig

    if not HydraConfig.initialized():  # overrides given in code: every key counts
        return asked
    defaults = _flat(
        OmegaConf.to_container(compose(HydraConfig.get().job.config_name, allowed), resolve=False)
    )
    return {
        k: asked.get(k, "<absent>")
        for k in asked.keys() | defaults.keys()
        if asked.get(k, "<absent>") != defaults.get(k, "<absent>")
    }


def _check_same_config(saved: dict, requested: dict, path: Path) -> None:
    a, b = _flat(saved), _flat(requested)
    diffs = [
        f"{key}: {a.get(key, '<absent>')!r} in the checkpoint, {b.get(key, '<absent>')!r} asked"
        for key in sorted(set(a) | set(b))
        if key not in RESUME_MAY_CHANGE and a.get(key) != b.get(key)
    ]
    if diffs:
        raise ValueError(
            f"Config key 'resume': the checkpoint {str(path)!r} was written by a different "
            "config:\n  " + "\n  ".join(diffs) + "\nResume with 'resume=<run dir>' alone (the "
            f"saved config) or with the original overrides; only {list(RESUME_MAY_CHANGE)} "
            "may change."
        )


# --------------------------------------------------------------------------- env state


def _gym_generator(env: EnvBase) -> np.random.Generator:
    base = env.base_env if isinstance(env, TransformedEnv) else env
    return base._env.unwrapped.np_random  # the Gymnasium env inside TorchRL's GymEnv


class ResetSnapshot(Transform):
    """Records the Gymnasium generator's state before each reset and the steps since it.

    With it, a checkpoint taken right after an episode ended (the collector has already
    reset the env) can replay that reset on resume: same first observation, same generator.
    """

    def __init__(self) -> None:
        super().__init__()
        self.before_reset: dict | None = None
        self.steps_since_reset = 0

    def _reset_env_preprocess(self, tensordict: TensorDictBase | None) -> TensorDictBase | None:
        self.before_reset = copy.deepcopy(_gym_generator(self.parent).bit_generator.state)
        self.steps_since_reset = 0
        return tensordict

    def _reset(
        self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase
    ) -> TensorDictBase:
        return tensordict_reset

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        self.steps_since_reset += 1
        return next_tensordict


class EnvStates:
    """The ``envs`` checkpoint component: Gymnasium generators of the train and eval envs.

    Args:
        parts: the run's parts; a :class:`ResetSnapshot` is appended to ``parts.env``.
    """

    def __init__(self, parts: Any) -> None:
        self.parts = parts
        self.snapshot = ResetSnapshot()
        parts.env.append_transform(self.snapshot)
        self.saved: dict | None = None

    def state_dict(self) -> dict[str, Any]:
        """Generators' states (NumPy bit-generator dicts) and the position in the episode."""
        return {
            "train": _gym_generator(self.parts.env).bit_generator.state,
            "train_before_reset": self.snapshot.before_reset,
            "train_steps_since_reset": self.snapshot.steps_since_reset,
            "eval": _gym_generator(self.parts.eval_env).bit_generator.state,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Keeps ``state`` for :meth:`apply`, which runs after every other component."""
        self.saved = state

    def apply(self) -> bool:
        """Restores the generators and resets the collector; ``True`` if the resume is exact."""
        state = self.saved
        _gym_generator(self.parts.eval_env).bit_generator.state = state["eval"]
        train = _gym_generator(self.parts.env)
        exact = state["train_steps_since_reset"] == 0 and state["train_before_reset"] is not None
        train.bit_generator.state = state["train_before_reset" if exact else "train"]
        self.parts.collector.reset()  # replays the reset (exact) or starts a fresh episode
        return exact


class _ProgressState:
    """``state_dict`` view of the loop's Progress dataclass."""

    def __init__(self, progress: Any) -> None:
        self.progress = progress

    def state_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self.progress)

    def load_state_dict(self, state: dict[str, Any]) -> None:
        for key, value in state.items():
            setattr(self.progress, key, value)


# --------------------------------------------------------------------------- metric files


def truncate_metrics(run_dir: str | Path, frame: int) -> int:
    """Drops rows logged after ``frame`` from the run's CSV files; returns how many went.

    TorchRL's CSV logger appends, so without this a resumed run would log the frames between
    its checkpoint and the interruption twice. Covers ``metrics/scalars/**/*.csv``
    (``step,value``) and ``batch_rewards.csv`` (a header, then ``frame,...``).
    """
    run_dir = Path(run_dir)
    dropped = 0
    files = [(p, False) for p in sorted((run_dir / rundir.SCALARS).rglob("*.csv"))]
    files.append((run_dir / rundir.BATCH_REWARDS, True))
    for path, has_header in files:
        if not path.is_file():
            continue
        lines = path.read_bytes().splitlines(keepends=True)  # keep the bytes as written
        head, body = (lines[:1], lines[1:]) if has_header else ([], lines)
        keep = [line for line in body if line.strip() and _step(line) <= frame]
        dropped += len(body) - len(keep)
        path.write_bytes(b"".join(head + keep))
    return dropped


def _step(line: bytes) -> int:
    return int(float(line.split(b",", 1)[0]))


# --------------------------------------------------------------------------- the run


class RunCheckpoints:
    """What a run saves, when, and how a resume puts it back.

    Args:
        cfg: the run's config (``checkpoint_every``, ``resume``).
        parts: the run's :class:`~torchrl_select.training.build.Parts`.
        progress: the loop's Progress record (restored in place).
        logger: the TorchRL logger, or ``None``.
        run_dir: the run directory; checkpoints go to ``<run_dir>/checkpoints``.
    """

    def __init__(
        self, cfg: DictConfig, parts: Any, progress: Any, logger: Any, run_dir: str | Path
    ) -> None:
        self.run_dir = Path(run_dir)
        self.envs = EnvStates(parts)
        saved_cfg = OmegaConf.to_container(cfg, resolve=False)
        saved_cfg["resume"] = None
        components: dict[str, Any] = {"config": saved_cfg}
        for name, value in vars(parts.learner).items():  # every module and optimizer
            if isinstance(value, nn.Module | Optimizer):
                components[f"learner.{name}"] = value
        components.update(
            noise=parts.noise,
            collector=parts.collector,
            replay_buffer=parts.replay_buffer,
            rng=GlobalRNGState(),
            envs=self.envs,
            progress=_ProgressState(progress),
        )
        if logger is not None:
            components["logger"] = logger
        self.checkpoint = Checkpoint(**components)
        every = cfg.checkpoint_every
        self.runner = RunCheckpointer(
            self.checkpoint,
            directory=checkpoint_dir(run_dir),
            interval=every if every > 0 else sys.maxsize,
            keep_last=KEEP_LAST,
            optional=("logger",),  # a run may resume with another logger backend
            resume_path=latest_checkpoint(cfg.resume) if cfg.resume else None,
        )

    def restore(self) -> bool:
        """Restores every component from the latest checkpoint when resuming.

        Returns:
            Whether a checkpoint was restored (``False`` for a fresh run).

        Raises:
            ValueError: the checkpoint cannot be restored into this run's parts.
        """
        path = self.runner.resume_path
        if path is None:
            return False
        try:
            self.runner.restore()
        except (CheckpointError, KeyError, RuntimeError, OSError, ValueError) as err:
            raise ValueError(
                f"Checkpoint {str(path)!r} cannot be restored (corrupt, or written by "
                f"other code or config): {err}"
            ) from err
        frame = int(Checkpoint.manifest(path)["metadata"]["step"])
        if not self.envs.apply():
            log.warning(
                "Checkpoint at frame %d was taken mid-episode: the resumed run starts a new "
                "episode there and will not match an uninterrupted run step for step.",
                frame,
            )
        dropped = truncate_metrics(self.run_dir, frame)
        (self.run_dir / rundir.FINISHED).unlink(missing_ok=True)
        log.info("Resumed %s at frame %d (%d metric rows after it dropped).", path, frame, dropped)
        return True

    def save(self, frame: int, *, force: bool = False) -> Path | None:
        """Saves when ``checkpoint_every`` frames have passed, or now with ``force``."""
        return self.runner.save(frame, force=force)
