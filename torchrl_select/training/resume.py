"""Checkpoints and the exact resume: save, rotate, and find-and-verify *once*.

TODO
"""

from __future__ import annotations

import errno
import functools
import hashlib
import json
import logging
import os
import shutil
import sys
from collections.abc import Collection, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from itertools import takewhile
from pathlib import Path
from typing import Any

import torch
from omegaconf import DictConfig, ListConfig, OmegaConf
from tensordict import TensorDict, TensorDictBase
from torch import nn
from torch.optim import Optimizer
from torchrl.checkpoint import (
    Checkpoint,
    CheckpointError,
    CheckpointOptions,
    CheckpointRotation,
    GlobalRNGState,
    JSONCheckpointAdapter,
    RunCheckpointer,
    StateDictCheckpointAdapter,
    resume_config,
)
from torchrl.checkpoint._checkpoint import _decode_state_dict_value
from torchrl.data.replay_buffers import ReplayBuffer

from torchrl_select import rundir
from torchrl_select.training.config import CONF_DIR
from torchrl_select.training.parts import gym_generator, reset_snapshot
from torchrl_select.training.records import Progress, log_attempt

# --------------------------------------------------------------------------- checkpoint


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
    match its integrity record (:func:`~torchrl_select.training.resume.verify`).

    Args:
        run_dir: a run directory (the value of ``resume``) or its ``checkpoints`` folder.

    Returns:
        ``(checkpoint, failures)``: the checkpoint, or ``None`` when none verifies, and one
        :class:`~torchrl_select.training.resume.UnverifiedCheckpoint` for each newer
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
            :class:`~torchrl_select.training.parts.ResetSnapshot` (``make_env(...,
            resumable=True)``, as :func:`~torchrl_select.training.parts.build` makes it).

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
        parts: the run's :class:`~torchrl_select.training.parts.Parts`.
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
            The restored :class:`~torchrl_select.training.records.Progress`, or ``None`` for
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


# --------------------------------------------------------------------------- integrity


INTEGRITY_FILE = "integrity.json"
INTEGRITY_FORMAT = "torchrl_select.integrity"
INTEGRITY_VERSION = 1
HASH = "sha256"
SET_ASIDE_DIR = "set_aside"  #: ``checkpoints/set_aside/``: checkpoints that failed verification
#: Adapters whose payloads this package reads; any other component is refused before loading.
KNOWN_ADAPTERS = ("torchrl.json", "torchrl.state_dict", "torchrl_select.replay_buffer")
LEGACY_ADAPTER = "torchrl.dump_load"  # what TorchRL's default used for the buffer: pickles
_CHUNK = 1 << 20
_STAGED_RECORD = f".{INTEGRITY_FILE}.tmp"  # a seal cut off before its rename


class UnverifiedCheckpoint(ValueError):
    """A checkpoint that cannot be shown to hold what was saved; the message says why.

    Args:
        path: the checkpoint.
        reason: what failed, naming the file.
        legacy: whether older code wrote it (TorchRL's pickle-based buffer format).
    """

    def __init__(self, path: Path, reason: str, *, legacy: bool = False) -> None:
        super().__init__(f"Checkpoint {str(path)!r} {reason}")
        self.path = path
        self.reason = reason
        self.legacy = legacy


def _digest(path: Path) -> str:
    digest = hashlib.new(HASH)
    with path.open("rb") as file:
        while chunk := file.read(_CHUNK):
            digest.update(chunk)
    return digest.hexdigest()


def _files(checkpoint: Path) -> dict[str, Path]:
    """Every file of ``checkpoint`` but its record, by POSIX path relative to it."""
    files = {}
    for path in sorted(checkpoint.rglob("*")):
        if path.is_symlink():
            raise UnverifiedCheckpoint(
                checkpoint,
                f"holds a symbolic link, {path.relative_to(checkpoint).as_posix()!r}: a "
                "checkpoint holds regular files only.",
            )
        if path.is_file() and path.name not in (INTEGRITY_FILE, _STAGED_RECORD):
            files[path.relative_to(checkpoint).as_posix()] = path
    return files


