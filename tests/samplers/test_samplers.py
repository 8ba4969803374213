"""Behaviour of the samplers through TorchRL's public replay-buffer API."""

from __future__ import annotations

import pickle

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import (
    LazyMemmapStorage,
    LazyTensorStorage,
    ListStorage,
    RandomSampler,
    ReplayBuffer,
    TensorDictReplayBuffer,
)

from torchrl_select import IntervalSampler, TopKRewardSampler, TopKSampler

# Every sampler of the library, in the configurations the contract tests run. A new sampler is
# covered by adding it here.
SAMPLERS = {
    "topk_T1": lambda: TopKRewardSampler(T=1),
    "topk_T2": lambda: TopKRewardSampler(T=2),
    "topk_T3": lambda: TopKRewardSampler(T=3),
    "interval_T2": lambda: IntervalSampler(T=2),
    "interval_2_1": lambda: IntervalSampler(T=3, selected_batches=2, uniform_batches=1),
    "generic_topk": lambda: TopKSampler(T=2, key=("next", "reward"), absolute=False),
}
STORAGES = {
    "tensor": lambda size, ndim: LazyTensorStorage(size, ndim=ndim),
    "memmap": lambda size, ndim: LazyMemmapStorage(size, ndim=ndim),
    "list": lambda size, ndim: ListStorage(size),
}


def transitions(n: int, *, reward=None, batch: tuple[int, ...] | None = None) -> TensorDict:
    """HalfCheetah-shaped transitions whose observation records the row's position."""
    batch = (n,) if batch is None else batch
    count = int(torch.Size(batch).numel())
    reward = torch.randn(count) if reward is None else torch.as_tensor(reward, dtype=torch.float32)
    return TensorDict(
        observation=torch.arange(count, dtype=torch.float32).reshape(*batch, 1).expand(*batch, 17),
        action=torch.zeros(*batch, 6),
        next=TensorDict(
            reward=reward.reshape(*batch, 1),
            done=torch.zeros(*batch, 1, dtype=torch.bool),
            batch_size=batch,
        ),
        batch_size=batch,
    )


def seeded(seed: int) -> torch.Generator:
    return torch.Generator().manual_seed(seed)


def filled_buffer(sampler, data: TensorDict, *, storage="tensor", ndim=1, seed=0, **kwargs):
    size = data.numel() if storage != "list" else data.shape[0]
    rb = TensorDictReplayBuffer(
        storage=STORAGES[storage](size, ndim), sampler=sampler, generator=seeded(seed), **kwargs
    )
    rb.extend(data)
    return rb


# ----------------------------------------------------------------------------- contract


@pytest.mark.parametrize("storage", list(STORAGES))
@pytest.mark.parametrize("make_sampler", list(SAMPLERS.values()), ids=list(SAMPLERS))
@pytest.mark.parametrize("prefetch", [0, 2])
def test_batches_are_stored_rows(make_sampler, storage, prefetch):
    data = transitions(500)
    rb = filled_buffer(make_sampler(), data, storage=storage, batch_size=32, prefetch=prefetch)
    for _ in range(5):
        batch = rb.sample()
        assert batch.shape == (32,)
        rows = batch["observation"][:, 0].long()
        torch.testing.assert_close(batch["next", "reward"], data["next", "reward"][rows])
        torch.testing.assert_close(batch["index"], rows)


@pytest.mark.parametrize("storage", ["tensor", "memmap"])
@pytest.mark.parametrize("make_sampler", list(SAMPLERS.values()), ids=list(SAMPLERS))
def test_ndim2_storage_returns_tuple_indices(make_sampler, storage):
    data = transitions(0, batch=(4, 50))  # e.g. 4 batched envs, 50 steps each
    rb = filled_buffer(make_sampler(), data, storage=storage, ndim=2, batch_size=16)
    index, _ = rb.sampler.sample(rb.storage, 16)
    assert isinstance(index, tuple) and len(index) == 2
    batch = rb.sample()
    stored = rb.storage[tuple(batch["index"].unbind(-1))]
    torch.testing.assert_close(batch["next", "reward"], stored["next", "reward"])
    torch.testing.assert_close(batch["observation"], stored["observation"])


