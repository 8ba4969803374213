"""Checkpoints of a training run and its exact resume, on TorchRL's ``torchrl.checkpoint``.

A checkpoint is a :class:`~torchrl.checkpoint.Checkpoint` written by a
:class:`~torchrl.checkpoint.RunCheckpointer` into ``<run dir>/checkpoints/checkpoint-<frame>``
every ``checkpoint_every`` collected frames, when the run ends, and when the process gets
SIGTERM, Ctrl-C or SIGUSR2 (:class:`~torchrl.checkpoint.StopOnSignal`: the loop finishes its batch,
saves and stops). TorchRL stages each checkpoint in a hidden directory and renames it into
place, so a half-written checkpoint is never the one resumed; then ``integrity.json`` seals
it (:mod:`~torchrl_select.training.integrity`), and the rotation keeps the last
:data:`KEEP_LAST` and the newest one that verifies. Every component is data: tensors in
memmaps, read with ``allow_pickle=False``, and JSON (:mod:`~torchrl_select.training.safe_state`).
A resume verifies the newest checkpoint before reading anything from it, falls back to the
newest one that verifies (saying so, and moving the others to ``checkpoints/set_aside/``), and
instantiates only allow-listed ``_target_`` s (:mod:`~torchrl_select.training.targets`). It
holds:

* ``config`` — the run's config, unresolved (what
  :func:`~torchrl_select.training.resume_config.resume_run_config` resumes);
* ``learner.<name>`` — every module (the loss: actor, critic and their targets) and optimizer
  of the learner;
* ``learner`` — the learner's schedule: its update count (the policy-update delay's phase);
  checkpoints written before it existed resume with the count of ``progress.updates``;
* ``noise`` — the exploration module (its annealing position);
* ``collector`` — frame and iteration counters, env transforms, policy weights;
* ``replay_buffer`` — ``rb.state_dict()``: storage, sampler and writer state, the buffer's
  generator, prefetched batches (:class:`~torchrl_select.training.safe_state.ReplayBufferAdapter`);
* ``rng`` — Python, NumPy and torch generators (:class:`~torchrl.checkpoint.GlobalRNGState`);
* ``envs`` — the Gymnasium generators of the training and evaluation envs (:class:`EnvStates`);
* ``progress`` — the loop's counters (:meth:`~torchrl_select.training.progress.Progress.state_dict`;
  the timings are not saved, and those older checkpoints hold are ignored);
* ``logger`` — the TorchRL logger's position (its in-memory scalar history).

The collector's live env state (the carrier) is not serialisable in general. A checkpoint
taken where an episode has just ended (a batch boundary that is an episode boundary) is
restored exactly: the training env's generator is set back to its state before that reset
(recorded by the env's :class:`~torchrl_select.training.env.ResetSnapshot`, which
``make_env(..., resumable=True)`` adds) and the reset is replayed, which reproduces the first
observation and everything after it.
A checkpoint taken mid-episode resumes with a fresh episode (a warning says so): the run
then continues correctly but no longer matches an uninterrupted run step for step.
"""

from __future__ import annotations

import json
import logging
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf
from torch import nn
from torch.optim import Optimizer
from torchrl.checkpoint import (
    Checkpoint,
    CheckpointError,
    CheckpointRotation,
    GlobalRNGState,
    RunCheckpointer,
)

from torchrl_select import rundir
from torchrl_select.training.diskspace import CheckpointSpaceError, clear_stale
from torchrl_select.training.env import gym_generator, reset_snapshot
from torchrl_select.training.integrity import (
    SealedRotation,
    UnverifiedCheckpoint,
    set_aside,
    verify,
)
from torchrl_select.training.progress import Progress
from torchrl_select.training.records import log_attempt
from torchrl_select.training.safe_state import data_checkpoint, read_component

log = logging.getLogger(__name__)

CHECKPOINT_DIR = rundir.CHECKPOINTS
KEEP_LAST = 2  # checkpoints kept by the rotation: the newest and one spare


