"""Top-k selection: draw ``T`` batches' worth uniformly, keep the transitions scoring highest."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import torch
from tensordict import NestedKey
from torchrl.data.replay_buffers.samplers import Sampler
from torchrl.data.replay_buffers.storages import Storage

from torchrl_select._keys import gather_column, normalize_key, stored_column

# The message TorchRL's own samplers raise on an empty storage, so that callers see one error.
EMPTY_STORAGE_ERROR = "Cannot sample from an empty storage."
#: At most this many candidates (``T * batch_size``) per batch: 2**24 int64 indices and their
#: scores take about 200 MB; far beyond that the allocator fails without a message.
MAX_CANDIDATES = 2**24

Index = torch.Tensor | tuple[torch.Tensor, ...]


def check_positive_int(value: Any, name: str, *, minimum: int = 1) -> int:
    """Returns ``value`` if it is an int (not a bool) ``>= minimum``, else raises a clear error."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise TypeError(
            f"{name} must be an int >= {minimum}, got {value!r} of type {type(value).__name__}."
        )
    if value < minimum:
        raise ValueError(f"{name} must be an int >= {minimum}, got {value}.")
    return value


def check_batch_size(batch_size: int, owner: str) -> None:
    """Raises a one-line error for a batch of fewer than one transition."""
    if batch_size < 1:
        raise ValueError(
            f"{owner} draws batches of at least 1 transition, got batch_size={batch_size}."
        )


def check_candidates(T: int, batch_size: int, owner: str) -> None:
    """Raises a one-line error naming both values if ``T * batch_size`` exceeds the cap."""
    if T * batch_size > MAX_CANDIDATES:
        raise ValueError(
            f"{owner}(T={T}) at batch_size={batch_size} would draw {T * batch_size:,} candidates "
            f"per batch; at most {MAX_CANDIDATES:,} (T * batch_size) are allowed. Lower T or the "
            f"batch size."
        )


def draw_uniform(storage: Storage, count: int, filled: int) -> Index:
    """Draws ``count`` indices uniformly from the ``filled`` part of ``storage``, as RandomSampler.

    For 1-D storages this is the very draw of ``Storage._rand_given_ndim`` (same generator, same
    call), made here because TorchRL wraps that method in ``torch.compiler.disable``, whose
    wrapper costs about 13 µs per call on this CPU: 4 % of a whole ``rb.sample()`` at N=256.
    """
    if storage.ndim == 1:
        device, rng = getattr(storage, "device", None), storage._rng
        if rng is not None and isinstance(device, torch.device) and rng.device != device:
            # a seeded CPU generator beside a CUDA storage (or the reverse): torch draws only on
            # the generator's device, so draw there and move the indices
            return torch.randint(0, filled, (count,), generator=rng, device=rng.device).to(device)
        return torch.randint(0, filled, (count,), generator=rng, device=device)
    return storage._rand_given_ndim(count)


