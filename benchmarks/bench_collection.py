"""Collection cost per frame, from the bare simulator up to the training loop's own collector.

Rows, each a block of ``--frames`` frames (timed per frame), in a freshly shuffled order every
round, figures the median over rounds:

* ``raw gymnasium``: ``gymnasium.make(env.name).step`` with pre-drawn random actions;
* ``GymEnv``: TorchRL's wrapper, ``rand_action`` + ``step_and_maybe_reset``;
* ``+ transforms``: the run's env (:func:`~torchrl_select.training.parts.make_env`: InitTracker,
  StepCounter, DoubleToFloat, RewardSum), same loop;
* ``Collector, random``: the run's collector during its random frames;
* ``Collector, policy``: the run's collector with its exploration policy (actor, noise);
* ``during learning``: the training run's own collector (``train.setup``), with
  ``--updates`` learner updates on sampled batches between its blocks, as the loop does them
  (``utd_ratio`` 1: one update per frame). Only the collection is timed.

With ``--num-envs K`` (K > 1) it times TorchRL's batched modes instead, K envs stepped together
with random actions (``rand_action`` + ``step_and_maybe_reset``), per frame (one frame is one
sub-env step): ``GymEnv(num_envs=K)`` (Gymnasium's AsyncVectorEnv, K worker processes),
``GymWrapper(SyncVectorEnv)`` (in-process, what ``collector.num_envs`` uses), ``SerialEnv``
and ``ParallelEnv`` (K ``GymEnv``, in-process / in worker processes), beside the single
``GymEnv`` and the run's own collector with ``collector.num_envs=K`` (exploration policy).
Worker processes use other cores: on a 2-core machine they compete with the learner.

    python benchmarks/bench_collection.py                   # HalfCheetah-v5, 1000-frame blocks
    python benchmarks/bench_collection.py --num-envs 4 --rounds 7   # which batched mode
    python benchmarks/bench_collection.py --rounds 3 --updates 100   # quick look
    python benchmarks/bench_collection.py --clock cpu       # on a loaded machine
"""

from __future__ import annotations

import argparse
import functools
import random
import statistics
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from hydra import compose, initialize_config_dir
from omegaconf import DictConfig
from torchrl.envs import EnvBase, ParallelEnv, SerialEnv
from torchrl.envs.libs.gym import GymEnv, GymWrapper

from torchrl_select.training.parts import make_env
from torchrl_select.training.train import close, setup

ROOT = Path(__file__).resolve().parent.parent
CLOCKS: dict[str, Callable[[], float]] = {"wall": time.perf_counter, "cpu": time.thread_time}


def raw_steps(name: str, seed: int) -> Callable[[int], None]:
    env = gym.make(name)
    env.reset(seed=seed)
    actions = (
        np.random.default_rng(seed)
        .uniform(env.action_space.low, env.action_space.high, (10_000, *env.action_space.shape))
        .astype(env.action_space.dtype)
    )
    position = 0

    def block(frames: int) -> None:
        nonlocal position
        for _ in range(frames):
            _, _, terminated, truncated, _ = env.step(actions[position % len(actions)])
            position += 1
            if terminated or truncated:
                env.reset()

    return block


def env_steps(env: EnvBase) -> Callable[[int], None]:
    state = {"td": env.reset()}

    def block(frames: int) -> None:
        td = state["td"]
        for _ in range(frames):
            env.rand_action(td)
            _, td = env.step_and_maybe_reset(td)
        state["td"] = td

    return block


def collector_blocks(batches: Iterator) -> Callable[[int], None]:
    return lambda frames: next(batches)


def learning_blocks(cfg: DictConfig, updates: int) -> Callable[[int], None]:
    """The run's collector; after each batch, its extend and ``updates`` updates (untimed)."""
    parts, device = setup(cfg)
    batches = iter(parts.collector)
    for _ in range(2):  # something to sample from
        parts.replay_buffer.extend(next(batches).reshape(-1))
    collected = []

    def block(frames: int) -> None:
        collected.append(next(batches))

    def untimed() -> None:
        parts.replay_buffer.extend(collected.pop().reshape(-1))
        for _ in range(updates):
            parts.learner.update(parts.replay_buffer.sample().to(device))

    block.untimed = untimed  # type: ignore[attr-defined]
    return block


def rows(cfg: DictConfig, updates: int) -> dict[str, Callable[[int], None]]:
    random_cfg = cfg.copy()
    random_cfg.collector.init_random_frames = cfg.collector.total_frames
    random_parts, _ = setup(random_cfg)
    policy_parts, _ = setup(cfg)
    return {
        "raw gymnasium": raw_steps(cfg.env.name, cfg.seed),
        "GymEnv": env_steps(GymEnv(cfg.env.name)),
        "+ transforms": env_steps(make_env(cfg.env, cfg.seed)),
        "Collector, random": collector_blocks(iter(random_parts.collector)),
        "Collector, policy": collector_blocks(iter(policy_parts.collector)),
        "during learning": learning_blocks(cfg, updates),
    }