def checkpoint_dir(run_dir: str | Path) -> Path:
    """``<run_dir>/checkpoints``, the rotation directory of a run."""
    return Path(run_dir) / CHECKPOINT_DIR


def _rotation_dir(run_dir: str | Path) -> Path:
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ValueError(f"Config key 'resume': run directory {str(run_dir)!r} does not exist.")
    return run_dir if run_dir.name == CHECKPOINT_DIR else checkpoint_dir(run_dir)


def find_checkpoint(
    run_dir: str | Path,
) -> tuple[Path | None, list[UnverifiedCheckpoint]]:
    """The newest complete checkpoint of ``run_dir`` that verifies, and the newer ones that fail.

    Complete means TorchRL published it (its manifest is whole); it verifies when its files
    match its integrity record (:func:`~torchrl_select.training.integrity.verify`).

    Args:
        run_dir: a run directory (the value of ``resume``) or its ``checkpoints`` folder.

    Returns:
        ``(checkpoint, failures)``: the checkpoint, or ``None`` when none verifies, and one
        :class:`~torchrl_select.training.integrity.UnverifiedCheckpoint` for each newer
        checkpoint (for all of them when none verifies), newest first.
    """
    directory = _rotation_dir(run_dir)
    failures = []
    for path in reversed(CheckpointRotation(directory, keep_last=KEEP_LAST).checkpoints()):
        try:
            verify(path)
        except UnverifiedCheckpoint as failure:
            failures.append(failure)
            continue
        return path, failures
    return None, failures


def latest_checkpoint(run_dir: str | Path) -> Path:
    """The newest complete checkpoint of ``run_dir`` that verifies; ``ValueError`` if none.

    Args:
        run_dir: a run directory (the value of ``resume``) or its ``checkpoints`` folder.
    """
    return find_resume(run_dir).checkpoint


@dataclass(frozen=True)
class ResumePoint:
    """Where a resume continues: found and verified once, then handed down.

    Attributes:
        run_dir: the run directory being continued.
        checkpoint: its newest checkpoint that verifies.
        frame: the collected frame the checkpoint was taken at.
        failures: the newer checkpoints that failed verification, newest first.
    """

    run_dir: Path
    checkpoint: Path
    frame: int
    failures: tuple[UnverifiedCheckpoint, ...] = ()

    def component(self, name: str) -> Any:
        """One component of the checkpoint, read as data (``None`` if it has none)."""
        return read_component(self.checkpoint, name)


def find_resume(run_dir: str | Path) -> ResumePoint:
    """The :class:`ResumePoint` of ``run_dir``; ``ValueError`` if no checkpoint verifies.

    What a cut-off save left is cleared first: a ``.backup-*`` of a replaced checkpoint may be
    the checkpoint to resume.

    Args:
        run_dir: a run directory (the value of ``resume``) or its ``checkpoints`` folder.
    """
    clear_stale(_rotation_dir(run_dir))
    path, failures = find_checkpoint(run_dir)
    if path is not None:
        frame = int(Checkpoint.manifest(path)["metadata"]["step"])
        run = Path(run_dir)
        run = run.parent if run.name == CHECKPOINT_DIR else run
        return ResumePoint(run, path, frame, tuple(failures))
    directory = _rotation_dir(run_dir)
    if not failures:
        found = sorted(p.name for p in directory.glob("*")) if directory.is_dir() else []
        raise ValueError(
            f"Config key 'resume': no complete checkpoint in {str(directory)!r} "
            f"(found {found or 'nothing'}); a run writes one every 'checkpoint_every' "
            "frames and on SIGTERM/Ctrl-C."
        )
    raise ValueError(_none_verifies(directory, failures))