class TopKSampler(Sampler):
    """Draws ``T * batch_size`` transitions uniformly, keeps the ``batch_size`` scoring highest.

    The score of a transition is the value stored under ``key`` (its absolute value by default).
    Candidates are drawn with replacement from the filled part of the storage, with the generator
    the replay buffer hands its sampler, so a seeded buffer samples reproducibly. Only the scored
    column of the candidates is read, never their whole rows; the returned indices have the
    storage's own format (a tuple of tensors for storages with ``ndim > 1``).

    Selection changes the training distribution towards high-scoring transitions and applies no
    importance weights. Because candidates are drawn with replacement, a large ``T`` keeps the same
    few high-scoring transitions over and over (the method report found ``T >= 3`` slower than
    ``T = 2`` for that reason; our pilot did not show it). Ties are broken by :func:`torch.topk`,
    i.e. arbitrarily. With ``absolute=True`` integer scores are ranked as float64: exact up to
    ``2**53`` in magnitude; larger int64 values that round to one float64 tie.

    Scores are read from the storage, so priorities handed to the sampler are ignored, without
    TorchRL's warning: :class:`~torchrl.data.TensorDictReplayBuffer` hands each ``extend``'s
    ``priority_key`` entry (``"td_error"`` by default) to ``update_priority``. A score stored as
    ``"td_error"`` therefore works; to change scores, write them into the storage.

    Args:
        T (int, optional): how many batches' worth of candidates to draw. ``T=1`` draws exactly what
            :class:`~torchrl.data.RandomSampler` draws from the same generator and reads no scores.
            Defaults to ``2``.

    Keyword Args:
        key (NestedKey): the stored entry to score, one scalar per transition (shape ``[..., 1]`` or
            ``[...]``). A list (as Hydra hands it over from YAML) is read as a nested key.
        absolute (bool, optional): rank by ``|value|`` if ``True``, by ``value`` if ``False``.
            Defaults to ``True``.
        check_finite (bool, optional): raise if a candidate's score is NaN or infinite
            (:func:`torch.topk` ranks NaN highest, so it would otherwise be preferred). Switch it
            off only if the stored values are guaranteed finite: on CUDA storages the check costs
            a host synchronisation per batch. Defaults to ``True``.
        return_info (bool, optional): add ``"selection_threshold"`` (the lowest kept score) to the
            sample's info. :class:`~torchrl.data.TensorDictReplayBuffer` writes every info entry
            into the batch, which costs time on every call, hence opt-in. Defaults to ``False``.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
        >>> from torchrl_select import TopKSampler
        >>> rb = TensorDictReplayBuffer(
        ...     storage=LazyTensorStorage(100),
        ...     sampler=TopKSampler(T=3, key="score"),
        ...     batch_size=8,
        ... )
        >>> _ = rb.extend(TensorDict(score=torch.linspace(-1, 1, 100), batch_size=[100]))
        >>> batch = rb.sample()
        >>> bool(batch["score"].abs().mean() > 0.5)
        True
    """

    requires_shared_state = False
    #: (column, its flat view) of the last column read; see :meth:`_flat_column`.
    _flat_cache: tuple[torch.Tensor, torch.Tensor] | None = None
    period = 1  #: batches in one cycle of the sampler's pattern (a training loop records one)

    def __init__(
        self,
        T: int = 2,
        *,
        key: NestedKey | Sequence[str],
        absolute: bool = True,
        check_finite: bool = True,
        return_info: bool = False,
    ) -> None:
        self.T = check_positive_int(T, "T")
        if self.T > MAX_CANDIDATES:
            raise ValueError(
                f"T must be at most {MAX_CANDIDATES:,} (candidates per batch), got {T}."
            )
        self.key = normalize_key(key)
        self.absolute = bool(absolute)
        self.check_finite = bool(check_finite)
        self.return_info = bool(return_info)

    @property
    def selection_key(self) -> NestedKey:
        """The stored entry this sampler reads: a training loop must keep it in the buffer."""
        return self.key

    def sample(self, storage: Storage, batch_size: int) -> tuple[Index, dict]:
        check_batch_size(batch_size, type(self).__name__)
        filled = len(storage)
        if filled == 0:
            raise RuntimeError(EMPTY_STORAGE_ERROR)
        return self._select(storage, batch_size, filled)

    def _select(self, storage: Storage, batch_size: int, filled: int) -> tuple[Index, dict]:
        """:meth:`sample` for a storage known to hold ``filled > 0`` transitions."""
        if self.T == 1:
            return draw_uniform(storage, batch_size, filled), {}
        if batch_size * self.T > MAX_CANDIDATES:
            check_candidates(self.T, batch_size, type(self).__name__)
        candidates = draw_uniform(storage, batch_size * self.T, filled)
        scores = self._candidate_scores(storage, candidates)
        if self.absolute:
            kept_scores, kept = scores.topk(batch_size, sorted=False)
            # topk ranks NaN above +inf above every finite |value|: if any candidate is NaN or
            # infinite, so is the largest kept score. One scalar check instead of an NT-wide one.
            if self.check_finite and not math.isfinite(kept_scores.max()):
                self._raise_non_finite(storage, candidates)
        else:
            if self.check_finite and not torch.isfinite(scores).all():
                self._raise_non_finite(storage, candidates)
            kept_scores, kept = scores.topk(batch_size, sorted=False)
        if isinstance(candidates, tuple):
            index = tuple(dim_index[kept] for dim_index in candidates)
        else:
            index = candidates.index_select(0, kept)
        if self.return_info:
            return index, {"selection_threshold": kept_scores.min()}
        return index, {}

    def _candidate_scores(self, storage: Storage, candidates: Index) -> torch.Tensor:
        """The scores of the candidates (``|value|`` if :attr:`absolute`), in a new tensor.

        Every tensor op here costs more inside ``rb.sample()`` than timed alone (the row gather
        that follows slows down with each one), so the common case (1-D storage, contiguous
        float column) is one ``index_select`` on a flat view of the column, checked and made
        once per column, and ``abs_`` in place on its output.
        """
        column = stored_column(storage, self.key, type(self).__name__)
        flat = self._flat_column(storage, column)
        if flat is None:
            values = self._candidate_values(storage, candidates, column)
            return values.abs() if self.absolute else values
        values = flat.index_select(0, candidates)  # a new tensor: abs_ overwrites no data
        return values.abs_() if self.absolute else values

    def _flat_column(self, storage: Storage, column: torch.Tensor | None) -> torch.Tensor | None:
        """A 1-D view of ``column`` if the scores can be read from it directly, else ``None``.

        The view is kept with the column it was made from and reused while the storage holds
        that very tensor; a new or replaced column is checked again.
        """
        if column is None or storage.ndim != 1:
            return None
        cached = self._flat_cache
        if cached is not None and cached[0] is column:
            return cached[1]
        self._check_trailing(column.shape[1:])
        self._check_dtype(column.dtype)
        if not column.is_contiguous() or (self.absolute and not column.is_floating_point()):
            return None  # advanced indexing, or integers ranked in float64: the general path
        # index_select on the flat view costs half of advanced indexing on [max_size, 1].
        flat = column.view(-1)
        self._flat_cache = (column, flat)
        return flat

    def _candidate_values(
        self, storage: Storage, candidates: Index, column: torch.Tensor | None
    ) -> torch.Tensor:
        """The stored values of the candidates, one per candidate, read from the column only."""
        if column is None:
            values = gather_column(storage, candidates, self.key, type(self).__name__)
            self._check_trailing(values.shape[1:])
            values = values.reshape(-1)
        else:
            self._check_trailing(column.shape[storage.ndim :])
            values = column[candidates].reshape(-1)
        self._check_dtype(values.dtype)
        if self.absolute and not values.is_floating_point():
            # abs() wraps at the integer minimum (int8 -128 stays -128): rank in float64.
            return values.to(torch.float64)
        return values

    def _check_trailing(self, trailing: torch.Size) -> None:
        if trailing not in ((), (1,)):
            raise ValueError(
                f"{type(self).__name__} ranks one scalar per transition: {self.key!r} must have "
                f"shape [..., 1] or [...] per stored transition, got trailing shape "
                f"{tuple(trailing)} (e.g. one reward per agent). Store a scalar score under its "
                f"own key and select on that key instead."
            )

    def _check_dtype(self, dtype: torch.dtype) -> None:
        """Bool and complex values cannot be ranked."""
        if dtype == torch.bool or dtype.is_complex:
            raise TypeError(
                f"{type(self).__name__} ranks real numbers, but {self.key!r} is stored as "
                f"{dtype}. Store it as a float (or integer) tensor."
            )

    def _raise_non_finite(self, storage: Storage, candidates: Index) -> None:
        column = stored_column(storage, self.key, type(self).__name__)
        values = self._candidate_values(storage, candidates, column)
        bad = values[~torch.isfinite(values)]
        kinds = (("nan", bad.isnan()), ("inf", bad == torch.inf), ("-inf", bad == -torch.inf))
        shown = ", ".join(name for name, found in kinds if found.any())  # NaNs are never equal
        raise ValueError(
            f"{type(self).__name__} found {bad.numel()} non-finite value(s) ({shown}) under "
            f"{self.key!r} among {values.numel()} sampled candidates; a NaN would be ranked "
            f"highest. Clean the data before it enters the buffer (or pass check_finite=False "
            f"only if the stored values are guaranteed finite)."
        )

    def _empty(self) -> None:
        pass

    def __getstate__(self) -> dict[str, Any]:
        # The cached view of a stored column belongs to one storage: not part of a pickle.
        state = super().__getstate__()
        state["_flat_cache"] = None
        return state

    def state_dict(self) -> dict[str, Any]:
        return {}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        if state_dict:  # stateless: what is handed in belongs to another sampler
            raise ValueError(
                f"{type(self).__name__} has no state; got a state with keys {sorted(state_dict)}."
            )

    def update_priority(self, index: Index, priority: Any, **kwargs: Any) -> None:
        """Ignored: the scores are read from the storage itself (see the class docstring)."""

    def dumps(self, path) -> None:
        # Stateless, like RandomSampler: nothing to write.
        ...

    def loads(self, path) -> None: ...

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(T={self.T}, key={self.key!r}, absolute={self.absolute}, "
            f"check_finite={self.check_finite}, return_info={self.return_info})"
        )


