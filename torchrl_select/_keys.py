"""Small helpers shared by the samplers: key normalisation and reading one stored column."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import NestedKey, is_tensor_collection
from torchrl.data.replay_buffers.storages import Storage, TensorStorage


def normalize_key(key: NestedKey | Sequence[str]) -> NestedKey:
    """Returns ``key`` as a TensorDict key: a string, or a tuple of strings.

    Hydra hands list-valued YAML entries over as an OmegaConf ``ListConfig``; TensorDict only
    accepts strings and tuples, so any sequence of strings becomes a tuple.

    Examples:
        >>> normalize_key("reward")
        'reward'
        >>> normalize_key(["next", "reward"])
        ('next', 'reward')
        >>> normalize_key(("next",))
        'next'
    """
    if isinstance(key, str):
        return key
    if isinstance(key, Sequence) or hasattr(key, "__iter__"):
        parts = tuple(key)
        if parts and all(isinstance(part, str) for part in parts):
            return parts[0] if len(parts) == 1 else parts
    raise TypeError(
        f"A key must be a string or a non-empty sequence of strings (e.g. ('next', 'reward')), "
        f"got {key!r} of type {type(key).__name__}."
    )


def read_key(data: object, key: NestedKey, owner: str) -> torch.Tensor:
    """``data.get(key)`` for TensorDict ``data``; otherwise an error saying what is wrong."""
    if not is_tensor_collection(data):
        raise TypeError(
            f"{owner} selects on the key {key!r} and needs TensorDict data; this storage holds "
            f"{type(data).__name__}. Store TensorDicts (e.g. through TensorDictReplayBuffer)."
        )
    value = data.get(key, None)
    if value is None:
        present = ", ".join(sorted(map(str, data.keys(True, True))))
        raise KeyError(
            f"{owner} reads the key {key!r}, which the stored data does not have. Keys present: "
            f"{present}. Pass the key under which the data keeps it (e.g. "
            f"reward_key=('next', 'reward') for data collected by TorchRL, or 'reward')."
        )
    return value


def stored_column(storage: Storage, key: NestedKey, owner: str) -> torch.Tensor | None:
    """Returns the whole stored column ``key`` of a tensor storage, without gathering any rows.

    The column has the storage's full (pre-allocated) shape; only its filled part may be indexed.
    Returns ``None`` for storages that do not keep their data as one TensorDict (e.g.
    :class:`~torchrl.data.ListStorage`): callers then fall back to :func:`gather_column`.
    """
    if not isinstance(storage, TensorStorage):
        return None
    return read_key(getattr(storage, "_storage", None), key, owner)


def gather_column(
    storage: Storage, index: torch.Tensor, key: NestedKey, owner: str
) -> torch.Tensor:
    """Reads ``key`` of the rows ``index`` through the storage's generic ``get`` (slow path)."""
    rows = storage.get(index)
    if isinstance(rows, list):
        return torch.stack([read_key(row, key, owner) for row in rows])
    return read_key(rows, key, owner)
