"""Checkpoints and the exact resume: save, rotate, and find-and-verify *once*.

A run directory is data, never code. :func:`find_resume` verifies the newest checkpoint once
(a :class:`ResumePoint`, handed down); :func:`resume_config` rebuilds the config from this
install's ``conf/`` and the choices ``run.json`` records, parsed as data, and compares it value
by value with the checkpoint's. Checkpoints hold JSON and tensor memmaps only; their seal
(:func:`seal`) catches damage and mixing runs. One process writes a run at a time
(:class:`RunLock`).
"""

from __future__ import annotations

import errno
import fcntl
import hashlib
import json
import logging
import os
import re
import shutil
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf
from tensordict import TensorDict, TensorDictBase
from torch import nn
from torch.optim import Optimizer
from torchrl.checkpoint import (
    Checkpoint,
    CheckpointError,
    CheckpointRotation,
    GlobalRNGState,
    JSONCheckpointAdapter,
    RunCheckpointer,
    StateDictCheckpointAdapter,
)
from torchrl.checkpoint._checkpoint import _decode_state_dict_value
from torchrl.data.replay_buffers import ReplayBuffer

from torchrl_select import rundir
from torchrl_select.training.config import CONF_DIR, PRIMARY_CONFIGS, ConfigError
from torchrl_select.training.parts import gym_generators, reset_snapshot
from torchrl_select.training.records import Progress

log = logging.getLogger(__name__)

KEEP_LAST = 2  #: checkpoints kept by the rotation: the newest and one spare
INTEGRITY_FILE = "integrity.json"
INTEGRITY_FORMAT = "torchrl_select.integrity"
DATA_SUFFIXES = (".json", ".memmap")  #: the only files a checkpoint of this package holds
#: Adapters whose payloads this package reads; any other component is refused before loading.
KNOWN_ADAPTERS = ("torchrl.json", "torchrl.state_dict", "torchrl_select.replay_buffer")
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


class ResumeError(ConfigError):
    """A run that cannot be resumed as asked; the message (one line) says why and what to do."""


def checkpoint_dir(run_dir: str | Path) -> Path:
    """``<run_dir>/checkpoints``, the rotation directory of a run."""
    return Path(run_dir) / rundir.CHECKPOINTS


def _first_line(err: Exception) -> str:
    return str(err).splitlines()[0] if str(err) else type(err).__name__


def _unreadable(
    path: Path,
    err: Exception,
    fix: str = "restore it from a copy of the run, or start the run afresh in another directory",
) -> ResumeError:
    return ResumeError(
        f"Config key 'resume': {str(path)!r} is unreadable ({_first_line(err)}); {fix}."
    )


@dataclass(frozen=True)
class ResumePoint:
    """Where a resume continues, found and verified once (:func:`find_resume`): the run
    directory, its newest checkpoint, the frame it was taken at, and the run's id (``None``
    for runs from before ids)."""

    run_dir: Path
    checkpoint: Path
    frame: int
    run_id: str | None = None

    def component(self, name: str) -> Any:
        """One component of the checkpoint, read as data before its object exists (the config,
        the logger's state); ``None`` if it has none."""
        try:
            record = Checkpoint.manifest(self.checkpoint)["components"].get(name)
            if record is None:
                return None
            if record["adapter"] == JSONCheckpointAdapter.adapter_id:  # TorchRL reads it as data
                return Checkpoint.read_component(self.checkpoint, name)
            return read_state(self.checkpoint / record["path"])
        except (CheckpointError, KeyError, OSError, ValueError) as err:
            raise _unreadable(self.checkpoint, err) from None


def run_record(run_dir: str | Path) -> dict[str, Any]:
    """The run's ``run.json`` as data (``{}`` if none): its ``id`` and ``choices``."""
    try:
        return rundir.read_record(run_dir) or {}
    except ValueError as err:
        raise _unreadable(Path(run_dir) / rundir.RUN_RECORD, err) from None