def seal(checkpoint: str | Path) -> Path:
    """Writes ``integrity.json`` into a published checkpoint: each file's size and SHA-256.

    The record is written to a temporary file and renamed, so a torn record never verifies.

    Args:
        checkpoint: the checkpoint directory.

    Returns:
        The path of the record.

    Examples:
        >>> import tempfile
        >>> from torchrl.checkpoint import Checkpoint
        >>> path = Checkpoint(progress={"frames": 5}).save(f"{tempfile.mkdtemp()}/c")
        >>> record = json.loads(seal(path).read_text())
        >>> sorted(record["files"])
        ['components/0000-progress/value.json', 'manifest.json']
        >>> verify(path)  # passes silently
    """
    checkpoint = Path(checkpoint)
    record = {
        "format": INTEGRITY_FORMAT,
        "version": INTEGRITY_VERSION,
        "hash": HASH,
        "files": {
            name: {"size": path.stat().st_size, HASH: _digest(path)}
            for name, path in _files(checkpoint).items()
        },
    }
    target = checkpoint / INTEGRITY_FILE
    staged = checkpoint / _STAGED_RECORD
    staged.write_text(json.dumps(record, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    os.replace(staged, target)
    return target


def verify(checkpoint: str | Path) -> None:
    """Raises :class:`UnverifiedCheckpoint` unless ``checkpoint`` matches its integrity record.

    Checks, in this order, before reading any payload: the components use adapters this
    package reads (else: written by older code, or by other code), the record exists and is
    readable, no file is a link, the files are exactly those recorded, each is JSON or a
    memmap, each has its recorded size, and each its recorded SHA-256.

    Args:
        checkpoint: a checkpoint directory with a readable manifest.
    """
    checkpoint = Path(checkpoint)
    _check_adapters(checkpoint)
    record = _read_record(checkpoint)
    files = _files(checkpoint)
    recorded = record["files"]
    for name in sorted(set(files) - set(recorded)):
        raise UnverifiedCheckpoint(checkpoint, f"holds {name!r}, which its record does not list.")
    for name in sorted(set(recorded) - set(files)):
        raise UnverifiedCheckpoint(checkpoint, f"lacks {name!r}, which its record lists.")
    for name in files:
        if not name.endswith(DATA_SUFFIXES):
            raise UnverifiedCheckpoint(
                checkpoint,
                f"holds {name!r}, which is neither JSON nor a memmap: this code writes and "
                f"reads only {list(DATA_SUFFIXES)} files.",
            )
    for name, path in files.items():  # sizes first: cheap, and they catch any truncation
        size, expected = path.stat().st_size, recorded[name]["size"]
        if size != expected:
            raise UnverifiedCheckpoint(
                checkpoint, f"is damaged: {name!r} has {size} bytes, its record says {expected}."
            )
    for name, path in files.items():
        if _digest(path) != recorded[name][HASH]:
            raise UnverifiedCheckpoint(
                checkpoint,
                f"is damaged: the content of {name!r} differs from its record ({HASH}; same "
                "size, so overwritten, e.g. zero-filled).",
            )


def is_verified(checkpoint: str | Path) -> bool:
    """Whether :func:`verify` passes for ``checkpoint``."""
    try:
        verify(checkpoint)
    except (UnverifiedCheckpoint, CheckpointError, OSError):
        return False
    return True


def _check_adapters(checkpoint: Path) -> None:
    try:
        components = Checkpoint.manifest(checkpoint)["components"]
    except (CheckpointError, OSError, ValueError) as err:
        raise UnverifiedCheckpoint(checkpoint, f"has no readable manifest ({err}).") from err
    for name, entry in sorted(components.items()):
        if entry["adapter"] == LEGACY_ADAPTER:
            raise UnverifiedCheckpoint(
                checkpoint,
                f"was written before checkpoints became data only: its {name!r} component "
                "is TorchRL's dump, with a pickled prefetch queue ('prefetch.pkl'), which "
                "resume does not unpickle.",
                legacy=True,
            )
        if entry["adapter"] not in KNOWN_ADAPTERS:
            raise UnverifiedCheckpoint(
                checkpoint,
                f"stores its {name!r} component with the adapter {entry['adapter']!r}; resume "
                f"reads only {list(KNOWN_ADAPTERS)}.",
            )


def _read_record(checkpoint: Path) -> dict[str, Any]:
    path = checkpoint / INTEGRITY_FILE
    if not path.is_file():
        raise UnverifiedCheckpoint(
            checkpoint,
            f"has no integrity record ({INTEGRITY_FILE}): its save was cut off after TorchRL "
            "published it and before it was sealed, so it is unverified.",
        )
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
        ok = (
            record["format"] == INTEGRITY_FORMAT
            and record["version"] == INTEGRITY_VERSION
            and record["hash"] == HASH
            and all(
                isinstance(entry["size"], int) and isinstance(entry[HASH], str)
                for entry in record["files"].values()
            )
        )
    except (ValueError, KeyError, TypeError, AttributeError) as err:
        raise UnverifiedCheckpoint(
            checkpoint, f"has an unreadable integrity record ({INTEGRITY_FILE}: {err!r})."
        ) from err
    if not ok:
        raise UnverifiedCheckpoint(
            checkpoint,
            f"has an integrity record ({INTEGRITY_FILE}) of another format; this code reads "
            f"format {INTEGRITY_FORMAT!r} version {INTEGRITY_VERSION} with {HASH}.",
        )
    return record


def set_aside(checkpoint: str | Path) -> Path:
    """Moves ``checkpoint`` into the rotation's ``set_aside/`` folder, out of its reach.

    Nothing is deleted: the rotation never sees the folder, so it neither resumes nor prunes
    what is in it.

    Returns:
        The new path, ``<rotation dir>/set_aside/<name>`` (with ``-<n>`` if that exists).
    """
    checkpoint = Path(checkpoint)
    folder = checkpoint.parent / SET_ASIDE_DIR
    folder.mkdir(exist_ok=True)
    target, n = folder / checkpoint.name, 1
    while target.exists():
        target, n = folder / f"{checkpoint.name}-{n}", n + 1
    os.replace(checkpoint, target)
    return target


class SealedRotation(CheckpointRotation):
    """TorchRL's checkpoint rotation, sealing each checkpoint and keeping a verified one.

    :meth:`save` publishes through TorchRL, then :func:`seal` s the checkpoint, then prunes.
    :meth:`prune` keeps the ``keep_last`` newest checkpoints, as TorchRL does, and also the
    newest one that verifies, however old: the last good checkpoint is never pruned away.

    Args:
        directory: the rotation directory.
        keep_last: how many of the newest checkpoints to keep.

    Examples:
        >>> import tempfile
        >>> from torchrl.checkpoint import Checkpoint
        >>> rotation = SealedRotation(tempfile.mkdtemp(), keep_last=1)
        >>> saved = [rotation.save(Checkpoint(step={"n": n}), step=n) for n in (1, 2, 3)]
        >>> [p.name for p in rotation.checkpoints()], is_verified(saved[-1])
        (['checkpoint-000000000003'], True)
    """

    def __init__(self, directory: str | Path, *, keep_last: int) -> None:
        super().__init__(directory, keep_last=keep_last)
        self._publishing = False

    def save(
        self,
        checkpoint: Checkpoint,
        *,
        step: int,
        metadata: Mapping[str, Any] | None = None,
        components: Collection[str] | None = None,
        component_options: Mapping[str, CheckpointOptions] | None = None,
    ) -> Path:
        """Saves a checkpoint at ``step``, seals it, then applies the retention policy.

        Raises:
            CheckpointSpaceError: the disk lacks room for it (checked before writing, or hit
                while writing); what the attempt staged is removed, older checkpoints stay.
        """
        clear_stale(self.directory)
        check_space(self.directory, estimated_bytes(checkpoint.components))
        self._publishing = True  # TorchRL prunes right after publishing: not before the seal
        try:
            path = super().save(
                checkpoint,
                step=step,
                metadata=metadata,
                components=components,
                component_options=component_options,
            )
        except OSError as err:
            clear_stale(self.directory)
            if err.errno == errno.ENOSPC and not isinstance(err, CheckpointSpaceError):
                raise CheckpointSpaceError(errno.ENOSPC, f"Disk full while saving: {err}") from err
            raise
        finally:
            self._publishing = False
        seal(path)
        self.prune(sealed=path)
        return path

    def prune(self, sealed: Path | None = None) -> tuple[Path, ...]:
        """Removes checkpoints beyond the ``keep_last`` newest, but never the newest verified.

        Args:
            sealed: a checkpoint just sealed by this process (verified without rehashing).

        Returns:
            The removed paths.
        """
        if self._publishing:
            return ()
        paths = list(self.checkpoints())
        keep = set(paths[-self.keep_last :])
        for path in reversed(paths):
            if path == sealed or is_verified(path):
                keep.add(path)
                break
        removed = tuple(path for path in paths if path not in keep)
        for path in removed:
            self._remove_atomically(path)
        return removed


# --------------------------------------------------------------------------- safe_state


DATA_SUFFIXES = (".json", ".memmap")  #: the only files a checkpoint of this package holds


def check_data_files(directory: Path) -> None:
    """Raises :class:`~torchrl.checkpoint.CheckpointError` unless ``directory`` holds only
    regular ``.json`` and ``.memmap`` files (and folders of them).

    Examples:
        >>> import tempfile
        >>> from pathlib import Path
        >>> folder = Path(tempfile.mkdtemp())
        >>> _ = (folder / "state.json").write_text("{}")
        >>> check_data_files(folder)
        >>> _ = (folder / "prefetch.pkl").write_bytes(b"")
        >>> try:
        ...     check_data_files(folder)
        ... except CheckpointError as err:
        ...     print("prefetch.pkl' is neither JSON nor a memmap" in str(err))
        True
    """
    for path in sorted(directory.rglob("*")):
        if path.is_symlink():
            raise CheckpointError(
                f"Checkpoint file {str(path)!r} is a symbolic link: a checkpoint holds regular "
                "files only, and resume does not follow links."
            )
        if path.is_file() and not path.name.endswith(DATA_SUFFIXES):
            raise CheckpointError(
                f"Checkpoint file {str(path)!r} is neither JSON nor a memmap: this code writes "
                f"and reads only {list(DATA_SUFFIXES)} files, so it is not loaded (a pickle "
                "or torch file in a checkpoint could run code)."
            )


def read_state(path: Path, map_location: Any = None) -> Any:
    """The state dict stored by TorchRL's state-dict adapter below ``path``, read as data.

    Args:
        path: the component directory (``state/`` memmap folder and ``state.json``).
        map_location: device mapping for the tensors, as in :meth:`Checkpoint.load`.

    Returns:
        The decoded state dict; its tensors are copies, not views of the checkpoint's files.
    """
    check_data_files(path)
    directory = path / StateDictCheckpointAdapter.state_directory
    schema_file = path / StateDictCheckpointAdapter.schema_filename
    if not directory.is_dir() or not schema_file.is_file():
        raise CheckpointError(
            f"Checkpoint component {str(path)!r} has no state-dict payload "
            f"('{directory.name}/' and '{schema_file.name}')."
        )
    tensors = TensorDict.load_memmap(directory, allow_pickle=False)
    schema = json.loads(schema_file.read_text(encoding="utf-8"))
    return _decode_state_dict_value(schema, tensors, map_location)


def read_component(checkpoint: str | Path, name: str) -> Any:
    """One component's state dict, read from a directory checkpoint as data, before the
    object it belongs to exists (the logger, built from its saved state).

    :meth:`Checkpoint.read_component <torchrl.checkpoint.Checkpoint.read_component>` does the
    same through TorchRL's state-dict adapter, which reads tensors with ``allow_pickle``
    unset; this reads them with :func:`read_state`.

    Args:
        checkpoint: the checkpoint directory.
        name: the component's name in the checkpoint's manifest.

    Returns:
        The stored state dict, or ``None`` when the checkpoint has no such component.

    Raises:
        CheckpointError: the component is not a state-dict payload of data files.

    Examples:
        >>> import tempfile, torch
        >>> with tempfile.TemporaryDirectory() as tmpdir:
        ...     _ = data_checkpoint(policy=torch.nn.Linear(2, 1)).save(f"{tmpdir}/c")
        ...     sorted(read_component(f"{tmpdir}/c", "policy")), read_component(f"{tmpdir}/c", "x")
        (['bias', 'weight'], None)
    """
    record = Checkpoint.manifest(checkpoint)["components"].get(name)
    if record is None:
        return None
    if record["adapter"] != SafeStateDictAdapter.adapter_id:
        raise CheckpointError(
            f"Checkpoint component {name!r} uses adapter {record['adapter']!r}, not a state dict."
        )
    return read_state(Path(checkpoint) / record["path"])


class SafeStateDictAdapter(StateDictCheckpointAdapter):
    """TorchRL's state-dict adapter, reading its payload without pickle.

    Saving is TorchRL's (the ``directory`` payload); the adapter id and version are TorchRL's
    too, since the files are the same. Loading accepts only that payload, reads the tensors
    with ``TensorDict.load_memmap(..., allow_pickle=False)`` and decodes ``state.json`` with
    TorchRL's codec; a ``state.pt`` (``torch.save``) or any other file is refused.

    Examples:
        >>> import tempfile, torch
        >>> from torchrl.checkpoint import Checkpoint
        >>> source, target = torch.nn.Linear(2, 1), torch.nn.Linear(2, 1)
        >>> with tempfile.TemporaryDirectory() as tmpdir:
        ...     _ = Checkpoint(policy=source).save(f"{tmpdir}/c")
        ...     loaded = Checkpoint().register("policy", target, adapter=SafeStateDictAdapter())
        ...     _ = loaded.load(f"{tmpdir}/c")
        >>> bool((source.weight == target.weight).all())
        True
    """

    def __init__(self) -> None:
        super().__init__(payload_format="directory")

    def load(
        self,
        component: Any,
        path: Path,
        *,
        map_location: Any,
        tensor_load_kwargs: Mapping[str, Any],
        args: tuple[Any, ...],
        kwargs: Mapping[str, Any],
    ) -> Any:
        """Restores ``component`` with ``load_state_dict`` from the data below ``path``."""
        del tensor_load_kwargs  # only meaningful for torch.load, which this adapter never calls
        component.load_state_dict(read_state(path, map_location), *args, **kwargs)
        return None


class _StateView:
    """Hands a ready state dict to TorchRL's state-dict writer."""

    def __init__(self, state: Any) -> None:
        self.state = state

    def state_dict(self) -> Any:
        return self.state


class ReplayBufferAdapter(SafeStateDictAdapter):
    """A replay buffer as data: its ``state_dict()`` in TorchRL's state-dict payload.

    ``ReplayBuffer.state_dict`` takes its snapshot under the buffer's locks: storage (the
    TensorDict's tensors), sampler and writer state (JSON values), transforms, counters, the
    buffer's generator, and the prefetched batches, each a ``(TensorDict, info)`` pair that is
    stored as the batch's own state dict. Restoring initialises an empty lazy storage from the
    saved first row (so a memmap storage is allocated in its ``scratch_dir``, as TorchRL's
    storage checkpointer does) and then calls ``ReplayBuffer.load_state_dict``, which copies
    the rows in place and requeues the prefetched batches. Only the filled rows are saved
    (TorchRL's ``dumps`` writes the whole capacity), so the checkpoint grows with the data.

    Examples:
        >>> import tempfile, torch
        >>> from tensordict import TensorDict
        >>> from torchrl.checkpoint import Checkpoint
        >>> from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
        >>> def buffer():
        ...     return TensorDictReplayBuffer(storage=LazyTensorStorage(10), batch_size=4,
        ...                                   generator=torch.Generator().manual_seed(0))
        >>> source, target = buffer(), buffer()
        >>> _ = source.extend(TensorDict(obs=torch.arange(6.0), batch_size=[6]))
        >>> with tempfile.TemporaryDirectory() as tmpdir:
        ...     _ = data_checkpoint(rb=source).save(f"{tmpdir}/c")
        ...     _ = data_checkpoint(rb=target).load(f"{tmpdir}/c")
        >>> len(target), bool((source.sample()["obs"] == target.sample()["obs"]).all())
        (6, True)
    """

    adapter_id = "torchrl_select.replay_buffer"
    format_version = 1

    def save(
        self,
        component: Any,
        path: Path,
        *,
        args: tuple[Any, ...],
        kwargs: Mapping[str, Any],
    ) -> Any:
        """Writes ``component.state_dict()`` below ``path``, prefetched batches as tensors."""
        if args or kwargs:
            raise TypeError("The replay-buffer checkpoint adapter takes no save options.")
        state = component.state_dict()
        state["_storage"] = _filled_rows(component.storage, state["_storage"])
        prefetch = state.get("_prefetch_state")
        if prefetch is not None:
            prefetch["queue"] = [
                {"batch": batch.state_dict(), "info": info} for batch, info in prefetch["queue"]
            ]
        return super().save(_StateView(state), path, args=(), kwargs={})

    def load(
        self,
        component: Any,
        path: Path,
        *,
        map_location: Any,
        tensor_load_kwargs: Mapping[str, Any],
        args: tuple[Any, ...],
        kwargs: Mapping[str, Any],
    ) -> Any:
        """Restores the buffer ``component`` from the data below ``path``."""
        if args or kwargs:
            raise TypeError("The replay-buffer checkpoint adapter takes no load options.")
        state = read_state(path, map_location)
        prefetch = state.get("_prefetch_state")
        if prefetch is not None:
            prefetch["queue"] = tuple(
                (TensorDict().load_state_dict(item["batch"], strict=False), item["info"])
                for item in prefetch["queue"]
            )
        state["_storage"] = _fill_storage(component.storage, state["_storage"])
        component.load_state_dict(state)
        return None


def _filled_rows(storage: Any, saved: dict[str, Any]) -> dict[str, Any]:
    """The storage's state with only its filled rows, so a checkpoint grows with the data.

    The rows past ``len(storage)`` of a 1-D storage that is not yet full were never written
    (their bytes are whatever the allocation held) and are never sampled.
    """
    rows = getattr(storage, "_storage", None)
    if not saved.get("initialized") or not isinstance(rows, TensorDictBase) or storage.ndim != 1:
        return saved
    filled = len(storage)
    if filled >= rows.shape[0]:
        return saved
    plain = rows[:filled].apply(lambda t: t.as_subclass(torch.Tensor))  # views, no copy
    return {**saved, "_storage": plain.state_dict()}


def _fill_storage(storage: Any, saved: Mapping[str, Any]) -> Mapping[str, Any]:
    """Allocates an empty lazy storage like the saved one and copies the saved rows in.

    Returns the storage state for ``ReplayBuffer.load_state_dict``: the saved one when it
    holds every row, else the storage's own (now filled) rows, which it copies onto themselves.
    """
    _allocate_storage(storage, saved)
    if not saved["initialized"]:
        return saved
    rows = TensorDict().load_state_dict(saved["_storage"], strict=False)  # views, no copy
    capacity = storage._storage.shape[0]
    if storage.ndim != 1 or rows.shape[0] >= capacity:
        return saved
    storage._storage[: rows.shape[0]] = rows
    own = storage._storage.apply(lambda t: t.as_subclass(torch.Tensor))
    return {**saved, "_storage": own.state_dict()}


def _allocate_storage(storage: Any, saved: Mapping[str, Any]) -> None:
    """Initialises an empty lazy storage like the saved one, so the rows are copied into it."""
    if not saved["initialized"] or storage.initialized:
        return
    if not isinstance(saved["_storage"], Mapping):
        raise CheckpointError(
            "The replay buffer's checkpoint holds a tensor storage; this adapter restores "
            "TensorDict storages only."
        )
    rows = TensorDict().load_state_dict(saved["_storage"], strict=False)  # views, no copy
    # What TorchRL's TensorStorageCheckpointer.loads does before copying rows in: private API.
    storage._init(rows[0])


_JSON_TYPES = (dict, list, str, int, float, bool, type(None))


def data_checkpoint(**components: Any) -> Checkpoint:
    """A :class:`~torchrl.checkpoint.Checkpoint` of ``components`` that restores data only.

    JSON values (the config) use TorchRL's JSON adapter, replay buffers the
    :class:`ReplayBufferAdapter`, every other component the :class:`SafeStateDictAdapter`
    (so it needs ``state_dict``/``load_state_dict``); no component can fall back to
    TorchRL's ``dump``/``load`` adapter, the one that pickles.

    Args:
        **components: named components, as for :class:`~torchrl.checkpoint.Checkpoint`.

    Returns:
        The checkpoint.
    """
    checkpoint = Checkpoint()
    checkpoint.register_adapter(object, SafeStateDictAdapter())
    checkpoint.register_adapter(ReplayBuffer, ReplayBufferAdapter())  # looked up first
    for name, value in components.items():
        json_value = isinstance(value, _JSON_TYPES)
        checkpoint.register(name, value, adapter=JSONCheckpointAdapter() if json_value else None)
    return checkpoint


# --------------------------------------------------------------------------- resume_config


RESUME_MAY_CHANGE = (
    "resume",
    "checkpoint_every",
    "collector.total_frames",
    "threads",
    "logger.progress_bar",
    "logger.plot",
    "logger.video",
)


def resume_run_config(
    cfg: DictConfig, point: ResumePoint, overrides: Sequence[str] | None = None
) -> DictConfig:
    """The config of the run ``cfg.resume`` names: its saved config plus allowed overrides.

    Under Hydra, ``resume=<run dir>`` alone continues the run as it was configured, and a
    command line that repeats the original overrides is accepted too. Every override typed,
    other than the keys in :data:`RESUME_MAY_CHANGE`, must agree with the saved config, even
    one equal to the default: ``key=value`` is compared at ``key``, ``group=option`` at every
    key the option sets. Outside Hydra (no ``overrides``), ``cfg`` itself is the request, all
    of it. A disagreement raises ``ValueError`` naming each key with its saved and requested
    value. Before that, every ``_target_`` of the saved config is checked against the
    allow-list (:func:`~torchrl_select.training.resume.check_targets`).

    Args:
        cfg: the config composed for this invocation (``resume`` set).
        point: the checkpoint the resume continues from
            (:func:`~torchrl_select.training.resume.find_resume`).
        overrides: this invocation's command-line overrides. Defaults to Hydra's task
            overrides; outside a Hydra app, ``None`` means "all of ``cfg``".

    Returns:
        The config to run, with ``resume`` set.
    """
    path = point.checkpoint
    try:
        saved = Checkpoint.read_component(path, "config")
    except (KeyError, CheckpointError, OSError, ValueError) as err:
        raise ValueError(f"Checkpoint {str(path)!r} has no readable config: {err}") from err
    check_targets(saved, str(path))  # before anything could instantiate it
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
    typed = [o for o in overrides if _override_key(o) not in RESUME_MAY_CHANGE]
    if typed:  # the command line restates (part of) a config: it must agree
        keys = _typed_keys(typed, allowed)
        asked = _flat(OmegaConf.to_container(cfg, resolve=False))
        _check_same_config(_within(_flat(saved), keys), _within(asked, keys), path)
    resumed = resume_config(cfg, path, overrides=allowed)
    resumed.resume = str(cfg.resume)
    return resumed


def _within(flat: dict[str, Any], keys: set[str]) -> dict[str, Any]:
    """The entries of ``flat`` at or below any of ``keys``."""
    return {
        k: v for k, v in flat.items() if any(k == key or k.startswith(f"{key}.") for key in keys)
    }


@contextmanager
def _composer() -> Iterator[Any]:
    """Yields ``compose(overrides)`` on this run's primary config (Hydra's, or ``conf/``)."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.hydra_config import HydraConfig

    name = HydraConfig.get().job.config_name if HydraConfig.initialized() else "config"
    if GlobalHydra.instance().is_initialized():
        yield lambda overrides: compose(name, overrides)
        return
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        yield lambda overrides: compose(name, overrides)


def _typed_keys(typed: list[str], allowed: list[str]) -> set[str]:
    """The config keys the ``typed`` overrides set, whatever their values.

    ``key=value`` (and ``+key``, ``~key``) sets ``key``. ``group=option`` sets the group's
    node (``env``, or its ``@package``) whole, every key written in the option's file (a
    ``_global_`` preset's keys at the root) or in a config its defaults list pulls in, and
    every key whose value the option changes (composing with the option and without the group).
    """
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    parsed = OverridesParser.create().parse_overrides(typed)
    keys: set[str] = set()
    with _composer() as compose:

        def flat(overrides: list[str]) -> dict[str, Any]:
            return _flat(OmegaConf.to_container(compose(overrides), resolve=False))

        groups = set(GlobalHydra.instance().config_loader().list_groups(""))
        for line, override in zip(typed, parsed, strict=True):
            name = override.key_or_group
            if override.is_hydra_override():
                continue
            if name not in groups and "/" not in name:
                keys.add(name)
                continue
            option = override.value() if isinstance(override.value(), str) else None
            keys.update(_option_keys(name, option, override.package))
            try:
                with_option = flat([*allowed, line])
            except (HydraException, OmegaConfBaseException):  # it needs the other overrides:
                keys.update(flat([*allowed, *typed]))  # compare the whole config then
                continue
            try:
                without_option = flat([*allowed, f"~{name}"])
            except (HydraException, OmegaConfBaseException):  # a group that cannot be left out
                without_option = flat(allowed)
            keys.update(
                k
                for k in with_option.keys() | without_option.keys()
                if with_option.get(k, _ABSENT) != without_option.get(k, _ABSENT)
            )
    return keys


def _option_keys(
    group: str, option: str | None, package: str | None, _seen: frozenset[str] = frozenset()
) -> set[str]:
    """The group's package node, the keys written in ``<group>/<option>.yaml``, and those of
    every config its own ``defaults`` list pulls in (``- seed_study``, ``override /network:
    ddpg_paper``), so that a preset's key counts even where it equals the root default."""
    header = None
    written: set[str] = set()
    included: set[str] = set()
    for conf_dir in config_dirs():
        path = conf_dir / group / f"{option}.yaml"
        if option is None or not path.is_file() or str(path) in _seen:
            continue
        lines = path.read_text(encoding="utf-8").splitlines()
        comments = takewhile(lambda x: not x.strip() or x.lstrip().startswith("#"), lines)
        marks = (line.split("@package", 1)[1].strip() for line in comments if "@package" in line)
        header = next(marks, None)  # Hydra's '# @package' header, in the leading comments
        content = OmegaConf.to_container(OmegaConf.load(path), resolve=False)
        if isinstance(content, dict):
            written = set(_flat({k: v for k, v in content.items() if k != "defaults"}))
            for entry in content.get("defaults") or []:
                included |= _default_entry_keys(entry, group, _seen | {str(path)})
        break
    node = package or header or group.replace("/", ".")
    node = "" if node == "_global_" else node.removeprefix("_global_.")
    own = {f"{node}.{key}" if node else key for key in written} | ({node} if node else set())
    return own | included


def _default_entry_keys(entry: Any, group: str, seen: frozenset[str]) -> set[str]:
    """The keys one entry of a defaults list sets, read as Hydra does: a bare name is an
    option of the including config's own group, ``[override|optional] [/]group[@package]:
    option`` an option of another group (``/``: from the config root)."""
    if isinstance(entry, str):
        return set() if entry == "_self_" else _option_keys(group, entry, None, seen)
    if not isinstance(entry, dict) or len(entry) != 1:
        return set()
    ((key, option),) = entry.items()
    words = str(key).split()
    name, _, package_text = words[-1].partition("@")
    package = package_text or None
    if name.startswith("/"):
        name = name[1:]
    elif group:  # relative to the including config's group, as Hydra resolves it
        name = f"{group}/{name}"
    options = option if isinstance(option, list) else [option]
    keys: set[str] = set()
    for choice in options:
        keys |= _option_keys(name, choice if isinstance(choice, str) else None, package, seen)
    return keys


_ABSENT = object()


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


def _override_key(override: str) -> str:
    return override.partition("=")[0].lstrip("+~")


def _flat(node: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(node, dict):
        out: dict[str, Any] = {}
        for key, value in node.items():
            out.update(_flat(value, f"{prefix}{key}."))
        return out
    return {prefix[:-1]: node}


# --------------------------------------------------------------------------- targets


TRUST_ENV = "TORCHRL_SELECT_TRUSTED_TARGETS"


def iter_targets(node: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """Yields ``(key, value)`` for every ``_target_`` entry below ``node`` (dicts and lists).

    Examples:
        >>> list(iter_targets({"a": {"_target_": "m.f", "x": [{"_target_": "m.g"}]}}))
        [('a._target_', 'm.f'), ('a.x.0._target_', 'm.g')]
    """
    if isinstance(node, DictConfig | ListConfig):
        node = OmegaConf.to_container(node, resolve=False)
    if isinstance(node, dict):
        for key, value in node.items():
            if key == "_target_":
                yield f"{prefix}{key}", value
            else:
                yield from iter_targets(value, f"{prefix}{key}.")
    elif isinstance(node, list):
        for index, value in enumerate(node):
            yield from iter_targets(value, f"{prefix}{index}.")


def _conf_targets(conf_dir: Path) -> set[str]:
    targets = set()
    for path in sorted(conf_dir.rglob("*.yaml")):
        content = OmegaConf.load(path)
        targets.update(v for _, v in iter_targets(content) if isinstance(v, str))
    return targets


def _store_targets() -> set[str]:
    from hydra.core.config_store import ConfigStore

    import torchrl_select.configs  # noqa: F401  registers TorchRL's trainer configs and ours

    def nodes(repo: dict) -> Iterator[Any]:
        for value in repo.values():
            yield from nodes(value) if isinstance(value, dict) else (value.node,)

    return {
        v
        for node in nodes(ConfigStore.instance().repo)
        for _, v in iter_targets(node)
        if isinstance(v, str)
    }


@functools.cache
def _allowed(conf_dirs: tuple[Path, ...]) -> frozenset[str]:
    targets = _store_targets()
    for conf_dir in conf_dirs:
        targets |= _conf_targets(conf_dir)
    return frozenset(targets)


def config_dirs() -> tuple[Path, ...]:
    """``conf/`` of this install, plus the file-based config sources of a running Hydra app."""
    dirs = [CONF_DIR]
    from hydra.core.hydra_config import HydraConfig

    if HydraConfig.initialized():
        for source in HydraConfig.get().runtime.config_sources:
            if source.provider != "hydra" and source.schema == "file":
                dirs.append(Path(source.path))
    return tuple(dict.fromkeys(d.resolve() for d in dirs if d.is_dir()))


def allowed_targets() -> frozenset[str]:
    """The ``_target_`` strings resume instantiates without an opt-in.

    Examples:
        >>> allowed = allowed_targets()
        >>> "torchrl_select.TopKRewardSampler" in allowed, "torch.load" in allowed
        (True, False)
    """
    return _allowed(config_dirs())


def trusted_prefixes() -> tuple[str, ...]:
    """The module prefixes named in ``TORCHRL_SELECT_TRUSTED_TARGETS`` (none when unset).

    Raises:
        ValueError: an entry is not a dotted Python name.
    """
    prefixes = tuple(p.strip() for p in os.environ.get(TRUST_ENV, "").split(",") if p.strip())
    for prefix in prefixes:
        if not all(part.isidentifier() for part in prefix.split(".")):
            raise ValueError(
                f"Environment variable {TRUST_ENV}: {prefix!r} is not a module prefix; give "
                "comma-separated dotted names, e.g. 'mypkg.samplers,otherpkg'."
            )
    return prefixes


def check_targets(config: Any, source: str) -> None:
    """Raises ``ValueError`` naming every ``_target_`` of ``config`` that resume may not import.

    Args:
        config: the saved config (a dict or an OmegaConf node).
        source: where it came from, for the message (the checkpoint's path).
    """
    found = list(iter_targets(config))
    if not found:
        return
    allowed, prefixes = allowed_targets(), trusted_prefixes()

    def trusted(target: Any) -> bool:
        if not isinstance(target, str):
            return False
        return target in allowed or any(target == p or target.startswith(f"{p}.") for p in prefixes)

    refused = [(key, value) for key, value in found if not trusted(value)]
    if refused:
        listed = "\n  ".join(f"{key}: {value!r}" for key, value in refused)
        raise ValueError(
            f"Config key 'resume': the config saved in {source!r} names code that resume does "
            f"not import:\n  {listed}\nResume instantiates only the _target_s of this "
            f"install's conf/ and of TorchRL's ConfigStore nodes ({len(allowed)} names, e.g. "
            "'torchrl_select.TopKRewardSampler'). To resume a run that uses your own class, "
            f"name its module prefix in the environment variable {TRUST_ENV} (comma-separated, "
            f"e.g. {TRUST_ENV}=mypkg.samplers)."
        )


# --------------------------------------------------------------------------- diskspace


log = logging.getLogger(__name__)

MARGIN_BYTES = 16 << 20  # JSON, metadata and the integrity record, with room to spare
_INCOMPLETE = (".stage-", ".archive-")
_BACKUP = ".backup-"


class CheckpointSpaceError(OSError):
    """The disk has too little free space for the next checkpoint (``errno.ENOSPC``)."""


def _tensor_bytes(values: Any) -> int:
    if isinstance(values, torch.Tensor):
        return values.numel() * values.element_size()
    if isinstance(values, Mapping):
        return sum(_tensor_bytes(v) for v in values.values())
    if isinstance(values, list | tuple):
        return sum(_tensor_bytes(v) for v in values)
    return 0


def _buffer_bytes(buffer: ReplayBuffer) -> int:
    storage = buffer.storage
    rows = getattr(storage, "_storage", None)
    if rows is None or not getattr(storage, "initialized", False):
        return 0
    filled = len(storage)
    per_row = sum(t[:1].numel() * t.element_size() for t in rows.values(True, True))
    return filled * per_row


def estimated_bytes(components: Mapping[str, Any]) -> int:
    """What a checkpoint of ``components`` writes, roughly: stored rows, weights, optimizer
    state, plus :data:`MARGIN_BYTES`.

    Examples:
        >>> estimated_bytes({"net": nn.Linear(1000, 1000)}) - MARGIN_BYTES
        4004000
    """
    total = MARGIN_BYTES
    for value in components.values():
        if isinstance(value, ReplayBuffer):
            total += _buffer_bytes(value)
        elif isinstance(value, nn.Module):
            total += _tensor_bytes(value.state_dict())
        elif isinstance(value, Optimizer):
            total += _tensor_bytes(value.state_dict()["state"])
    return total


def check_space(directory: str | Path, needed: int) -> None:
    """Raises :class:`CheckpointSpaceError` if ``directory``'s disk has less than ``needed``
    bytes free."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    free = shutil.disk_usage(directory).free
    if free < needed:
        raise CheckpointSpaceError(
            errno.ENOSPC,
            f"No room for a checkpoint in {str(directory)!r}: it needs about "
            f"{needed / 2**20:,.0f} MiB, the disk has {free / 2**20:,.0f} MiB free. The "
            "previous checkpoints are kept; free some space (or point the run elsewhere) and "
            "the next save will be written",
        )


def clear_stale(directory: str | Path) -> list[Path]:
    """Removes what cut-off saves left in a rotation directory; returns the paths handled."""
    directory = Path(directory)
    if not directory.is_dir():
        return []
    handled = []
    for path in sorted(directory.glob(".*")):
        name = path.name
        if not path.is_dir() or path.is_symlink():
            continue
        if any(marker in name for marker in _INCOMPLETE):
            shutil.rmtree(path)
        elif _BACKUP in name:
            original = directory / name[1:].split(_BACKUP)[0]
            if original.exists():
                shutil.rmtree(path)
            else:  # the replacement never arrived: the backup is the checkpoint
                path.rename(original)
        else:
            continue
        log.warning("Checkpoints: cleared %s, left by a save that was cut off.", path)
        handled.append(path)
    return handled