@pytest.mark.parametrize("make_sampler", list(SAMPLERS.values()), ids=list(SAMPLERS))
def test_plain_replay_buffer_and_batch_size_at_sample(make_sampler):
    data = transitions(200)
    rb = ReplayBuffer(storage=LazyTensorStorage(200), sampler=make_sampler())
    rb.extend(data)
    batch, info = rb.sample(24, return_info=True)
    assert batch.shape == (24,)
    torch.testing.assert_close(batch["observation"][:, 0].long(), info["index"])


@pytest.mark.parametrize("make_sampler", list(SAMPLERS.values()), ids=list(SAMPLERS))
def test_storage_smaller_than_candidates(make_sampler):
    rb = filled_buffer(make_sampler(), transitions(5), batch_size=64)
    batch = rb.sample()
    assert batch.shape == (64,)
    assert batch["index"].max() < 5


@pytest.mark.parametrize("make_sampler", list(SAMPLERS.values()), ids=list(SAMPLERS))
def test_seeded_buffers_sample_the_same(make_sampler):
    data = transitions(300)
    first = filled_buffer(make_sampler(), data, seed=7, batch_size=16)
    second = filled_buffer(make_sampler(), data, seed=7, batch_size=16)
    for _ in range(4):
        torch.testing.assert_close(first.sample()["index"], second.sample()["index"])


@pytest.mark.parametrize("make_sampler", list(SAMPLERS.values()), ids=list(SAMPLERS))
def test_empty_buffer_error_matches_torchrl(make_sampler):
    with pytest.raises(RuntimeError) as torchrl_error:
        TensorDictReplayBuffer(storage=LazyTensorStorage(10), sampler=RandomSampler()).sample(4)
    rb = TensorDictReplayBuffer(storage=LazyTensorStorage(10), sampler=make_sampler())
    with pytest.raises(RuntimeError, match=str(torchrl_error.value)):
        rb.sample(4)


@pytest.mark.parametrize("make_sampler", list(SAMPLERS.values()), ids=list(SAMPLERS))
def test_pickle_and_buffer_round_trips(make_sampler, tmp_path):
    sampler = make_sampler()
    assert repr(pickle.loads(pickle.dumps(sampler))) == repr(sampler)

    data = transitions(300)
    rb = filled_buffer(sampler, data, seed=3, batch_size=16)
    rb.sample()
    state = rb.state_dict()
    rb.dumps(tmp_path / "rb")
    expected = [rb.sample()["index"] for _ in range(4)]

    restored = TensorDictReplayBuffer(
        storage=LazyTensorStorage(300), sampler=make_sampler(), batch_size=16
    )
    restored.load_state_dict(state)
    torch.testing.assert_close([restored.sample()["index"] for _ in range(4)], expected)

    loaded = TensorDictReplayBuffer(
        storage=LazyTensorStorage(300), sampler=make_sampler(), batch_size=16
    )
    loaded.loads(tmp_path / "rb")
    torch.testing.assert_close([loaded.sample()["index"] for _ in range(4)], expected)


@pytest.mark.parametrize("make_sampler", list(SAMPLERS.values()), ids=list(SAMPLERS))
def test_sampler_state_needs_no_sharing_unless_it_has_a_phase(make_sampler):
    sampler = make_sampler()
    assert sampler.requires_shared_state == isinstance(sampler, IntervalSampler)


# ----------------------------------------------------------------------------- selection


def candidates_drawn(data: TensorDict, seed: int, count: int) -> torch.Tensor:
    """The indices RandomSampler draws from a buffer seeded like the one under test."""
    return filled_buffer(RandomSampler(), data, seed=seed).sample(count)["index"]


