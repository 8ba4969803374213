"""Cost of sealing and verifying a checkpoint (SHA-256 of every file) with a full replay buffer.

A HalfCheetah-shaped buffer (observation 17, action 6, next observation 17, reward, done
flags; 500k transitions by default, all of its capacity filled) is checkpointed the way a run
does it: a :func:`~torchrl_select.training.resume.data_checkpoint` saved through a
:class:`~torchrl_select.training.resume.SealedRotation`. Each round times TorchRL's save
(staging, writing, publishing), the seal (hashing every file and writing ``integrity.json``)
and a verification from a cold process cache (what a resume pays first). The figures are
medians over rounds; the files are in the page cache, as right after a save.

    python benchmarks/bench_checkpoint_hash.py                 # 500k transitions, 5 rounds
    python benchmarks/bench_checkpoint_hash.py --size 100000 --rounds 3   # quick look
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import torch
from bench_samplers import halfcheetah_transitions
from torchrl.data import LazyMemmapStorage, LazyTensorStorage, TensorDictReplayBuffer

from torchrl_select.training.resume import SealedRotation, data_checkpoint, seal, verify


def size_mb(path: Path) -> float:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file()) / 1e6


def bench(storage: str, size: int, rounds: int, root: Path) -> dict[str, float]:
    store = LazyTensorStorage(size) if storage == "lazy_tensor" else None
    store = store or LazyMemmapStorage(size, scratch_dir=root / "scratch")
    rb = TensorDictReplayBuffer(storage=store, batch_size=256, generator=torch.Generator())
    rb.extend(halfcheetah_transitions(size))
    checkpoint = data_checkpoint(replay_buffer=rb, config={"bench": True})
    rotation = SealedRotation(root / "checkpoints", keep_last=1)
    times: dict[str, list[float]] = {"save": [], "seal": [], "verify": []}
    path = None
    for step in range(1, rounds + 1):
        start = time.perf_counter()
        rotation.save(checkpoint, step=step)  # TorchRL's save + our seal, as in a run
        total = time.perf_counter() - start
        (path,) = rotation.checkpoints()
        start = time.perf_counter()
        seal(path)  # the seal alone, timed again on the same files
        times["seal"].append(time.perf_counter() - start)
        times["save"].append(total - times["seal"][-1])
        start = time.perf_counter()
        verify(path)
        times["verify"].append(time.perf_counter() - start)
    figures = {name: statistics.median(values) for name, values in times.items()}
    figures["size_mb"] = size_mb(path)
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=500_000, help="transitions (= capacity)")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--storage", choices=["lazy_tensor", "lazy_memmap", "both"], default="both")
    args = parser.parse_args()
    torch.set_num_threads(1)
    storages = ["lazy_tensor", "lazy_memmap"] if args.storage == "both" else [args.storage]
    print(f"{args.size:,} HalfCheetah transitions, median of {args.rounds} rounds")
    print(f"{'storage':<12} {'size MB':>8} {'save s':>8} {'seal s':>8} {'verify s':>9} {'MB/s':>7}")
    for storage in storages:
        root = Path(tempfile.mkdtemp(prefix="bench_checkpoint_hash_"))
        try:
            f = bench(storage, args.size, args.rounds, root)
        finally:
            shutil.rmtree(root, ignore_errors=True)
        rate = f["size_mb"] / f["seal"]
        print(
            f"{storage:<12} {f['size_mb']:>8.1f} {f['save']:>8.3f} {f['seal']:>8.3f} "
            f"{f['verify']:>9.3f} {rate:>7.0f}"
        )


if __name__ == "__main__":
    main()