def batched_rows(
    cfg: DictConfig, k: int, opened: list[Callable[[], None]]
) -> dict[str, Callable[[int], None]]:
    """TorchRL's ways of stepping ``k`` envs together, each seeded with ``cfg.seed``; their
    ``close`` calls go to ``opened`` (worker processes left open keep the script from exiting)."""
    name = cfg.env.name
    make = functools.partial(gym.make, name, disable_env_checker=True)
    disabled = gym.vector.AutoresetMode.DISABLED
    envs: dict[str, EnvBase] = {
        "GymEnv (1 env)": GymEnv(name),
        f"GymEnv(num_envs={k}) (async)": GymEnv(name, num_envs=k),
        f"GymWrapper(SyncVectorEnv x{k})": GymWrapper(
            gym.vector.SyncVectorEnv([make] * k, autoreset_mode=disabled)
        ),
        f"SerialEnv({k})": SerialEnv(k, functools.partial(GymEnv, name)),
        f"ParallelEnv({k})": ParallelEnv(k, functools.partial(GymEnv, name)),
    }
    for env in envs.values():
        opened.append(env.close)
        env.set_seed(cfg.seed)
    out = {label: batched_steps(env) for label, env in envs.items()}
    batched_cfg = cfg.copy()
    batched_cfg.collector.num_envs = k
    parts, _ = setup(batched_cfg)
    opened.append(lambda: close(parts))
    out[f"Collector, policy, num_envs={k}"] = collector_blocks(iter(parts.collector))
    return out


def batched_steps(env: EnvBase) -> Callable[[int], None]:
    """Like :func:`env_steps`, one call stepping every env of the batch."""
    state = {"td": env.reset()}
    k = max(env.batch_size.numel(), 1)

    def block(frames: int) -> None:
        td = state["td"]
        for _ in range(frames // k):
            env.rand_action(td)
            _, td = env.step_and_maybe_reset(td)
        state["td"] = td

    return block


def bench(
    blocks: dict[str, Callable[[int], None]], rounds: int, frames: int, clock: Callable[[], float]
) -> dict[str, list[float]]:
    """ms per frame of every row in every round."""
    names = list(blocks)
    for block in blocks.values():  # warm up
        block(frames)
        getattr(block, "untimed", lambda: None)()
    out: dict[str, list[float]] = {name: [] for name in names}
    for _ in range(rounds):
        random.shuffle(names)
        for name in names:
            start = clock()
            blocks[name](frames)
            out[name].append((clock() - start) / frames * 1e3)
            getattr(blocks[name], "untimed", lambda: None)()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=11)
    parser.add_argument("--frames", type=int, default=1000, help="frames per block (a batch)")
    parser.add_argument("--updates", type=int, default=1000, help="updates between batches")
    parser.add_argument("--clock", choices=list(CLOCKS), default="wall")
    parser.add_argument(
        "--num-envs", type=int, default=1, help="K > 1: time TorchRL's batched modes of K envs"
    )
    parser.add_argument("overrides", nargs="*", help="Hydra overrides of conf/config.yaml")
    args = parser.parse_args()
    fixed = [
        "logger.backend=none",
        "collector.init_random_frames=0",
        "collector.total_frames=1_000_000_000",
        f"collector.frames_per_batch={args.frames}",
    ]
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=fixed + args.overrides)
    torch.set_num_threads(cfg.threads)
    if args.num_envs > 1 and args.frames % args.num_envs:
        parser.error(f"--frames ({args.frames}) must be a multiple of --num-envs ({args.num_envs})")
    opened: list[Callable[[], None]] = []
    try:
        if args.num_envs == 1:
            blocks = rows(cfg, args.updates)
        else:
            blocks = batched_rows(cfg, args.num_envs, opened)
        results = bench(blocks, args.rounds, args.frames, CLOCKS[args.clock])
    finally:
        for shut in opened:
            shut()
    print(
        f"{cfg.env.name}, torch {torch.__version__}, {cfg.threads} thread(s), {args.rounds} "
        f"rounds x {args.frames} frames, {args.updates} updates between learning blocks, "
        f"{args.clock} clock; median over rounds"
        + (f"; batched modes of {args.num_envs} envs" if args.num_envs > 1 else "")
    )
    print("| row | ms / frame | IQR over rounds |\n|---|---|---|")
    for name, per_frame in results.items():
        q1, q3 = np.percentile(per_frame, [25, 75])  # within the rounds, one round too
        print(f"| {name} | {statistics.median(per_frame):.3f} | {q1:.3f}–{q3:.3f} |")


if __name__ == "__main__":
    main()