@pytest.mark.parametrize("T", [1, 2, 3, 5])
@pytest.mark.parametrize("storage", list(STORAGES))
def test_keeps_exactly_the_largest_abs_rewards_of_the_candidates(T, storage):
    # distinct |reward|s of both signs, so the kept set is unique
    magnitudes = torch.randperm(1000, generator=seeded(1)).float() + 1.0
    signs = torch.where(torch.rand(1000, generator=seeded(2)) < 0.5, -1.0, 1.0)
    data = transitions(1000, reward=magnitudes * signs)
    n = 32
    rb = filled_buffer(TopKRewardSampler(T=T), data, storage=storage, seed=11)
    kept = rb.sample(n)["index"]

    candidates = candidates_drawn(data, seed=11, count=n * T)
    if T == 1:
        torch.testing.assert_close(kept, candidates)  # exactly RandomSampler's draw
    scores = data["next", "reward"][candidates].abs().flatten()
    expected = candidates[scores.topk(n).indices]
    torch.testing.assert_close(kept.sort().values, expected.sort().values)


@pytest.mark.parametrize("T", [2, 3, 70])
@pytest.mark.parametrize("storage", list(STORAGES))
@pytest.mark.parametrize("dtype", [torch.float32, torch.int64])
def test_kept_indices_come_in_topk_order(T, storage, dtype):
    # Training numerics depend on the order of a batch's rows, not only on their set: the kept
    # indices are the candidates in the order torch.topk(sorted=False) returns them, batch after
    # batch. T=70 takes topk's other path (a partial sort instead of a selection).
    data = transitions(2000, reward=(torch.randn(2000, generator=seeded(T)) * 50).to(dtype))
    n = 24
    rb = filled_buffer(TopKRewardSampler(T=T), data, storage=storage, seed=T + 1)
    uniform = filled_buffer(RandomSampler(), data, storage=storage, seed=T + 1)
    for _ in range(3):
        candidates = uniform.sample(n * T)["index"]
        rewards = data["next", "reward"][candidates].flatten()
        scores = (rewards if rewards.is_floating_point() else rewards.double()).abs()
        expected = candidates[scores.topk(n, sorted=False).indices]
        assert torch.equal(rb.sample(n)["index"], expected)


def test_generic_topk_ranks_signed_values_when_not_absolute():
    data = transitions(500, reward=torch.linspace(-5, 4, 500))
    rb = filled_buffer(TopKSampler(T=4, key=("next", "reward"), absolute=False), data, seed=5)
    kept = rb.sample(16)["index"]
    candidates = candidates_drawn(data, seed=5, count=64)
    expected = candidates[data["next", "reward"][candidates].flatten().topk(16).indices]
    torch.testing.assert_close(kept.sort().values, expected.sort().values)


def test_duplicate_candidates_can_both_be_kept():
    # With replacement, a high-reward transition drawn twice is kept twice: the report's repeats.
    data = transitions(3, reward=[0.0, 0.1, 10.0])
    rb = filled_buffer(TopKRewardSampler(T=4), data, seed=0)
    kept = rb.sample(4)["index"]
    assert (kept == 2).sum() >= 2


def abs_reward_percentiles(data: TensorDict) -> torch.Tensor:
    """Percentile (rank + 0.5) / n of each stored |reward|; distinct values, so no ties."""
    ranks = data["next", "reward"].abs().flatten().argsort().argsort()
    return (ranks.float() + 0.5) / ranks.numel()


def expected_kept_percentile(n: int, T: int) -> float:
    """Mean of the top n of n*T uniform order statistics: (2nT - n + 1) / (2(nT + 1))."""
    return (2 * n * T - n + 1) / (2 * (n * T + 1))


@pytest.mark.parametrize("T", [1, 2, 3])
@pytest.mark.parametrize("storage", ["tensor", "memmap"])
def test_mean_percentile_of_kept_rewards(T, storage):
    n, batches = 64, 300
    data = transitions(100_000, reward=torch.randn(100_000, generator=seeded(3)))
    percentile = abs_reward_percentiles(data)
    rb = filled_buffer(TopKRewardSampler(T=T), data, storage=storage, seed=T, batch_size=n)
    measured = torch.stack([percentile[rb.sample()["index"]] for _ in range(batches)]).mean()
    expected = expected_kept_percentile(n, T)  # 0.5, 0.748, 0.832
    print(f"T={T}: mean kept percentile {measured:.4f}, expected {expected:.4f}")
    # The standard error over 300 batches of 64 is below 0.0015 for these T; 0.006 is 4+ sigma.
    assert abs(measured.item() - expected) < 0.006


