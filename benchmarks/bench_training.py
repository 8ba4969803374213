"""Training throughput on HalfCheetah-v5: our loop against TorchRL's sota DDPG, side by side.

For each variant of ours (a list of Hydra overrides on top of the sota-like defaults:
batch 256, [256, 256] MLPs, utd 1) it runs, in a fresh subprocess, ``init_frames`` random
frames, then ``learn_frames`` frames of the learning phase, and prints

* updates/s — optimizer steps per wall-clock second over the learning phase, collection
  included (evaluation excluded; the only evaluation is after the last update);
* frames/s over the same phase and the time split (collect / extend / sample / update);
* the bare-update rate: the same ``Learner.update`` on 300 pre-sampled batches, same process.

With ``--sota PATH/TO/sota-implementations/ddpg/ddpg.py`` it also runs TorchRL's script as the
issue prescribes (``env.name=HalfCheetah-v5 logger.backend= collector.total_frames=30000
collector.init_random_frames=10000``) under each ``--sota-variants`` setting and derives its
updates/s from the timestamps of the per-iteration ``timeit`` prints (median over learning
iterations; 1000 updates per iteration). Variants alternate ours/sota so load drifts hit both.

    python benchmarks/bench_training.py --sota /tmp/sota/sota-implementations/ddpg/ddpg.py
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from datetime import datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OURS_VARIANTS = {
    "threads=1": ["threads=1"],
    "threads=2": ["threads=2"],
    "threads=1,compile": ["threads=1", "compile=true"],
    # a GPU host (benchmarks/gpu_check.sh): networks on CUDA, the replay storage on the CPU
    "cuda": ["device=cuda", "threads=1"],
    "cuda,compile": ["device=cuda", "threads=1", "compile=true"],
    "cuda,topk2": ["device=cuda", "threads=1", "sampler=topk2"],
}
SOTA_VARIANTS = {
    "shipped (2 threads)": ({}, []),
    "1 thread": ({"OMP_NUM_THREADS": "1"}, []),
    "1 thread + compile": ({"OMP_NUM_THREADS": "1"}, ["compile.compile=True"]),
    "as shipped": ({}, []),  # on a GPU host: the networks on CUDA, as the script picks them
    "as shipped + compile": ({}, ["compile.compile=True"]),
}
SOTA_ARGS = [
    "env.name=HalfCheetah-v5",
    "logger.backend=",
    "collector.total_frames=30000",
    "collector.init_random_frames=10000",
]


def run_ours_once(overrides: list[str], init_frames: int, learn_frames: int) -> dict:
    """Runs one variant of our loop in this process and returns its figures."""
    import torch
    from hydra import compose, initialize_config_dir

    import torchrl_select.training as training

    fixed = [
        f"collector.total_frames={init_frames + learn_frames}",
        f"collector.init_random_frames={init_frames}",
        f"replay_buffer.size={init_frames + learn_frames}",
        "logger.backend=none",
        "logger.eval_iter=1000000000",
        "logger.eval_episodes=1",
        "logger.progress_bar=false",
        "logger.plot=false",
    ]
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=fixed + overrides)
    parts, device = training.setup(cfg)
    with tempfile.TemporaryDirectory() as tmp:
        progress = training.run(cfg, parts, device, tmp)
    batches = [parts.replay_buffer.sample().to(device) for _ in range(320)]
    for batch in batches[:20]:
        parts.learner.update(batch)
    t0 = time.perf_counter()
    for batch in batches[20:]:
        parts.learner.update(batch)
    bare = (len(batches) - 20) / (time.perf_counter() - t0)
    training.close(parts)
    timings = progress.timings  # this process's learning phase
    split = {k: round(v, 2) for k, v in sorted(timings.split.items()) if k != "eval"}
    per_iteration = timings.learn_updates / len(timings.iteration_s)
    return {
        "updates_per_s": per_iteration / statistics.median(timings.iteration_s),
        "updates_per_s_mean": timings.updates_per_s,
        "frames_per_s": timings.frames_per_s,
        "bare_updates_per_s": bare,
        "ratio_to_bare": per_iteration / statistics.median(timings.iteration_s) / bare,
        "learn_time_s": timings.learn_time_s,
        "updates": progress.updates,
        "split_s": split,
        "threads": torch.get_num_threads(),
    }


def run_ours(name: str, overrides: list[str], args: argparse.Namespace) -> dict:
    """Runs :func:`run_ours_once` in a fresh subprocess (threads and compile state are global)."""
    cmd = [sys.executable, __file__, "--one", json.dumps(overrides)]
    cmd += ["--init-frames", str(args.init_frames), "--learn-frames", str(args.learn_frames)]
    env = {**os.environ, "OMP_NUM_THREADS": overrides_threads(overrides)}
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
    line = [ln for ln in out.stdout.splitlines() if ln.startswith("RESULT ")]
    if out.returncode or not line:
        raise RuntimeError(f"ours [{name}] failed:\n{out.stderr[-3000:]}")
    return json.loads(line[-1][len("RESULT ") :])


def overrides_threads(overrides: list[str]) -> str:
    for o in overrides:
        if o.startswith("threads="):
            return o.split("=", 1)[1]
    return "1"


_STAMP = re.compile(r"(\d{4}-\d\d-\d\d \d\d:\d\d:\d\d,\d{3}).*collecting took")
_UPDATE = re.compile(r"update took\s+([\d.]+) msec")
_SAMPLE = re.compile(r"rb - sample took\s+([\d.]+) msec")
_COLLECT = re.compile(r"collecting took\s+([\d.]+) msec")


def run_sota(name: str, script: Path, env_vars: dict, extra: list[str]) -> dict:
    """Runs TorchRL's sota DDPG script and derives updates/s from its timeit prints."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, str(script), *SOTA_ARGS, *extra, f"hydra.run.dir={tmp}"]
        t0 = time.perf_counter()
        out = subprocess.run(
            cmd, capture_output=True, text=True, env={**os.environ, **env_vars}, cwd=script.parent
        )
        wall = time.perf_counter() - t0
    text = out.stdout + out.stderr
    if out.returncode:
        raise RuntimeError(f"sota [{name}] failed:\n{text[-3000:]}")
    stamps = [datetime.strptime(m.group(1), "%Y-%m-%d %H:%M:%S,%f") for m in _STAMP.finditer(text)]
    # Print k (k = 1..29) happens at the start of iteration k; iteration k learns when
    # (k + 1) * 1000 >= 10000, i.e. k >= 9: intervals 9..28 are the learning iterations.
    intervals = [(b - a).total_seconds() for a, b in zip(stamps, stamps[1:], strict=False)]
    learning = intervals[8:]
    updates = [float(x) for x in _UPDATE.findall(text)]
    samples = [float(x) for x in _SAMPLE.findall(text)]
    collects = [float(x) for x in _COLLECT.findall(text)]
    return {
        "updates_per_s": 1000 / statistics.median(learning),
        "updates_per_s_incl_eval": 1000 * len(learning) / sum(learning),
        "update_ms": statistics.median(updates) if updates else None,
        "sample_ms": statistics.median(samples) if samples else None,
        "collect_s_per_1000": statistics.median(collects[9:]) / 1000 if collects else None,
        "wall_s": wall,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--init-frames", type=int, default=10_000)
    parser.add_argument("--learn-frames", type=int, default=10_000)
    parser.add_argument("--variants", nargs="*", default=["threads=1"], choices=list(OURS_VARIANTS))
    parser.add_argument("--sota", type=Path, default=None, help="path to sota ddpg.py")
    parser.add_argument(
        "--sota-variants", nargs="*", default=["1 thread + compile"], choices=list(SOTA_VARIANTS)
    )
    parser.add_argument("--one", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one is not None:
        result = run_ours_once(json.loads(args.one), args.init_frames, args.learn_frames)
        print("RESULT " + json.dumps(result), flush=True)
        return

    ours_jobs = [("ours", v) for v in args.variants]
    sota_jobs = [("sota", v) for v in args.sota_variants] if args.sota is not None else []
    jobs = [j for pair in itertools.zip_longest(ours_jobs, sota_jobs) for j in pair if j]
    results = {}
    for who, variant in jobs:
        t = time.strftime("%H:%M:%S")
        print(f"[{t}] running {who}: {variant}", flush=True)
        if who == "ours":
            results[(who, variant)] = run_ours(variant, OURS_VARIANTS[variant], args)
        else:
            env_vars, extra = SOTA_VARIANTS[variant]
            results[(who, variant)] = run_sota(variant, args.sota, env_vars, extra)
        print(f"    {json.dumps(results[(who, variant)])}", flush=True)

    print("\nupdates/s over the learning phase (collection included), HalfCheetah-v5, batch 256")
    for (who, variant), r in results.items():
        extra = (
            f"bare {r['bare_updates_per_s']:.1f}/s, ratio {r['ratio_to_bare']:.2f}, "
            f"frames/s {r['frames_per_s']:.1f}, split {r['split_s']}"
            if who == "ours"
            else f"update {r['update_ms']} ms, sample {r['sample_ms']} ms"
        )
        print(f"  {who:4s} {variant:22s} {r['updates_per_s']:7.1f}   {extra}")
    best_sota = max((r["updates_per_s"] for (w, _), r in results.items() if w == "sota"), default=0)
    if best_sota:
        for (who, variant), r in results.items():
            if who == "ours":
                print(f"  ours [{variant}] / best sota: {r['updates_per_s'] / best_sota:.2f}x")


if __name__ == "__main__":
    main()
