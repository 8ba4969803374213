"""Data path builders: TorchRL's synchronous ``Collector`` and ``TensorDictReplayBuffer``."""

from __future__ import annotations

import torch
from omegaconf import DictConfig
from tensordict.nn import TensorDictModuleBase
from torchrl.collectors import Collector
from torchrl.data import (
    LazyMemmapStorage,
    LazyTensorStorage,
    TensorDictReplayBuffer,
)
from torchrl.data.replay_buffers import Sampler
from torchrl.envs import EnvBase


def make_collector(
    env: EnvBase,
    policy: TensorDictModuleBase,
    collector_cfg: DictConfig,
    *,
    device: torch.device,
) -> Collector:
    """Synchronous collector; the first ``init_random_frames`` frames use random actions.

    Args:
        env: the training environment.
        policy: the exploration policy (actor followed by the noise module).
        collector_cfg: the ``collector`` config node.
        device: device of the policy and of the collected batches.

    Returns:
        The collector; iterating it yields ``frames_per_batch`` frames per batch.

    The collector tracks no trajectory ids (``("collector", "traj_ids")``): the loop stores only
    the keys the loss and the sampler read, so the ids were never kept, and tracking them cost
    about 10 % of the collection time (benchmarks/bench_collection.py). A checkpoint saved
    with them (``traj_pool``) still loads: the collector reads that entry only when it tracks.
    """
    return Collector(
        env,
        policy,
        frames_per_batch=collector_cfg.frames_per_batch,
        total_frames=collector_cfg.total_frames,
        init_random_frames=collector_cfg.init_random_frames,
        device=device,
        track_traj_ids=False,
    )


def make_storage(rb_cfg: DictConfig) -> LazyTensorStorage:
    """Storage named by ``replay_buffer.storage``: ``lazy_tensor`` (RAM) or ``lazy_memmap``.

    Args:
        rb_cfg: the ``replay_buffer`` config node.

    Returns:
        The storage with capacity ``replay_buffer.size``.
    """
    if rb_cfg.storage == "lazy_memmap":
        return LazyMemmapStorage(rb_cfg.size, scratch_dir=rb_cfg.scratch_dir)
    return LazyTensorStorage(rb_cfg.size)


def make_replay_buffer(
    rb_cfg: DictConfig, sampler: Sampler, batch_size: int, seed: int
) -> TensorDictReplayBuffer:
    """Replay buffer over :func:`make_storage` with the configured sampler.

    Args:
        rb_cfg: the ``replay_buffer`` config node (``size``, ``storage``, ``prefetch``).
        sampler: the sampler instantiated from the ``sampler`` config group.
        batch_size: rows per sampled batch (``optim.batch_size``).
        seed: seed of the buffer's own random generator.

    Returns:
        The replay buffer.
    """
    return TensorDictReplayBuffer(
        storage=make_storage(rb_cfg),
        sampler=sampler,
        batch_size=batch_size,
        prefetch=rb_cfg.prefetch or None,
        generator=torch.Generator().manual_seed(seed),
    )