@pytest.mark.parametrize("prefetch", [0, 3])
def test_interval_alternates_selected_and_uniform_percentiles(prefetch):
    n, period = 64, 3
    data = transitions(100_000, reward=torch.randn(100_000, generator=seeded(4)))
    percentile = abs_reward_percentiles(data)
    sampler = IntervalSampler(T=2, selected_batches=2, uniform_batches=1)
    rb = filled_buffer(sampler, data, seed=4, batch_size=n, prefetch=prefetch)
    batch_means = torch.stack([percentile[rb.sample()["index"]].mean() for _ in range(600)])
    if prefetch:
        # Worker threads may hand batches out of production order: compare pooled means only.
        pooled = batch_means.mean().item()
        expected = (2 * expected_kept_percentile(n, 2) + 0.5) / 3
        assert abs(pooled - expected) < 0.006, pooled
        return
    by_phase = batch_means.reshape(-1, period).mean(0)
    print(f"mean kept percentile by phase: {by_phase.tolist()}")
    expected = torch.tensor([expected_kept_percentile(n, 2)] * 2 + [0.5])
    torch.testing.assert_close(by_phase, expected, atol=0.01, rtol=0)


@pytest.mark.parametrize(("selected", "uniform"), [(1, 1), (2, 1), (1, 3), (3, 2)])
def test_interval_pattern(selected, uniform):
    sampler = IntervalSampler(selected_batches=selected, uniform_batches=uniform, return_info=True)
    rb = filled_buffer(sampler, transitions(100), batch_size=8)
    pattern = [bool(rb.sample()["selected"].all()) for _ in range(3 * (selected + uniform))]
    assert pattern == ([True] * selected + [False] * uniform) * 3


def test_interval_uniform_batches_are_random_sampler_draws():
    data = transitions(400)
    rb = filled_buffer(IntervalSampler(T=2), data, seed=9, batch_size=16)
    uniform = filled_buffer(RandomSampler(), data, seed=9)
    uniform.sample(32)  # the selected batch consumed 2 * 16 draws
    rb.sample()
    torch.testing.assert_close(rb.sample()["index"], uniform.sample(16)["index"])


def test_interval_phase_survives_round_trips_and_resets_on_empty(tmp_path):
    make = lambda: IntervalSampler(selected_batches=2, uniform_batches=3, return_info=True)  # noqa: E731
    rb = filled_buffer(make(), transitions(100), batch_size=8)
    for _ in range(3):
        rb.sample()
    state = rb.state_dict()
    rb.dumps(tmp_path / "rb")
    continued = [bool(rb.sample()["selected"][0]) for _ in range(5)]
    assert continued == [False, False, True, True, False]

    for restore in ("state_dict", "dumps"):
        other = TensorDictReplayBuffer(storage=LazyTensorStorage(100), sampler=make(), batch_size=8)
        if restore == "state_dict":
            other.load_state_dict(state)
        else:
            other.loads(tmp_path / "rb")
        assert [bool(other.sample()["selected"][0]) for _ in range(5)] == continued

    rb.empty()
    assert rb.sampler.batches_drawn == 0
    rb.extend(transitions(100))
    assert bool(rb.sample()["selected"][0])


def test_diagnostics_are_opt_in():
    data = transitions(200)
    plain = filled_buffer(TopKRewardSampler(T=2), data, batch_size=8).sample()
    assert "selection_threshold" not in plain
    rb = filled_buffer(TopKRewardSampler(T=2, return_info=True), data, batch_size=8)
    batch = rb.sample()
    threshold = batch["selection_threshold"]
    assert threshold.shape == (8,)
    torch.testing.assert_close(threshold[0], batch["next", "reward"].abs().min())