class TopKRewardSampler(TopKSampler):
    """The report's data selection: of ``T * batch_size`` uniform draws, keep the largest |reward|.

    For batch size ``N`` it draws ``N * T`` transitions uniformly (with replacement) and keeps the
    ``N`` with the largest absolute reward (report §2.2, Fig. 3). It is :class:`TopKSampler` with
    ``key=reward_key`` and ``absolute=True``; see there for the details, and the caveats: selection
    shifts the training distribution, applies no importance weights, and repeats transitions more
    as ``T`` grows.

    Args:
        T (int, optional): candidates drawn per kept transition. ``T=1`` is uniform sampling.
            Defaults to ``2`` (the setting the report found fastest).

    Keyword Args:
        reward_key (NestedKey, optional): where the reward is stored. Defaults to
            ``("next", "reward")``, where TorchRL's collectors put it.
        check_finite (bool, optional): raise on NaN or infinite rewards among the candidates.
            Defaults to ``True``.
        return_info (bool, optional): add ``"selection_threshold"`` (the smallest kept |reward|)
            to the info, and hence to each batch of a TensorDictReplayBuffer. Defaults to
            ``False``.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
        >>> from torchrl_select import TopKRewardSampler
        >>> _ = torch.manual_seed(0)
        >>> rb = TensorDictReplayBuffer(
        ...     storage=LazyTensorStorage(1000),
        ...     sampler=TopKRewardSampler(T=2),
        ...     batch_size=64,
        ... )
        >>> data = TensorDict(
        ...     observation=torch.randn(1000, 17),
        ...     next=TensorDict(reward=torch.randn(1000, 1), batch_size=[1000]),
        ...     batch_size=[1000],
        ... )
        >>> _ = rb.extend(data)
        >>> batch = rb.sample()
        >>> batch["next", "reward"].shape
        torch.Size([64, 1])
        >>> # kept |rewards| sit around the 75th percentile of the buffer's (50th for uniform)
        >>> bool(batch["next", "reward"].abs().mean() > data["next", "reward"].abs().mean())
        True
    """

    def __init__(
        self,
        T: int = 2,
        *,
        reward_key: NestedKey | Sequence[str] = ("next", "reward"),
        check_finite: bool = True,
        return_info: bool = False,
    ) -> None:
        super().__init__(
            T, key=reward_key, absolute=True, check_finite=check_finite, return_info=return_info
        )

    @property
    def reward_key(self) -> NestedKey:
        return self.key

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(T={self.T}, reward_key={self.key!r}, "
            f"check_finite={self.check_finite}, return_info={self.return_info})"
        )
