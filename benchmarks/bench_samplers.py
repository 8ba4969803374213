"""Cost of ``rb.sample()`` per sampler, against TorchRL's RandomSampler measured in the same run.

One HalfCheetah-shaped storage per storage kind (observation 17, action 6, next observation 17,
reward, done flags; 1M transitions by default) is shared by one TensorDictReplayBuffer per
sampler. Samplers are timed in blocks of calls, in a freshly shuffled order in every round, so
that the machine's drift hits all of them alike. Per-call times are bimodal on a shared machine,
so a sampler's figure is the median over rounds of its block mean, and its ratio is the median
over rounds of (block mean / RandomSampler's block mean in the same round), printed with the
interquartile range of those per-round ratios. 31 rounds by default: two back-to-back runs of that
length agreed to 0.003 on the top-k ratio, where 15 rounds left about ±0.1.

    python benchmarks/bench_samplers.py                 # 1M transitions, N=64 and 256, 31 rounds
    python benchmarks/bench_samplers.py --clock cpu     # on a loaded machine: thread CPU time
    python benchmarks/bench_samplers.py --size 100000 --rounds 5 --calls 50   # quick look
    python benchmarks/bench_samplers.py --storages tensor --anatomy   # what a TopK call costs
    python benchmarks/bench_samplers.py --storages tensor --anatomy --filled 200000  # training-like

``--anatomy`` adds two samplers written only for this benchmark, to split a top-k call's cost:
``Replayed indices`` hands back uniform indices drawn before the timing (so the row: everything
``rb.sample()`` does around its sampler), and ``7 no-op ops`` makes as many tensor calls as
TopK T=2 (a draw of ``2N`` candidates, five trivial ops on them, a scalar read) on the same
sizes, doing no selection, and returns the first ``N`` candidates: the cost of the call count.
Two more rows time the storage read alone, on the same pre-drawn indices: ``storage.get(idx)``
(what ``rb.sample()`` calls) and ``storage[idx] direct`` (the storage's TensorDict indexed
without ``get``).

``--filled`` stores fewer transitions than the storage holds, as in a training run (a 1M buffer
after 100k-200k frames). TorchRL's tensor storages then index a view of the filled prefix, not the
whole storage, so every sampler's ``rb.sample()`` pays for that slice, which a full storage skips.
"""

from __future__ import annotations

import argparse
import random
import statistics
import tempfile
import time
from collections.abc import Callable

import numpy as np
import torch
from tensordict import TensorDict
from torchrl.data import (
    LazyMemmapStorage,
    LazyTensorStorage,
    PrioritizedSampler,
    RandomSampler,
    TensorDictReplayBuffer,
)

from torchrl_select import IntervalSampler, TopKRewardSampler

SAMPLERS: dict[str, Callable[[int, int], object]] = {  # (stored size, batch size)
    "RandomSampler": lambda size, n: RandomSampler(),
    "TopK T=1": lambda size, n: TopKRewardSampler(T=1),
    "TopK T=2": lambda size, n: TopKRewardSampler(T=2),
    "TopK T=3": lambda size, n: TopKRewardSampler(T=3),
    "Interval T=2": lambda size, n: IntervalSampler(T=2),
    "Prioritized": lambda size, n: PrioritizedSampler(size, alpha=0.6, beta=0.4),
}


class ReplayedIndices(RandomSampler):
    """Uniform indices drawn before the timing (on the first call, the warm-up, from the
    storage's length), handed back in turn: a sampler that costs nothing, so its row is the cost
    of ``rb.sample()`` around its sampler. (RandomSampler gives the stateless rest of the
    Sampler interface.)"""

    def __init__(self, pool: int = 1024) -> None:
        super().__init__()
        self.pool, self.size, self.next = [], pool, 0

    def sample(self, storage, batch_size: int):
        if not self.pool:
            self.pool = [torch.randint(0, len(storage), (batch_size,)) for _ in range(self.size)]
        self.next = (self.next + 1) % len(self.pool)
        return self.pool[self.next], {}


class NoOpCalls(RandomSampler):
    """As many tensor calls as TopK T=2 makes, on the same sizes, with no selection: a draw of
    ``2N`` candidates, five cheap ops on them and a scalar read; returns the first ``N``."""

    def sample(self, storage, batch_size: int):
        candidates = torch.randint(0, len(storage), (2 * batch_size,), generator=storage._rng)
        scratch = candidates.add(0)
        for _ in range(4):
            scratch = scratch.add(0)
        float(scratch[0])
        return candidates[:batch_size], {}


class StorageRead:
    """Not a sampler: ``sample()`` reads pre-drawn indices from ``storage``, through TorchRL's
    ``storage.get`` or (``direct``) by indexing the storage's TensorDict itself."""

    def __init__(self, storage, batch_size: int, direct: bool) -> None:
        self.storage, self.batch_size, self.indices = storage, batch_size, ReplayedIndices()
        self.read = storage._storage.__getitem__ if direct else storage.get
        self.sample()  # the warm-up: draws the indices

    def sample(self):
        return self.read(self.indices.sample(self.storage, self.batch_size)[0])


READS = {"storage.get(idx)": False, "storage[idx] direct": True}

ANATOMY: dict[str, Callable[[int, int], object]] = {
    "Replayed indices": lambda size, n: ReplayedIndices(),
    "7 no-op ops": lambda size, n: NoOpCalls(),
}