# ----------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("make", "error", "message"),
    [
        (lambda: TopKRewardSampler(T=0), ValueError, r"T must be an int >= 1, got 0"),
        (lambda: TopKRewardSampler(T=-2), ValueError, r"T must be an int >= 1, got -2"),
        (lambda: TopKRewardSampler(T=True), TypeError, r"T must be an int >= 1, got True"),
        (lambda: TopKRewardSampler(T=2.0), TypeError, r"got 2.0 of type float"),
        (lambda: TopKRewardSampler(T="2"), TypeError, r"got '2' of type str"),
        (lambda: TopKRewardSampler(T=None), TypeError, r"got None of type NoneType"),
        (lambda: TopKRewardSampler(reward_key=3), TypeError, r"key must be a string"),
        (lambda: TopKRewardSampler(reward_key=[]), TypeError, r"non-empty sequence"),
        (lambda: IntervalSampler(selected_batches=0), ValueError, r"selected_batches must be"),
        (lambda: IntervalSampler(uniform_batches=1.5), TypeError, r"uniform_batches must be"),
        (lambda: IntervalSampler(T=0), ValueError, r"T must be"),
    ],
)
def test_bad_arguments(make, error, message):
    with pytest.raises(error, match=message):
        make()


def multi_agent(n: int) -> TensorDict:
    data = transitions(n)
    data["next", "reward"] = torch.randn(n, 3)
    return data


def with_reward(values) -> TensorDict:
    return transitions(len(values), reward=values)


@pytest.mark.parametrize("storage", list(STORAGES))
@pytest.mark.parametrize(
    ("sampler", "data", "error", "message"),
    [
        (
            TopKRewardSampler(reward_key="reward"),
            transitions(50),
            KeyError,
            r"'reward'.*Keys present: .*observation.*reward_key=",
        ),
        (
            TopKRewardSampler(),
            with_reward([float("nan")] + [1.0] * 9),
            ValueError,
            r"non-finite.*nan",
        ),
        (TopKRewardSampler(), with_reward([float("inf")] * 10), ValueError, r"non-finite.*inf"),
        (
            TopKSampler(key=("next", "reward"), absolute=False),
            with_reward([-float("inf")] * 10),
            ValueError,
            r"non-finite",
        ),
        (IntervalSampler(), with_reward([float("nan")] * 10), ValueError, r"non-finite"),
        (TopKRewardSampler(), multi_agent(50), ValueError, r"trailing shape \(3,\)"),
    ],
    ids=["missing_key", "nan", "inf", "neg_inf_signed", "interval_nan", "multi_agent"],
)
def test_bad_data(sampler, data, error, message, storage):
    rb = filled_buffer(sampler, data, storage=storage, batch_size=8)
    with pytest.raises(error, match=message):
        rb.sample()


def test_finite_check_can_be_switched_off():
    rb = filled_buffer(TopKRewardSampler(check_finite=False), with_reward([1.0, float("nan")]))
    assert rb.sample(4).shape == (4,)  # the caller guaranteed finite rewards; none checked


def test_non_tensordict_data_is_refused_with_a_reason():
    rb = ReplayBuffer(storage=LazyTensorStorage(10), sampler=TopKRewardSampler())
    rb.extend(torch.randn(10, 3))
    with pytest.raises(TypeError, match="needs TensorDict data"):
        rb.sample(4)
    listed = ReplayBuffer(storage=ListStorage(10), sampler=TopKRewardSampler())
    listed.extend([torch.randn(3) for _ in range(10)])
    with pytest.raises(TypeError, match="needs TensorDict data"):
        listed.sample(4)


def test_interval_phase_does_not_advance_on_a_failed_batch():
    sampler = IntervalSampler()
    rb = filled_buffer(sampler, with_reward([float("nan")] * 4), batch_size=2)
    with pytest.raises(ValueError):
        rb.sample()
    assert sampler.batches_drawn == 0


def int_rewards(values: list[int], dtype: torch.dtype) -> TensorDict:
    n = len(values)
    return TensorDict(
        observation=torch.arange(n, dtype=torch.float32).reshape(n, 1),
        next=TensorDict(reward=torch.tensor(values, dtype=dtype).reshape(n, 1), batch_size=[n]),
        batch_size=[n],
    )