def _none_verifies(directory: Path, failures: list[UnverifiedCheckpoint]) -> str:
    listed = "\n  ".join(str(failure) for failure in failures)
    if any(failure.legacy for failure in failures):
        advice = (
            "Finish this run with the code that wrote it (attempts.jsonl names its commit: "
            "'git worktree add <dir> <commit>'), or move "
            f"{str(directory)!r} aside to start the run afresh."
        )
    else:
        advice = (
            "Nothing was loaded. Restore the files from a copy of the run, or move "
            f"{str(directory)!r} aside to start afresh (resume=auto does that itself)."
        )
    head = f"Config key 'resume': no checkpoint in {str(directory)!r} verifies:"
    return f"{head}\n  {listed}\n{advice}"


AUTO_RESUME = "auto"  #: ``resume=auto``: continue this run directory if it holds a checkpoint


def auto_resume_decision(
    run_dir: str | Path, total_frames: int
) -> tuple[str, ResumePoint | None, list[UnverifiedCheckpoint]]:
    """What ``resume=auto`` does in ``run_dir``: ``"finished"``, ``"resume"`` or ``"fresh"``,
    with the :class:`ResumePoint` of a resume and the checkpoints that fail verification.

    ``resume=auto`` makes a job idempotent, so a sweep relaunched into the same sweep directory
    (after the session, the node or a Slurm requeue ended it) continues where it stopped: a run
    whose ``finished.json`` covers ``total_frames`` is left as it is, one with a checkpoint
    that verifies resumes from it, any other starts afresh (and :func:`set_aside_unverified`
    moves its failed checkpoints aside first).

    Args:
        run_dir: the job's run directory.
        total_frames: the ``collector.total_frames`` asked for.

    Raises:
        ValueError: ``finished.json`` is unreadable, or the checkpoints were written by older
            code (TorchRL's pickle-based buffer format): resume=auto neither loads nor
            discards them.

    Examples:
        >>> import tempfile
        >>> auto_resume_decision(tempfile.mkdtemp(), 1000)
        ('fresh', None, [])
    """
    finished = Path(run_dir) / rundir.FINISHED
    if finished.is_file():
        try:
            frames = json.loads(finished.read_text())["frames"]
        except (ValueError, KeyError, TypeError) as err:
            raise ValueError(f"resume=auto: unreadable {str(finished)!r} ({err}).") from err
        if frames >= total_frames:
            return "finished", None, []
    if not Path(run_dir).is_dir():
        return "fresh", None, []
    clear_stale(checkpoint_dir(run_dir))
    path, failures = find_checkpoint(run_dir)
    if path is not None:
        frame = int(Checkpoint.manifest(path)["metadata"]["step"])
        return "resume", ResumePoint(Path(run_dir), path, frame, tuple(failures)), failures
    if any(failure.legacy for failure in failures):
        raise ValueError(_none_verifies(checkpoint_dir(run_dir), failures))
    return "fresh", None, failures


def set_aside_unverified(
    run_dir: str | Path, failures: Sequence[UnverifiedCheckpoint], resumed: Path | None = None
) -> list[Path]:
    """Moves every checkpoint newer than ``resumed`` that fails verification to ``set_aside/``.

    Each move is logged (warning) and recorded in ``attempts.jsonl`` (event ``set-aside``,
    with the reason), so a job that resumed from an older checkpoint, or started afresh,
    says why. Nothing is deleted.

    Args:
        run_dir: the run directory.
        failures: the checkpoints that failed verification (:func:`find_checkpoint`).
        resumed: the checkpoint being resumed, or ``None`` (a fresh start).

    Returns:
        The new paths of the checkpoints set aside.
    """
    moved = []
    for failure in failures:
        target = set_aside(failure.path)
        then = f"resuming from {str(resumed)!r}, which verifies" if resumed else "starting afresh"
        log.warning("%s Moved it to %s; %s.", failure, target, then)
        log_attempt(
            run_dir,
            "set-aside",
            _frame_of(failure.path),
            checkpoint=failure.path.name,
            moved_to=str(target),
            reason=failure.reason,
        )
        moved.append(target)
    return moved


