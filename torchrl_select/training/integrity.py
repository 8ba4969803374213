"""Integrity records of checkpoints: every file's size and SHA-256, checked before a restore.

TorchRL's :meth:`Checkpoint.save <torchrl.checkpoint.Checkpoint.save>` writes a manifest and
renames the staged directory into place, with no hook between the two, and records no
content hash. So once a checkpoint is published, :func:`seal` writes ``integrity.json`` into
it: each file's path, size and SHA-256. A checkpoint without that record is *unverified* (its
save was cut off between publishing and sealing, or older code wrote it). :func:`verify`
recomputes the record before anything is loaded: a truncated, zero-filled, added or missing
file fails it, naming the file. SHA-256 is the fast choice here (the CPU hashes it in hardware,
faster than BLAKE2); see ``benchmarks/bench_checkpoint_hash.py`` for its cost.

:class:`SealedRotation` is TorchRL's :class:`~torchrl.checkpoint.CheckpointRotation` with the
seal written before pruning, and pruning that always keeps the newest verified checkpoint.
:func:`set_aside` moves a checkpoint that failed out of the rotation (never deleting it).

The record guards against damage (a full disk, a torn copy, a flipped sector), not against
someone who rewrites the record as well: what keeps a crafted checkpoint from running code is
that nothing in it is read as code (:mod:`torchrl_select.training.safe_state`).
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
from collections.abc import Collection, Mapping
from pathlib import Path
from typing import Any

from torchrl.checkpoint import Checkpoint, CheckpointError, CheckpointOptions, CheckpointRotation

from torchrl_select.training.diskspace import (
    CheckpointSpaceError,
    check_space,
    clear_stale,
    estimated_bytes,
)
from torchrl_select.training.safe_state import DATA_SUFFIXES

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
