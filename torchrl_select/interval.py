"""Interval selection: top-k batches and plain uniform batches take turns."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch
from tensordict import NestedKey
from torchrl.data.replay_buffers.samplers import Sampler
from torchrl.data.replay_buffers.storages import Storage

from torchrl_select.topk import (
    EMPTY_STORAGE_ERROR,
    Index,
    TopKRewardSampler,
    check_batch_size,
    check_positive_int,
    draw_uniform,
)

STATE_FILE = "interval_sampler.json"


class IntervalSampler(Sampler):
    """Alternates top-|reward| batches with uniform batches (the report's interval data selection).

    The pattern is ``selected_batches`` batches drawn as :class:`TopKRewardSampler` does, then
    ``uniform_batches`` batches drawn as :class:`~torchrl.data.RandomSampler` does, repeating
    (report §2.2, Fig. 4). The defaults make them take turns one by one.

    The selected batches come from a :class:`TopKRewardSampler` it holds (:attr:`selector`);
    the sampler is composed, not derived, so it is not itself a ``TopKRewardSampler``.

    The position in the pattern is sampler state: it is saved by ``rb.state_dict()`` and
    ``rb.dumps()`` together with the pattern, restored by ``rb.load_state_dict()`` and
    ``rb.loads()`` (so a resumed run continues the exact pattern; a state saved with another
    pattern is refused), and reset by ``rb.empty()``.

    With ``prefetch > 0`` the buffer samples ahead in worker threads. The pattern still counts
    the batches the sampler *produces*, so over any stretch of produced batches the share of
    selected ones is exact; but threads may hand batches out in another order than they were
    produced, so some positions of the handed-out stream break the pattern (in the tests, 1 %
    of 400 batches at ``prefetch=2`` and 7 % at ``prefetch=4``), and two identically seeded
    buffers need not hand out the same indices (which thread draws from the generator first is
    up to the scheduler). For a reproducible stream, use ``prefetch=0``.

    Args:
        T (int, optional): candidates drawn per kept transition in a selected batch.
            Defaults to ``2``.

    Keyword Args:
        reward_key (NestedKey, optional): where the reward is stored. Defaults to
            ``("next", "reward")``.
        selected_batches (int, optional): top-k batches per period. Defaults to ``1``.
        uniform_batches (int, optional): uniform batches per period. Defaults to ``1``.
        check_finite (bool, optional): raise on NaN or infinite rewards among the candidates of
            a selected batch. Defaults to ``True``.
        return_info (bool, optional): add ``"selected"`` (whether the batch is a top-k one) and
            ``"selection_threshold"`` (NaN for uniform batches) to the info, and hence to each
            batch of a TensorDictReplayBuffer. Defaults to ``False``.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
        >>> from torchrl_select import IntervalSampler
        >>> rb = TensorDictReplayBuffer(
        ...     storage=LazyTensorStorage(1000),
        ...     sampler=IntervalSampler(T=2, selected_batches=2, uniform_batches=1,
        ...                             return_info=True),
        ...     batch_size=64,
        ... )
        >>> data = TensorDict(
        ...     next=TensorDict(reward=torch.randn(1000, 1), batch_size=[1000]), batch_size=[1000]
        ... )
        >>> _ = rb.extend(data)
        >>> [bool(rb.sample()["selected"][0]) for _ in range(6)]
        [True, True, False, True, True, False]
    """

    def __init__(
        self,
        T: int = 2,
        *,
        reward_key: NestedKey | Sequence[str] = ("next", "reward"),
        selected_batches: int = 1,
        uniform_batches: int = 1,
        check_finite: bool = True,
        return_info: bool = False,
    ) -> None:
        self.selector = TopKRewardSampler(
            T, reward_key=reward_key, check_finite=check_finite, return_info=return_info
        )
        self.selected_batches = check_positive_int(selected_batches, "selected_batches")
        self.uniform_batches = check_positive_int(uniform_batches, "uniform_batches")
        self.batches_drawn = 0

    requires_shared_state = True

    @property
    def T(self) -> int:
        return self.selector.T

    @property
    def selection_key(self) -> NestedKey:
        """The stored entry this sampler reads: a training loop must keep it in the buffer."""
        return self.selector.key

    reward_key = selection_key

    @property
    def check_finite(self) -> bool:
        return self.selector.check_finite

    @property
    def return_info(self) -> bool:
        return self.selector.return_info

    @property
    def period(self) -> int:
        """Batches in one turn of the pattern: ``selected_batches + uniform_batches``."""
        return self.selected_batches + self.uniform_batches

    @property
    def next_is_selected(self) -> bool:
        """Whether the next batch drawn is a top-k batch."""
        return self.batches_drawn % self.period < self.selected_batches

    def sample(self, storage: Storage, batch_size: int) -> tuple[Index, dict]:
        check_batch_size(batch_size, type(self).__name__)
        filled = len(storage)
        if filled == 0:
            raise RuntimeError(EMPTY_STORAGE_ERROR)
        selected = self.next_is_selected
        if selected:
            index, info = self.selector._select(storage, batch_size, filled)
        else:
            index, info = draw_uniform(storage, batch_size, filled), {}
        self.batches_drawn += 1
        if self.return_info:
            info["selected"] = torch.tensor(selected)
            info.setdefault("selection_threshold", torch.tensor(float("nan")))
        return index, info

    def _empty(self) -> None:
        self.batches_drawn = 0

    def state_dict(self) -> dict[str, Any]:
        return {
            "batches_drawn": self.batches_drawn,
            "selected_batches": self.selected_batches,
            "uniform_batches": self.uniform_batches,
        }

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        # A state without the pattern keys was written before they were saved: position only.
        saved = {k: state_dict.get(k, getattr(self, k)) for k in ("selected_batches",
                                                                   "uniform_batches")}  # fmt: skip
        ours = {"selected_batches": self.selected_batches, "uniform_batches": self.uniform_batches}
        if saved != ours:
            raise ValueError(
                f"IntervalSampler state was saved with pattern {saved}, but this sampler has "
                f"{ours}: its position ({state_dict.get('batches_drawn')} batches drawn) would "
                "mean another phase here. Build the sampler with the saved pattern."
            )
        drawn = state_dict.get("batches_drawn")
        if isinstance(drawn, bool) or not isinstance(drawn, int) or drawn < 0:
            raise ValueError(
                f"IntervalSampler state: 'batches_drawn' must be an int >= 0 (batches drawn so "
                f"far), got {drawn!r}."
            )
        self.batches_drawn = drawn

    def dumps(self, path) -> None:
        path = Path(path)
        path.mkdir(parents=True, exist_ok=True)
        (path / STATE_FILE).write_text(json.dumps(self.state_dict()))

    def loads(self, path) -> None:
        self.load_state_dict(json.loads((Path(path) / STATE_FILE).read_text()))

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(T={self.T}, reward_key={self.reward_key!r}, "
            f"selected_batches={self.selected_batches}, uniform_batches={self.uniform_batches}, "
            f"check_finite={self.check_finite}, return_info={self.return_info}, "
            f"batches_drawn={self.batches_drawn})"
        )