def halfcheetah_transitions(size: int) -> TensorDict:
    flags = {k: torch.zeros(size, 1, dtype=torch.bool) for k in ("done", "terminated", "truncated")}
    return TensorDict(
        observation=torch.randn(size, 17),
        action=torch.rand(size, 6) * 2 - 1,
        next=TensorDict(
            observation=torch.randn(size, 17),
            reward=torch.randn(size, 1),
            **flags,
            batch_size=[size],
        ),
        batch_size=[size],
    )


def make_buffers(
    storage, size: int, filled: int, batch_size: int, anatomy: bool = False
) -> tuple[dict, dict]:
    """One buffer per sampler on ``storage`` (``size`` slots), ``filled`` of them stored."""
    buffers, skipped = {}, {}
    for name, make in (SAMPLERS | ANATOMY if anatomy else SAMPLERS).items():
        try:
            sampler = make(size, batch_size)
            rb = TensorDictReplayBuffer(storage=storage, sampler=sampler, batch_size=batch_size)
            if not buffers:
                rb.extend(halfcheetah_transitions(filled))
            elif name == "Prioritized":
                rb.sampler.extend(torch.arange(filled))  # the storage already holds them
            rb.sample()
        except Exception as err:  # noqa: BLE001 - reported, not hidden
            skipped[name] = f"{type(err).__name__}: {str(err).splitlines()[0][:90]}"
            continue
        buffers[name] = rb
    if anatomy:
        buffers |= {name: StorageRead(storage, batch_size, direct)
                    for name, direct in READS.items()}  # fmt: skip
    return buffers, skipped


#: ``wall`` counts the time the calls took; ``cpu`` only the time this thread ran (what other
#: processes take while it waits for a core is left out, what they do to its caches is not).
CLOCKS: dict[str, Callable[[], float]] = {"wall": time.perf_counter, "cpu": time.thread_time}


def time_block(rb: TensorDictReplayBuffer, calls: int, clock: Callable[[], float]) -> float:
    start = clock()
    for _ in range(calls):
        rb.sample()
    return (clock() - start) / calls


def bench(
    buffers: dict, rounds: int, calls: int, clock: Callable[[], float] = time.perf_counter
) -> dict[str, tuple[float, float, float, float]]:
    """Per sampler: median block mean (s), and the per-round ratio's median, 25th and 75th pct."""
    names = list(buffers)
    means: dict[str, list[float]] = {name: [] for name in names}
    for _ in range(rounds):
        random.shuffle(names)
        for name in names:
            means[name].append(time_block(buffers[name], calls, clock))
    base = means["RandomSampler"]
    out = {}
    for name, block_means in means.items():
        ratios = [m / b for m, b in zip(block_means, base, strict=True)]
        q1, q3 = np.percentile(ratios, [25, 75])  # within the rounds, one round too
        out[name] = (statistics.median(block_means), statistics.median(ratios), q1, q3)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=1_000_000, help="storage size (transitions)")
    parser.add_argument(
        "--filled", type=int, default=None, help="transitions stored (default: --size, full)"
    )
    parser.add_argument("--batch-sizes", type=int, nargs="+", default=[64, 256])
    parser.add_argument("--storages", nargs="+", default=["tensor", "memmap"])
    parser.add_argument("--rounds", type=int, default=31, help="blocks per sampler")
    parser.add_argument("--calls", type=int, default=100, help="rb.sample() calls per block")
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    parser.add_argument(
        "--clock", choices=list(CLOCKS), default="wall", help="what a block's time counts"
    )
    parser.add_argument(
        "--anatomy", action="store_true", help="add the two cost-splitting samplers (see above)"
    )
    args = parser.parse_args()
    filled = args.size if args.filled is None else args.filled
    if not 1 <= filled <= args.size:
        parser.error(f"--filled must lie in [1, --size={args.size}], got {filled}")
    torch.set_num_threads(args.threads)
    print(
        f"torch {torch.__version__}, {filled:,} of {args.size:,} transitions stored, "
        f"{args.rounds} rounds x "
        f"{args.calls} calls, {args.threads} thread(s), {args.clock} clock; median block mean, "
        f"ratio = median of per-round ratios to RandomSampler"
    )
    print(
        "| storage | N | sampler | µs / rb.sample() | × RandomSampler | per-round ratio IQR |\n"
        "|---|---|---|---|---|---|"
    )
    notes: dict[str, str] = {}
    with tempfile.TemporaryDirectory() as scratch:
        for kind in args.storages:
            for n in args.batch_sizes:
                if kind == "tensor":
                    storage = LazyTensorStorage(args.size)
                else:
                    storage = LazyMemmapStorage(args.size, scratch_dir=f"{scratch}/{kind}{n}")
                buffers, skipped = make_buffers(storage, args.size, filled, n, args.anatomy)
                notes.update(skipped)
                for name, (seconds, ratio, q1, q3) in bench(
                    buffers, args.rounds, args.calls, CLOCKS[args.clock]
                ).items():
                    print(
                        f"| {kind} | {n} | {name} | {seconds * 1e6:.0f} | {ratio:.3f} "
                        f"| {q1:.3f}–{q3:.3f} |"
                    )
                del buffers, storage
    for name, why in notes.items():
        print(f"skipped {name}: {why}")


if __name__ == "__main__":
    main()