def find_resume(run_dir: str | Path, *, required: bool = True) -> ResumePoint | None:
    """The :class:`ResumePoint` of ``run_dir``: its newest checkpoint, verified (:func:`verify`)
    and shown to be the run's own; without a checkpoint, ``None`` unless ``required``."""
    run_dir, directory = Path(run_dir), checkpoint_dir(run_dir)
    path = CheckpointRotation(directory, keep_last=KEEP_LAST).latest()
    if path is None:
        if not required:
            return None
        found = sorted(p.name for p in directory.glob("*")) if directory.is_dir() else []
        raise ResumeError(
            f"Config key 'resume': no complete checkpoint in {str(directory)!r} "
            f"(found {found or 'nothing'}); a run writes one every 'checkpoint_every' "
            "frames and on SIGTERM/Ctrl-C."
        )
    sealed, run_id = verify(path), run_record(run_dir).get("id")
    if sealed != run_id:
        raise ResumeError(
            f"Config key 'resume': checkpoint {str(path)!r} belongs to run {sealed or '<no id>'}, "
            f"not to run {run_id or '<no id>'} of {str(run_dir)!r} (run.json): it was copied "
            "from another run. Nothing was loaded; move it out of the run's checkpoints/, "
            "or resume the run it came from."
        )
    return ResumePoint(run_dir, path, int(Checkpoint.manifest(path)["metadata"]["step"]), run_id)


def latest_checkpoint(run_dir: str | Path) -> Path:
    """The newest checkpoint of ``run_dir``, verified (:func:`find_resume`)."""
    return find_resume(run_dir).checkpoint


def finished_progress(run_dir: str | Path) -> Progress | None:
    """The frames and updates ``finished.json`` says the run completed (``None``: it has none)."""
    path = Path(run_dir) / rundir.FINISHED
    if not path.is_file():
        return None
    try:
        record = json.loads(path.read_text())
        return Progress(frames=int(record["frames"]), updates=int(record["updates"]))
    except (OSError, ValueError, KeyError, TypeError) as err:
        fix = "it is written last, so the run's end was cut off: delete it and resume the run again"
        raise _unreadable(path, err, fix) from None


