"""Checkpoint adapters that restore data, never code: tensors from memmaps, everything else JSON.

TorchRL's defaults restore a replay buffer with ``ReplayBuffer.loads``, which unpickles the
buffer's ``prefetch.pkl`` and reads its storage with ``TensorDict.load_memmap(...,
allow_pickle=True)``; its state-dict adapter reads tensors with ``allow_pickle`` unset, which
also unpickles. A run directory is something users copy between machines, so every component
of a run's checkpoint goes through the two adapters below instead, registered on the
:class:`~torchrl.checkpoint.Checkpoint` by :func:`data_checkpoint`:

* :class:`SafeStateDictAdapter` — TorchRL's own state-dict payload (tensors in a memmap
  directory, the rest in ``state.json``), written by TorchRL's code, read back with
  ``allow_pickle=False``;
* :class:`ReplayBufferAdapter` — the buffer's ``state_dict()`` (storage, sampler, writer,
  generator and any prefetched batches) in that same payload, restored through
  ``load_state_dict``: no pickle is written, none is read.

Either adapter refuses a component directory holding anything but ``.json`` and ``.memmap``
files (a planted ``prefetch.pkl`` or ``state.pt``, a symbolic link).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.checkpoint import (
    Checkpoint,
    CheckpointError,
    JSONCheckpointAdapter,
    StateDictCheckpointAdapter,
)

# TorchRL's codec between a state dict and (tensors, JSON schema); private, but it is the very
# code TorchRL's StateDictCheckpointAdapter uses, so the files stay TorchRL's format.
from torchrl.checkpoint._checkpoint import _decode_state_dict_value
from torchrl.data.replay_buffers import ReplayBuffer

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
