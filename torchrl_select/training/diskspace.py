"""Disk space for checkpoints: refuse a save that cannot fit, and clear what a cut save left.

A memmap write that runs out of disk does not raise: the process dies of SIGBUS, and the hidden
staging directory of the half-written checkpoint stays behind, keeping the disk full. So before
a save, :func:`check_space` compares the free space with an estimate of what the save writes
(:func:`estimated_bytes`) and raises :class:`CheckpointSpaceError` (an ``ENOSPC`` ``OSError``)
instead; the previous checkpoints are untouched. Another process can still fill the disk
during the write itself: that race is not covered. :func:`clear_stale` removes TorchRL's
staging directories (``.checkpoint-*.stage-*``, ``.checkpoint-*.archive-*``) left by a save that
was cut off, and puts a ``.backup-*`` of a replaced checkpoint back if its replacement is
missing (otherwise removes it): nothing complete is ever deleted.
"""

from __future__ import annotations

import errno
import logging
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch
from torch import nn
from torch.optim import Optimizer
from torchrl.data.replay_buffers import ReplayBuffer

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