def _digest(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as file:
        while chunk := file.read(1 << 20):
            digest.update(chunk)
    return digest.hexdigest()


def _files(checkpoint: Path) -> dict[str, Path]:
    """Every file of ``checkpoint`` but its seal, by POSIX path relative to it."""
    return {
        path.relative_to(checkpoint).as_posix(): path
        for path in sorted(checkpoint.rglob("*"))
        if path.is_file() and not path.name.lstrip(".").startswith(INTEGRITY_FILE)
    }


def seal(checkpoint: str | Path, run_id: str | None = None) -> Path:
    """Writes ``integrity.json`` into a checkpoint, atomically: each file's size and SHA-256,
    and the id of the run it belongs to.

    Examples:
        >>> import tempfile
        >>> path = Checkpoint(progress={"frames": 5}).save(f"{tempfile.mkdtemp()}/c")
        >>> record = json.loads(seal(path, "r1").read_text())
        >>> sorted(record["files"]), verify(path)
        (['components/0000-progress/value.json', 'manifest.json'], 'r1')
    """
    checkpoint = Path(checkpoint)
    files = {
        n: {"size": p.stat().st_size, "sha256": _digest(p)} for n, p in _files(checkpoint).items()
    }
    record = {"format": INTEGRITY_FORMAT, "version": 1, "hash": "sha256", "run": run_id}
    text = json.dumps({**record, "files": files}, indent=1, sort_keys=True) + "\n"
    return rundir.write_atomic(checkpoint / INTEGRITY_FILE, text)


def verify(checkpoint: str | Path) -> str | None:
    """The run id ``checkpoint`` was sealed for, once its adapters are ones this package reads
    and each file has the size and SHA-256 its seal lists (no payload is read); else a
    :class:`ResumeError` of one line naming the checkpoint, what failed and what to do."""
    checkpoint = Path(checkpoint)

    def refuse(reason: str) -> ResumeError:
        return ResumeError(
            f"Config key 'resume': checkpoint {str(checkpoint)!r} {reason} Nothing was loaded; "
            "restore it from a copy of the run, or delete it to resume from the one before."
        )

    for name, entry in sorted(Checkpoint.manifest(checkpoint)["components"].items()):
        if entry["adapter"] not in KNOWN_ADAPTERS:  # older code pickled the buffer (dump_load)
            raise refuse(
                f"stores its {name!r} component with the adapter {entry['adapter']!r}, which "
                f"resume does not read (only {list(KNOWN_ADAPTERS)}); finish the run with "
                "the code that wrote it (attempts.jsonl names its commit)."
            )
    try:
        record = json.loads((checkpoint / INTEGRITY_FILE).read_text(encoding="utf-8"))
        recorded = {name: (e["size"], e["sha256"]) for name, e in record["files"].items()}
        if record["format"] != INTEGRITY_FORMAT:
            raise ValueError(f"format {record['format']!r}")
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as err:
        raise refuse(f"has no readable integrity record ({INTEGRITY_FILE}: {err!r}).") from None
    files = _files(checkpoint)
    for name in sorted(files.keys() ^ recorded.keys()):
        raise refuse(f"{'holds' if name in files else 'lacks'} {name!r}, against its record.")
    for name, file in files.items():
        size, (expected, digest) = file.stat().st_size, recorded[name]
        if size != expected or _digest(file) != digest:  # a truncated, zero-filled or torn file
            raise refuse(f"is damaged: {name!r} ({size} bytes) differs from its record.")
    return record.get("run")


class RunLock:
    """One writer per run directory: an OS lock (``fcntl.flock``) on the directory, which the
    kernel releases when the process ends (``kill -9`` included). Entering raises
    :class:`ResumeError` naming the holder's PID when another process holds it."""

    def __init__(self, run_dir: str | Path) -> None:
        self.run_dir = Path(run_dir)

    def __enter__(self) -> RunLock:
        try:
            self._fd = os.open(self.run_dir, os.O_RDONLY)
        except FileNotFoundError:
            raise ResumeError(
                f"Config key 'resume': run directory {str(self.run_dir)!r} does not exist."
            ) from None
        try:
            fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(self._fd)
            raise ResumeError(
                f"Run directory {str(self.run_dir)!r} is in use by process "
                f"{_holder(self.run_dir)}: one process writes a run at a time; wait for it to "
                "end, or stop it."
            ) from None
        return self

    def __exit__(self, *exc: object) -> None:
        os.close(self._fd)  # closing the last descriptor releases the lock


def _holder(path: Path) -> str:
    """The PID holding a ``flock`` on ``path``, from ``/proc/locks`` (Linux), or ``?``."""
    stat = os.stat(path)
    inode = f"{os.major(stat.st_dev):02x}:{os.minor(stat.st_dev):02x}:{stat.st_ino}"
    try:
        lines = Path("/proc/locks").read_text().splitlines()
    except OSError:
        return "?"
    for fields in (line.split() for line in lines):
        if "FLOCK" in fields and "->" not in fields and inode in fields:
            return fields[fields.index(inode) - 1]
    return "?"


_HYDRA_KEY = re.compile(r"(^|[./@])_")  # Hydra's _target_, _args_, _partial_, ... at any depth


def _plain(value: Any) -> bool:
    """Whether an override's value is data: no interpolation, no resolver, no Hydra key."""
    if isinstance(value, str):
        return "${" not in value
    if isinstance(value, list):
        return all(_plain(v) for v in value)
    if isinstance(value, dict):
        return all(not str(k).startswith("_") and _plain(v) for k, v in value.items())
    return value is None or isinstance(value, bool | int | float)


def _rebuilt_overrides(
    config_name: Any, recorded: Any, typed: list[str], source: Path
) -> list[str]:
    """The recorded overrides, each checked to be data, with the ``typed`` ones (trusted: the
    user typed them) on top, replacing the recorded one of their key. A recorded group choice
    must name an option file of this install's ``conf/``, and a ``key=value`` must not set a
    ``_``-key (``_target_``) nor hold an interpolation."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    def refuse(what: str) -> ResumeError:
        return ResumeError(
            f"Config key 'resume': {str(source)!r} records {what}, which a resume does not "
            "apply (a run directory is data, never code); restate it on the command line if "
            "you mean it, or start the run afresh."
        )

    if config_name not in PRIMARY_CONFIGS:
        raise refuse(f"the primary config {config_name!r} (this install has {PRIMARY_CONFIGS})")
    if not isinstance(recorded, list) or not all(isinstance(o, str) for o in recorded):
        raise refuse(f"overrides {recorded!r} that are not a list of strings")
    parser = OverridesParser.create()
    try:
        parsed = parser.parse_overrides(recorded)
    except HydraException as err:
        raise refuse(f"overrides Hydra cannot parse ({_first_line(err)})") from None
    restated = {(o.key_or_group, o.package) for o in parser.parse_overrides(typed)}
    groups = {p.name for p in CONF_DIR.iterdir() if p.is_dir()}
    kept = []
    for line, override in zip(recorded, parsed, strict=True):
        key = override.key_or_group
        if override.is_hydra_override() or key == "resume" or (key, override.package) in restated:
            continue
        value = None if override.is_delete() else override.value()
        if _HYDRA_KEY.search(key) or override.is_sweep_override() or not _plain(value):
            raise refuse(f"the override {line!r}")
        if key in groups and value is not None:
            option = CONF_DIR / key / f"{value}.yaml"
            if not isinstance(value, str) or "/" in value or not option.is_file():
                raise refuse(f"the override {line!r}, not an option of this install's conf/")
        kept.append(line)
    return [*kept, *typed]


def _compose(config_name: str, overrides: list[str]) -> DictConfig:
    """``conf/<config_name>.yaml`` of this install with ``overrides`` (Hydra's composition)."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    if GlobalHydra.instance().is_initialized():  # inside the Hydra app: its config path
        return compose(config_name, overrides)
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(config_name, overrides)


def resume_config(
    cfg: DictConfig,
    point: ResumePoint,
    overrides: Sequence[str] | None = None,
    config_name: str = "config",
) -> DictConfig:
    """The config a resume runs (``resume`` set to the run directory), checked to be the run's:
    with the command line's ``overrides`` (of ``config_name``), composed from this install's
    ``conf/`` and the run's recorded choices, each checked to be data, with those on top; without
    (a config built in code), ``cfg``. It is compared value by value with the checkpoint's config,
    never resolved: a difference outside :data:`RESUME_MAY_CHANGE` is a :class:`ResumeError`."""
    if overrides is None:
        request = cfg.copy()
    else:
        typed = [o for o in overrides if not o.lstrip("+~").startswith(("resume=", "hydra"))]
        choices = run_record(point.run_dir).get("choices")
        if choices is not None:
            config_name = choices.get("config_name")
            typed = _rebuilt_overrides(config_name, choices.get("overrides"), typed, point.run_dir)
        request = _compose(config_name, typed)
    request.resume = str(point.run_dir)
    saved = point.component("config")
    if not isinstance(saved, dict):
        raise _unreadable(point.checkpoint, ValueError("its config is not a dict"))
    a, b = _flat(saved), _flat(OmegaConf.to_container(request, resolve=False))
    diffs = [
        f"{key}: {a.get(key, '<absent>')!r} in the checkpoint, {b.get(key, '<absent>')!r} asked"
        for key in sorted(set(a) | set(b))
        if key not in RESUME_MAY_CHANGE and a.get(key) != b.get(key)
    ]
    if diffs:
        raise ResumeError(
            f"Config key 'resume': the checkpoint {str(point.checkpoint)!r} was written by a "
            f"different config ({'; '.join(diffs)}). Resume with 'resume=<run dir>' alone or "
            f"with the run's own overrides; only {list(RESUME_MAY_CHANGE)} may change."
        )
    return request


def _flat(node: Any, prefix: str = "") -> dict[str, Any]:
    if not isinstance(node, dict):
        return {prefix[:-1]: node}
    return {k: v for key, value in node.items() for k, v in _flat(value, f"{prefix}{key}.").items()}


def read_state(path: Path, map_location: Any = None) -> Any:
    """The state dict TorchRL's state-dict adapter stored below ``path`` (``state/`` memmaps
    and ``state.json``), read as data: tensors with ``allow_pickle=False``."""
    tensors = TensorDict.load_memmap(path / "state", allow_pickle=False)
    schema = json.loads((path / "state.json").read_text(encoding="utf-8"))
    return _decode_state_dict_value(schema, tensors, map_location)


class SafeStateDictAdapter(StateDictCheckpointAdapter):
    """TorchRL's state-dict adapter (its files, id and version), loading with :func:`read_state`:
    a ``state.pt`` (``torch.save``) or any other payload is never read."""

    def load(self, component: Any, path: Path, *, map_location: Any, **kwargs: Any) -> None:
        component.load_state_dict(read_state(path, map_location))


class ReplayBufferAdapter(SafeStateDictAdapter):
    """A replay buffer as data: ``ReplayBuffer.state_dict()`` (storage, sampler, writer,
    generator, counters and prefetched batches) with only the storage's filled rows, so a
    checkpoint grows with the data, not with the capacity. Restoring allocates an empty lazy
    storage from the first saved row (a memmap storage in its own ``scratch_dir``)."""

    adapter_id = "torchrl_select.replay_buffer"
    format_version = 1

    def save(self, component: Any, path: Path, *, args: tuple, kwargs: Mapping) -> Any:
        state = component.state_dict()
        state["_storage"] = _filled_rows(component.storage, state["_storage"])
        prefetch = state.get("_prefetch_state")
        if prefetch is not None:
            prefetch["queue"] = [
                {"batch": batch.state_dict(), "info": info} for batch, info in prefetch["queue"]
            ]
        return super().save(SimpleNamespace(state_dict=lambda: state), path, args=(), kwargs={})

    def load(self, component: Any, path: Path, *, map_location: Any, **kwargs: Any) -> None:
        state = read_state(path, map_location)
        prefetch = state.get("_prefetch_state")
        if prefetch is not None:
            prefetch["queue"] = tuple(
                (TensorDict().load_state_dict(item["batch"], strict=False), item["info"])
                for item in prefetch["queue"]
            )
        state["_storage"] = _fill_storage(component.storage, state["_storage"])
        component.load_state_dict(state)


def _filled_rows(storage: Any, saved: dict[str, Any]) -> dict[str, Any]:
    """The storage's state with only its filled rows (the rows past ``len(storage)`` of a 1-D
    storage not yet full were never written, and are never sampled)."""
    rows = getattr(storage, "_storage", None)
    if not saved.get("initialized") or not isinstance(rows, TensorDictBase) or storage.ndim != 1:
        return saved
    if len(storage) >= rows.shape[0]:
        return saved
    plain = rows[: len(storage)].apply(lambda t: t.as_subclass(torch.Tensor))  # views, no copy
    return {**saved, "_storage": plain.state_dict()}


def _fill_storage(storage: Any, saved: Mapping[str, Any]) -> Mapping[str, Any]:
    """Allocates an empty lazy storage like the saved one and copies the saved rows in; returns
    the storage state for ``ReplayBuffer.load_state_dict`` (whole, or the storage's own rows)."""
    if not saved["initialized"]:
        return saved
    rows = TensorDict().load_state_dict(saved["_storage"], strict=False)  # views, no copy
    if not storage.initialized:
        storage._init(rows[0])  # what TorchRL's TensorStorageCheckpointer.loads does: private
    if storage.ndim != 1 or rows.shape[0] >= storage._storage.shape[0]:
        return saved
    storage._storage[: rows.shape[0]] = rows
    own = storage._storage.apply(lambda t: t.as_subclass(torch.Tensor))
    return {**saved, "_storage": own.state_dict()}


def data_checkpoint(**components: Any) -> Checkpoint:
    """A :class:`~torchrl.checkpoint.Checkpoint` of ``components`` that holds data only: JSON
    values through TorchRL's JSON adapter, replay buffers through :class:`ReplayBufferAdapter`,
    all else through :class:`SafeStateDictAdapter`; none falls back to TorchRL's pickling one."""
    checkpoint = Checkpoint()
    checkpoint.register_adapter(object, SafeStateDictAdapter())
    checkpoint.register_adapter(ReplayBuffer, ReplayBufferAdapter())  # looked up first
    for name, value in components.items():
        as_json = isinstance(value, dict | list | str | int | float | bool | type(None))
        checkpoint.register(name, value, adapter=JSONCheckpointAdapter() if as_json else None)
    return checkpoint


_INCOMPLETE = (".stage-", ".archive-", ".delete-")  # cut-off saves and prunes (TorchRL's, ours)


class SealedRotation(CheckpointRotation):
    """TorchRL's checkpoint rotation, each checkpoint saved (TorchRL's atomic save) under a
    hidden staging name, sealed (:func:`seal`) there and renamed into place: TorchRL's pruning
    keeps ``keep_last`` sealed ones, and a save cut off (a kill, a full disk) publishes nothing."""

    run_id: str | None = None  #: the run each checkpoint is sealed for

    def save(self, checkpoint: Checkpoint, *, step: int, **kwargs: Any) -> Path:
        """On an ``OSError`` (a full disk) what it staged is removed."""
        self.directory.mkdir(parents=True, exist_ok=True)
        clear_stale(self.directory)
        path = self.directory / f"{self.prefix}-{step:012d}"
        stage = path.with_name(f".{path.name}.stage-sealed")
        try:
            checkpoint.save(stage, **kwargs)
            seal(stage, self.run_id)
            if path.exists():  # the same step again: one whose torn manifest hid it from latest()
                shutil.rmtree(path)
            os.replace(stage, path)
        except OSError:
            clear_stale(self.directory)
            raise
        self.prune()
        return path


def clear_stale(directory: str | Path) -> list[Path]:
    """Removes what cut-off saves and prunes left in a rotation directory; returns the paths."""
    directory = Path(directory)
    stale = [
        path
        for path in (sorted(directory.glob(".*")) if directory.is_dir() else ())
        if path.is_dir() and not path.is_symlink() and any(m in path.name for m in _INCOMPLETE)
    ]
    for path in stale:
        shutil.rmtree(path)
        log.warning("Checkpoints: cleared %s, left by a save that was cut off.", path)
    return stale


class EnvStates:
    """The ``envs`` checkpoint component: the Gymnasium generators of the train and eval envs,
    and where the training env is in its episode (its ``ResetSnapshot``). A checkpoint taken
    where every episode had just ended resumes step for step (the reset is replayed); one taken
    mid-episode starts fresh episodes."""

    def __init__(self, parts: Any) -> None:
        self.parts, self.snapshot, self.saved = parts, reset_snapshot(parts.env), None
        if self.snapshot is None:
            raise ValueError(
                "Checkpoints need the training env's ResetSnapshot: build it with "
                "make_env(..., resumable=True)."
            )

    def state_dict(self) -> dict[str, Any]:
        return {  # one entry per env (collector.num_envs, logger.eval_episodes)
            "train": [g.bit_generator.state for g in gym_generators(self.parts.env)],
            "train_before_reset": list(self.snapshot.before_reset),
            "train_steps_since_reset": list(self.snapshot.steps_since_reset),
            "eval": [g.bit_generator.state for g in gym_generators(self.parts.eval_env)],
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.saved = state  # applied by :meth:`apply`, after every other component

    def apply(self) -> bool:
        """Restores the generators and resets the collector; ``True`` if the resume is exact."""
        state, before = self.saved, self.saved["train_before_reset"]
        exact = not any(state["train_steps_since_reset"]) and None not in before
        train = before if exact else state["train"]
        for env, states in ((self.parts.eval_env, state["eval"]), (self.parts.env, train)):
            for generator, saved in zip(gym_generators(env), states, strict=True):
                generator.bit_generator.state = saved
        self.parts.collector.reset()  # replays the resets (exact) or starts fresh episodes
        return exact


def truncate_metrics(run_dir: str | Path, frame: int) -> int:
    """Drops the rows logged after ``frame`` from ``metrics/scalars/**/*.csv`` and
    ``batch_rewards.csv`` (TorchRL's CSV logger appends: a resumed run would log them twice),
    and a last row cut off mid-write (no newline), which the next row would be glued to;
    returns how many went."""
    run_dir, dropped = Path(run_dir), 0
    files = [(p, False) for p in sorted((run_dir / rundir.SCALARS).rglob("*.csv"))]
    for path, has_header in [*files, (run_dir / rundir.BATCH_REWARDS, True)]:
        if not path.is_file():
            continue
        lines = path.read_bytes().decode().splitlines(keepends=True)  # the bytes as written
        head, body = (lines[:1], lines[1:]) if has_header else ([], lines)
        keep = [ln for ln in body if ln.endswith("\n") and ln.strip() and _step(ln) <= frame]
        if len(keep) < len(body):
            dropped += len(body) - len(keep)
            rundir.write_atomic(path, "".join(head + keep))
    return dropped


def _step(line: str) -> int:
    return int(float(line.split(",", 1)[0]))


class RunCheckpoints:
    """What a run saves (its ``parts``, ``logger`` and config) every ``checkpoint_every``
    frames to ``<run_dir>/checkpoints``, sealed with ``run_id``, and how a resume from
    ``point`` (``None``: a fresh run) puts it back. Constructing it changes nothing in ``parts``."""

    def __init__(
        self,
        cfg: DictConfig,
        parts: Any,
        logger: Any,
        run_dir: str | Path,
        point: ResumePoint | None = None,
        run_id: str | None = None,
    ) -> None:
        self.run_dir, self.point = Path(run_dir), point
        self.envs, self.progress = EnvStates(parts), Progress()  # the loop's, copied at a save
        components: dict[str, Any] = {
            "config": {**OmegaConf.to_container(cfg, resolve=False), "resume": None},
            **{  # every module and optimizer of the learner
                f"learner.{name}": value
                for name, value in vars(parts.learner).items()
                if isinstance(value, nn.Module | Optimizer)
            },
            "learner": parts.learner,  # its schedule (update count)
            "noise": parts.noise,
            "collector": parts.collector,
            "replay_buffer": parts.replay_buffer,
            "rng": GlobalRNGState(),
            "envs": self.envs,
            "progress": self.progress,
            **({} if logger is None else {"logger": logger}),
        }
        every = cfg.checkpoint_every
        self.runner = RunCheckpointer(
            data_checkpoint(**components),  # no component can hold code
            directory=checkpoint_dir(run_dir),
            interval=every if every > 0 else sys.maxsize,
            keep_last=KEEP_LAST,
            optional=("logger",),  # a run with logger.backend=none saves none
            resume_path=point.checkpoint if point is not None else None,  # verified
        )
        self.runner.rotation = SealedRotation(self.runner.rotation.directory, keep_last=KEEP_LAST)
        self.runner.rotation.run_id = run_id

    def restore(self) -> Progress | None:
        """Restores every component from the resume point (``None`` for a fresh run; a
        :class:`ResumeError` if it does not fit this run's parts), drops the metric rows logged
        after it and the run's ``finished.json``."""
        if self.point is None:
            return None
        path, frame = self.point.checkpoint, self.point.frame
        try:
            self.runner.restore()
        except (CheckpointError, KeyError, RuntimeError, OSError, ValueError) as err:
            raise ResumeError(
                f"Config key 'resume': checkpoint {str(path)!r} cannot be restored (corrupt, "
                f"or written by other code or config): {_first_line(err)}"
            ) from err
        if not self.envs.apply():
            log.warning(
                "Checkpoint at frame %d was taken mid-episode: the resumed run starts a new "
                "episode there and will not match an uninterrupted run step for step.",
                frame,
            )
        dropped = truncate_metrics(self.run_dir, frame)
        (self.run_dir / rundir.FINISHED).unlink(missing_ok=True)
        log.info("Resumed %s at frame %d (%d metric rows after it dropped).", path, frame, dropped)
        return self.progress

    def save(self, progress: Progress, *, force: bool = False) -> Path | None:
        """Saves when ``checkpoint_every`` frames have passed, or now with ``force`` (unless this
        frame is saved already). A save that fills the disk (``ENOSPC``) is logged as an error
        and skipped: training goes on, the next batch tries again, the previous checkpoints stay."""
        self.progress.load_state_dict(progress.state_dict())
        try:
            return self.runner.save(progress.frames, force=force)
        except OSError as err:
            if err.errno != errno.ENOSPC:
                raise
            log.error(
                "Checkpoint at frame %d not written: no space left in %r; the previous "
                "checkpoints are kept, and the next batch tries again.",
                progress.frames,
                str(self.runner.rotation.directory),
            )
            return None
