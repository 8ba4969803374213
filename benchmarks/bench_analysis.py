"""Wall time and peak memory of the sweep analysis on fabricated sweeps of many runs.

Each run is written in the run-directory layout (:mod:`torchrl_select.rundir`) with 20 evals
and a ``batch_rewards.csv`` of today's size (20 batches of 64, about 11 KB). The runs are spread
over ``--groups`` configurations (algorithm x arm), so a 10,000-run sweep has 1,000 seeds a
group with the default 10. The metrics are FABRICATED: only the timings mean anything.
Each size is analysed in a fresh process (``analyse`` + ``write_sweep``, as ``python -m
torchrl_select.analysis sweep`` does), which reports its wall time, CPU time (user + system, the
figure to compare on a loaded machine) and peak resident memory.

    python benchmarks/bench_analysis.py                     # 1,000 and 10,000 runs
    python benchmarks/bench_analysis.py --runs 200 --keep   # a small look; keep the sweep
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from torchrl_select import rundir

EVALS, BATCHES, BATCH = 20, 20, 64
ARMS = (
    {"_target_": "torchrl.data.RandomSampler"},
    {"_target_": "torchrl_select.TopKRewardSampler", "T": 2},
    {"_target_": "torchrl_select.TopKRewardSampler", "T": 3},
    {"_target_": "torchrl_select.IntervalSampler", "T": 2},
    {"_target_": "torchrl_select.IntervalSampler", "T": 3},
)
TARGETS = {1_000: 20.0, 10_000: 180.0}  # seconds (issue 29); memory: under 1 GB


def fabricate(root: Path, n_runs: int, groups: int, seed: int = 0) -> None:
    """Writes ``n_runs`` finished runs below ``root`` (job directories ``0``, ``1``, ...)."""
    rng = np.random.default_rng(seed)
    frames = np.arange(1, EVALS + 1) * 5_000
    header = ",".join(rundir.batch_record_header(("next", "reward"), BATCH)) + "\n"
    software = {"packages": {"torchrl": "0.15.0"}, "python": "3.11", "code": None}
    machine = {"cpu": "fabricated", "cpu_count": 2, "platform": "p"}
    for job in range(n_runs):
        group = job % groups
        config = {
            "seed": job // groups,
            "env": {"name": "HalfCheetah-v5"},
            "collector": {"total_frames": int(frames[-1])},
            "logger": {"eval_episodes": 10},
            "sampler": ARMS[group % len(ARMS)],
            "algo": {"_target_": f"torchrl_select.training.learner.algo{group // len(ARMS)}"},
        }
        run = root / str(job)
        (run / rundir.EVAL_RETURN).parent.mkdir(parents=True)
        (run / rundir.HYDRA).mkdir()
        (run / rundir.HYDRA_CONFIG).write_text(yaml.safe_dump(config))
        record = {"run": rundir.describe(config), "software": software, "machine": machine}
        rundir.write_record(run, record)
        returns = np.cumsum(rng.normal(200.0 + group, 100.0, EVALS))
        (run / rundir.EVAL_RETURN).write_text(
            "".join(f"{f},{r:.6g}\n" for f, r in zip(frames, returns, strict=True))
        )
        rows = np.abs(rng.normal(0.0, 1.0, (BATCHES, BATCH)))
        body = "".join(
            f"{f}," + ",".join(f"{v:.6g}" for v in row) + "\n"
            for f, row in zip(frames, rows, strict=True)
        )
        (run / rundir.BATCH_REWARDS).write_text(header + body)
        (run / rundir.FINISHED).write_text(json.dumps({"frames": int(frames[-1])}) + "\n")


def analyse_once(root: Path) -> None:
    """The child process: the sweep command's work, then its figures as one JSON line."""
    from torchrl_select.analysis import analyse, write_sweep

    start, cpu = time.perf_counter(), time.process_time()
    analysis = analyse(root)
    write_sweep(analysis, root / "analysis")
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux
    n = sum(s.n_seeds for s in analysis.summaries)
    figures = {"wall_s": wall, "cpu_s": cpu, "peak_mib": peak, "runs": n,
               "skipped": len(analysis.skipped)}  # fmt: skip
    print(json.dumps(figures))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, nargs="+", default=[1_000, 10_000])
    parser.add_argument("--groups", type=int, default=10, help="configurations (default 10)")
    parser.add_argument("--keep", action="store_true", help="keep the fabricated sweeps")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        return analyse_once(Path(args.child))
    print(f"{'runs':>7} {'groups':>6} {'fabricate s':>11} {'analyse s':>9} {'CPU s':>6} "
          f"{'peak MiB':>8} target")  # fmt: skip
    for n_runs in args.runs:
        tmp = Path(tempfile.mkdtemp(prefix=f"bench_analysis_{n_runs}_"))
        start = time.perf_counter()
        fabricate(tmp, n_runs, args.groups)
        made = time.perf_counter() - start
        child = [sys.executable, __file__, "--child", str(tmp)]
        done = subprocess.run(child, capture_output=True, text=True, check=True)
        figures = json.loads(done.stdout.strip().splitlines()[-1])
        assert figures["runs"] == n_runs and not figures["skipped"], figures
        target = TARGETS.get(n_runs)
        target = f"<= {target:g} s, < 1024 MiB" if target else ""
        print(f"{n_runs:>7,} {args.groups:>6} {made:>11.1f} {figures['wall_s']:>9.1f} "
              f"{figures['cpu_s']:>6.1f} {figures['peak_mib']:>8.0f} {target}")  # fmt: skip
        if args.keep:
            print(f"  kept {tmp}")
        else:
            subprocess.run(["rm", "-rf", str(tmp)], check=True)


if __name__ == "__main__":
    main()