@pytest.mark.parametrize("storage", ["tensor", "memmap", "list"])
@pytest.mark.parametrize("dtype", [torch.int8, torch.int64])
def test_integer_minimum_reward_has_the_largest_magnitude(dtype, storage):
    # abs() of int8 -128 (int64's minimum) wraps to itself, which would rank it lowest.
    smallest = torch.iinfo(dtype).min
    data = int_rewards([smallest, *range(1, 10)], dtype)
    rb = filled_buffer(TopKRewardSampler(T=8), data, storage=storage, batch_size=4)
    kept = sum(bool((rb.sample()["next", "reward"] == smallest).any()) for _ in range(100))
    # 32 candidates from 10 rows include row 0 with probability 1 - 0.9**32 = 0.966.
    print(f"{dtype}: the minimum was kept in {kept} of 100 batches (expected about 97)")
    assert kept >= 88


def test_bool_rewards_are_refused_with_their_dtype():
    data = TensorDict(next=TensorDict(reward=torch.ones(10, 1, dtype=torch.bool), batch_size=[10]),
                      batch_size=[10])  # fmt: skip
    rb = filled_buffer(TopKRewardSampler(), data, batch_size=4)
    with pytest.raises(TypeError, match=r"ranks real numbers.*stored as torch.bool"):
        rb.sample()


def test_too_many_candidates_fail_before_allocating():
    rb = filled_buffer(TopKRewardSampler(T=10**6), transitions(100), batch_size=256)
    with pytest.raises(ValueError, match=r"256,000,000 candidates per batch; at most 16,777,216"):
        rb.sample()
    with pytest.raises(ValueError, match=r"T must be at most 16,777,216"):
        TopKRewardSampler(T=2**25)


def test_interval_state_with_another_pattern_is_refused(tmp_path):
    rb = filled_buffer(IntervalSampler(selected_batches=1, uniform_batches=1), transitions(50),
                       batch_size=4)  # fmt: skip
    rb.sample()
    rb.dumps(tmp_path / "rb")
    other = IntervalSampler(selected_batches=5, uniform_batches=1)
    with pytest.raises(ValueError, match=r"saved with pattern .*'selected_batches': 1.* but this "
                                         r"sampler has .*'selected_batches': 5"):  # fmt: skip
        other.load_state_dict(rb.sampler.state_dict())
    with pytest.raises(ValueError, match="saved with pattern"):
        TensorDictReplayBuffer(storage=LazyTensorStorage(50), sampler=other).loads(tmp_path / "rb")
    assert other.batches_drawn == 0
    old_state = {"batches_drawn": 3}  # written before the pattern was saved: position only
    other.load_state_dict(old_state)
    assert other.batches_drawn == 3


def test_interval_sampler_composes_a_topk_sampler_and_shows_all_its_options():
    sampler = IntervalSampler(T=3, check_finite=False, return_info=True)
    assert not isinstance(sampler, TopKRewardSampler)
    assert isinstance(sampler.selector, TopKRewardSampler) and sampler.selector.T == 3
    assert (sampler.T, sampler.selection_key, sampler.period) == (3, ("next", "reward"), 2)
    assert "check_finite=False, return_info=True" in repr(sampler)


@pytest.mark.parametrize("prefetch", [2, 4])
def test_interval_share_of_selected_batches_is_exact_under_prefetch(prefetch):
    # Handed-out order may differ from production order (see IntervalSampler's docstring), but
    # the first M handed-out batches are among the first M + prefetch produced ones.
    sampler = IntervalSampler(T=2, return_info=True)
    rb = filled_buffer(sampler, transitions(1000), batch_size=16, prefetch=prefetch)
    handed = [bool(rb.sample()["selected"][0]) for _ in range(400)]
    out_of_pattern = sum(s != (i % 2 == 0) for i, s in enumerate(handed))
    print(f"prefetch={prefetch}: {sum(handed)} of 400 selected, {out_of_pattern} out of pattern")
    assert abs(sum(handed) - 200) <= prefetch + 1