def _frame_of(path: Path) -> int:
    step = path.name.rpartition("-")[2]
    return int(step) if step.isdigit() else 0


# --------------------------------------------------------------------------- env state


class EnvStates:
    """The ``envs`` checkpoint component: Gymnasium generators of the train and eval envs.

    Args:
        parts: the run's parts; ``parts.env`` must carry a
            :class:`~torchrl_select.training.env.ResetSnapshot` (``make_env(...,
            resumable=True)``, as :func:`~torchrl_select.training.build.build` makes it).

    Raises:
        ValueError: the training env has no ``ResetSnapshot``.
    """

    def __init__(self, parts: Any) -> None:
        snapshot = reset_snapshot(parts.env)
        if snapshot is None:
            raise ValueError(
                "The training env has no ResetSnapshot transform, which checkpoints need to "
                "resume exactly: build it with make_env(..., resumable=True)."
            )
        self.parts = parts
        self.snapshot = snapshot
        self.saved: dict | None = None

    def state_dict(self) -> dict[str, Any]:
        """Generators' states (NumPy bit-generator dicts) and the position in the episode."""
        return {
            "train": gym_generator(self.parts.env).bit_generator.state,
            "train_before_reset": self.snapshot.before_reset,
            "train_steps_since_reset": self.snapshot.steps_since_reset,
            "eval": gym_generator(self.parts.eval_env).bit_generator.state,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Keeps ``state`` for :meth:`apply`, which runs after every other component."""
        self.saved = state

    def apply(self) -> bool:
        """Restores the generators and resets the collector; ``True`` if the resume is exact."""
        state = self.saved
        gym_generator(self.parts.eval_env).bit_generator.state = state["eval"]
        train = gym_generator(self.parts.env)
        exact = state["train_steps_since_reset"] == 0 and state["train_before_reset"] is not None
        train.bit_generator.state = state["train_before_reset" if exact else "train"]
        self.parts.collector.reset()  # replays the reset (exact) or starts a fresh episode
        return exact


class _ProgressState:
    """The ``progress`` component: saves the Progress it is handed, keeps the one it loads."""

    def __init__(self) -> None:
        self.progress = Progress()

    def state_dict(self) -> dict[str, Any]:
        return self.progress.state_dict()

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.progress = Progress.from_state_dict(state)


# --------------------------------------------------------------------------- metric files


def truncate_metrics(run_dir: str | Path, frame: int) -> int:
    """Drops rows logged after ``frame`` from the run's CSV files; returns how many went.

    TorchRL's CSV logger appends, so without this a resumed run would log the frames between
    its checkpoint and the interruption twice. Covers ``metrics/scalars/**/*.csv``
    (``step,value``) and ``batch_rewards.csv`` (a header, then ``frame,...``). A last row
    without its newline was cut off mid-write (a killed job): it is dropped too, or the next
    row would be appended onto it.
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
        keep = [line for line in body if _whole(line) and _step(line) <= frame]
        dropped += len(body) - len(keep)
        path.write_bytes(b"".join(head + keep))
    return dropped


def _whole(line: bytes) -> bool:
    return line.endswith(b"\n") and bool(line.strip())


def _step(line: bytes) -> int:
    return int(float(line.split(b",", 1)[0]))


# --------------------------------------------------------------------------- the run


class RunCheckpoints:
    """What a run saves, when, and how a resume puts it back.

    Constructing it changes nothing in ``parts``: it registers them as components.

    Args:
        cfg: the run's config (``checkpoint_every``, ``resume``).
        parts: the run's :class:`~torchrl_select.training.build.Parts`.
        logger: the TorchRL logger, or ``None``.
        run_dir: the run directory; checkpoints go to ``<run_dir>/checkpoints``.
        point: where a resume continues (:func:`find_resume`), or ``None`` for a fresh run.
    """

    def __init__(
        self,
        cfg: DictConfig,
        parts: Any,
        logger: Any,
        run_dir: str | Path,
        point: ResumePoint | None = None,
    ) -> None:
        self.run_dir = Path(run_dir)
        self.learner = parts.learner
        self.envs = EnvStates(parts)
        self.progress = _ProgressState()
        saved_cfg = OmegaConf.to_container(cfg, resolve=False)
        saved_cfg["resume"] = None
        components: dict[str, Any] = {"config": saved_cfg}
        for name, value in vars(parts.learner).items():  # every module and optimizer
            if isinstance(value, nn.Module | Optimizer):
                components[f"learner.{name}"] = value
        components.update(
            learner=parts.learner,  # its schedule (update count)
            noise=parts.noise,
            collector=parts.collector,
            replay_buffer=parts.replay_buffer,
            rng=GlobalRNGState(),
            envs=self.envs,
            progress=self.progress,
        )
        if logger is not None:
            components["logger"] = logger
        self.checkpoint = data_checkpoint(**components)  # no component can hold code
        self.point = point
        every = cfg.checkpoint_every
        self.runner = RunCheckpointer(
            self.checkpoint,
            directory=checkpoint_dir(run_dir),
            interval=every if every > 0 else sys.maxsize,
            keep_last=KEEP_LAST,
            # "logger": a run with logger.backend=none saves none; "learner" is newer than some runs
            optional=("logger", "learner"),
            resume_path=point.checkpoint if point is not None else None,  # verified
        )
        if self.runner.rotation is not None:  # seal each save; never prune the last good one
            directory = self.runner.rotation.directory
            self.runner.rotation = SealedRotation(directory, keep_last=KEEP_LAST)

    def restore(self) -> Progress | None:
        """Restores every component from the newest verified checkpoint when resuming.

        Newer checkpoints that fail verification are moved to ``checkpoints/set_aside/``
        first, each with a warning naming the file that failed. A checkpoint without the
        learner's schedule (written before it was saved) gives the learner the update count
        of the restored progress: every update advances both.

        Returns:
            The restored :class:`~torchrl_select.training.progress.Progress`, or ``None`` for
            a fresh run.

        Raises:
            ValueError: the checkpoint cannot be restored into this run's parts.
        """
        if self.point is None:
            return None
        path = self.point.checkpoint
        set_aside_unverified(self.run_dir, self.point.failures, resumed=path)  # say so, keep
        try:
            self.runner.restore()
        except (CheckpointError, KeyError, RuntimeError, OSError, ValueError) as err:
            raise ValueError(
                f"Checkpoint {str(path)!r} cannot be restored (corrupt, or written by "
                f"other code or config): {err}"
            ) from err
        manifest = Checkpoint.manifest(path)
        progress = self.progress.progress
        if "learner" not in manifest["components"]:
            self.learner.updates = progress.updates
        frame = self.point.frame
        if not self.envs.apply():
            log.warning(
                "Checkpoint at frame %d was taken mid-episode: the resumed run starts a new "
                "episode there and will not match an uninterrupted run step for step.",
                frame,
            )
        dropped = truncate_metrics(self.run_dir, frame)
        (self.run_dir / rundir.FINISHED).unlink(missing_ok=True)
        log.info("Resumed %s at frame %d (%d metric rows after it dropped).", path, frame, dropped)
        return progress

    def save(self, progress: Progress, *, force: bool = False) -> Path | None:
        """Saves when ``checkpoint_every`` frames have passed, or now with ``force``.

        A save the disk has no room for is logged as an error and skipped (training goes on,
        and the next collector batch tries again); the previous checkpoints stay.

        Args:
            progress: the loop's progress; its frame count is the checkpoint's step.
            force: save now, unless this frame is saved already. Defaults to ``False``.
        """
        frame = progress.frames
        self.progress.progress = progress
        try:
            return self.runner.save(frame, force=force)
        except CheckpointSpaceError as err:
            log.error("Checkpoint at frame %d not written: %s.", frame, err.strerror)
            return None
