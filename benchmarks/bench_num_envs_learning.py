"""Learning with ``collector.num_envs=K`` against K = 1: a short DDPG run on Pendulum per seed.

K > 1 changes the data stream (K episodes side by side, each env its own seed), so the curves
differ run by run; this checks that they learn alike. Each (K, seed) trains
``experiment=pendulum_study`` (8,000 frames, 1,000 random, batches of 200, evaluations every
1,000 frames of 3 episodes) in this process, one after another, and prints the eval return at
every evaluation (median over seeds), and per K the median over seeds of the last eval return
and of the mean over all evaluations (the area, per evaluation).

    python benchmarks/bench_num_envs_learning.py                        # K = 1 and 4, seeds 0-2
    python benchmarks/bench_num_envs_learning.py --num-envs 1 4 8 --seeds 0 1 2 3 4
    python benchmarks/bench_num_envs_learning.py optim.batch_size=256 --seeds 0  # overrides first
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from hydra import compose, initialize_config_dir

from torchrl_select.training.train import train

ROOT = Path(__file__).resolve().parent.parent


def eval_curve(k: int, seed: int, overrides: list[str]) -> dict[int, float]:
    """The eval returns of one run, by collected frame."""
    fixed = ["experiment=pendulum_study", f"seed={seed}", f"collector.num_envs={k}"]
    fixed += ["logger.plot=false", "logger.backend=none", "checkpoint_every=0"]
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=fixed + overrides)
    with tempfile.TemporaryDirectory() as tmp:
        progress = train(cfg, tmp)
    return dict(zip(progress.eval_frames, progress.eval_returns, strict=True))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--num-envs", type=int, nargs="+", default=[1, 4])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument(
        "overrides", nargs="*", help="Hydra overrides on top of the experiment (before the options)"
    )
    args = parser.parse_args()
    curves: dict[int, list[dict[int, float]]] = {}
    for k in args.num_envs:
        for seed in args.seeds:
            t0 = time.perf_counter()
            curves.setdefault(k, []).append(eval_curve(k, seed, args.overrides))
            last = list(curves[k][-1].values())[-1]
            print(f"K={k} seed {seed}: last eval {last:.1f} ({time.perf_counter() - t0:.0f} s)")
    frames = sorted(curves[args.num_envs[0]][0])
    print(f"\nPendulum-v1, DDPG, seeds {args.seeds}: eval return, median over seeds")
    print("| frames | " + " | ".join(f"K={k}" for k in args.num_envs) + " |")
    print("|---" * (len(args.num_envs) + 1) + "|")
    for frame in frames:
        cells = [statistics.median(c[frame] for c in curves[k]) for k in args.num_envs]
        print(f"| {frame} | " + " | ".join(f"{v:.1f}" for v in cells) + " |")
    print("\n| K | last eval, median | mean over evals, median | per seed (last) |")
    print("|---|---|---|---|")
    for k in args.num_envs:
        lasts = [c[frames[-1]] for c in curves[k]]
        areas = [statistics.fmean(c.values()) for c in curves[k]]
        seeds = ", ".join(f"{v:.0f}" for v in lasts)
        last, area = statistics.median(lasts), statistics.median(areas)
        print(f"| {k} | {last:.1f} | {area:.1f} | {seeds} |")


if __name__ == "__main__":
    main()