def test_training_keeps_the_key_a_sampler_selects_on():
    from types import SimpleNamespace

    from torchrl_select.training.parts import stored_keys
    from torchrl_select.training.train import batches_per_record

    def parts(sampler):
        loss = SimpleNamespace(in_keys=["observation", ("next", "observation")])
        return SimpleNamespace(learner=SimpleNamespace(loss_module=loss),
                               replay_buffer=SimpleNamespace(sampler=sampler))  # fmt: skip

    assert "td_error" in stored_keys(parts(TopKSampler(key="td_error")))
    assert stored_keys(parts(RandomSampler())) == [
        "observation", ("next", "observation"), ("next", "reward")
    ]  # fmt: skip
    loss_reads_reward = parts(RandomSampler())
    loss_reads_reward.learner.loss_module.in_keys.append(("next", "reward"))
    assert stored_keys(loss_reads_reward).count(("next", "reward")) == 1
    assert batches_per_record(IntervalSampler(selected_batches=2, uniform_batches=3)) == 5
    assert batches_per_record(RandomSampler()) == batches_per_record(TopKRewardSampler()) == 1


# ----------------------------------------------------------------------------- bad input (#29)


@pytest.mark.parametrize(
    "make", [TopKRewardSampler, IntervalSampler, lambda: TopKRewardSampler(T=1)]
)
def test_batch_size_0_is_a_one_line_error(make):
    rb = filled_buffer(make(), transitions(50))
    with pytest.raises(ValueError) as info:
        rb.sample(0)
    name = type(rb.sampler).__name__
    assert str(info.value) == f"{name} draws batches of at least 1 transition, got batch_size=0."


def test_candidates_over_the_cap_are_refused_naming_t_and_batch_size():
    rb = filled_buffer(TopKRewardSampler(T=70_000), transitions(50))
    with pytest.raises(ValueError) as info:
        rb.sample(256)
    assert str(info.value).startswith(
        "TopKRewardSampler(T=70000) at batch_size=256 would draw 17,920,000 candidates per "
        "batch; at most 16,777,216 (T * batch_size) are allowed."
    )


@pytest.mark.parametrize("drawn", [-5, 3.7, True, "3", None])
def test_interval_state_with_a_bad_batches_drawn_is_refused(drawn):
    sampler = IntervalSampler()
    state = {**sampler.state_dict(), "batches_drawn": drawn}
    if drawn is None:
        del state["batches_drawn"]
    with pytest.raises(ValueError, match=r"'batches_drawn' must be an int >= 0 .*, got "):
        sampler.load_state_dict(state)
    assert sampler.batches_drawn == 0


def test_topk_state_of_another_sampler_is_refused():
    TopKRewardSampler().load_state_dict({})
    with pytest.raises(
        ValueError, match=r"has no state; got a state with keys \['batches_drawn'\]"
    ):
        TopKRewardSampler().load_state_dict({"batches_drawn": 3})


def test_non_finite_message_is_capped_at_a_few_values():
    rb = filled_buffer(TopKRewardSampler(), with_reward([float("nan")] * 1000), batch_size=256)
    with pytest.raises(ValueError) as info:
        rb.sample()
    message = str(info.value)
    assert "found 512 non-finite value(s) (nan) under ('next', 'reward') among 512" in message
    assert len(message) < 300, len(message)


def test_a_score_stored_as_td_error_extends_without_priority_warnings(recwarn):
    # TensorDictReplayBuffer's default priority_key is "td_error": every extend hands it on.
    data = TensorDict(td_error=torch.linspace(0, 1, 100), batch_size=[100])
    rb = filled_buffer(TopKSampler(key="td_error"), data, batch_size=8)
    rb.extend(data)
    assert not [w for w in recwarn if "update_priority" in str(w.message)]
    assert rb.sample()["td_error"].min() > 0.0


def test_int64_scores_above_2_53_rank_as_float64_as_documented():
    big = 2**53
    data = TensorDict(score=torch.tensor([big, big + 1, 3], dtype=torch.int64), batch_size=[3])
    rb = filled_buffer(TopKSampler(T=50, key="score"), data, batch_size=2)
    # big and big + 1 are one float64: both are kept, never the small one; their order is a tie
    assert sorted(rb.sample()["score"].tolist()) in ([big, big], [big, big + 1], [big + 1] * 2)
    assert "``2**53`` in magnitude" in TopKSampler.__doc__
