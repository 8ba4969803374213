"""Training throughput on HalfCheetah-v5: our loop against TorchRL's sota DDPG, side by side.

For each variant of ours (a list of Hydra overrides on top of the sota-like defaults:
batch 256, [256, 256] MLPs, utd 1) it runs, in a fresh subprocess, ``init_frames`` random
frames, then ``learn_frames`` frames of the learning phase, and prints

* updates/s — optimizer steps per wall-clock second over the learning phase, collection
  included (evaluation excluded; the only evaluation is after the last update);
* frames/s over the same phase and the time split (collect / extend / sample / update);
* the bare-update rate: the same ``Learner.update`` on 300 pre-sampled batches, same process.

With ``--sota PATH/TO/sota-implementations/ddpg/ddpg.py`` it also runs TorchRL's script
(``env.name=HalfCheetah-v5 logger.backend=``, ``init_frames`` random frames, then
``learn_frames`` learning frames, as ours) under each ``--sota-variants`` setting and derives its
updates/s from the timestamps of the per-iteration ``timeit`` prints (median over learning
iterations; 1000 updates per iteration).

With ``--cleanrl PATH/TO/ddpg_continuous_action.py`` (CleanRL's script, fetched outside this
repository with its ``cleanrl_utils/`` beside it or one level up) it runs CleanRL's DDPG in a
venv of its own (``--cleanrl-venv``, made on first use with CleanRL's pins, :data:`CLEANRL_PINS`,
and this environment's torch) on ``HalfCheetah-v4`` (Gymnasium 0.29.1 has no v5), with
``--policy-frequency 1`` (the actor every update, as ours), ``init_frames`` random steps, then
``learn_frames`` learning steps; its updates/s come from the arrival times of its ``SPS:`` lines
(one per 100 updates; median interval), with 1 torch thread or, ``--cleanrl-variants "2 threads"``,
two (the second core for its update too, beside ours with ``threads=2``).

Every job runs once per ``--rounds`` round, in a freshly shuffled order, so load drifts hit
all; the summary gives each job's median over rounds and, per variant of ours, the median (and
range) of the per-round ratios to CleanRL and to the round's best sota setting.

``--paired`` (with ``--cleanrl``, 1-thread variants, two cores) runs each variant of ours at
the same time as a CleanRL run at 1 thread, each pinned to its own core, the cores swapped
from pair to pair; the summary gives the median of the per-pair ratios. Both jobs of a pair
share the host's drift, which on a shared VM is larger than the differences measured.

``--eval`` adds the evaluation benchmark: seconds per ``logger.eval_episodes=10`` evaluation of
an untrained actor on HalfCheetah-v5 (:func:`torchrl_select.training.train.evaluate` on the run's
eval env; 1000-step episodes), against a plain Gymnasium loop of 10,000 ``env.step`` calls with
``action_space.sample()`` actions; interleaved ``--eval-rounds`` times, median of the ratios.

    python benchmarks/bench_training.py --sota /tmp/sota/sota-implementations/ddpg/ddpg.py
    python benchmarks/bench_training.py --variants threads=1 num_envs=4 --rounds 5 \\
        --sota /tmp/sota/sota-implementations/ddpg/ddpg.py \\
        --cleanrl /tmp/cleanrl/ddpg_continuous_action.py --eval
"""

from __future__ import annotations

import argparse
import json
import os
import random
import re
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from datetime import datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OURS_VARIANTS = {
    "threads=1": ["threads=1"],
    "threads=2": ["threads=2"],
    "threads=1,compile": ["threads=1", "compile=true"],
    # collector.num_envs: K envs stepped together (frames_per_batch 1000 is a multiple of each)
    "num_envs=2": ["threads=1", "collector.num_envs=2"],
    "num_envs=4": ["threads=1", "collector.num_envs=4"],
    "num_envs=8": ["threads=1", "collector.num_envs=8"],
    # CleanRL's exploration: Gaussian noise of std 0.1 (its --exploration-noise), not our OU default
    "gaussian": ["threads=1", "exploration=gaussian"],
    "num_envs=4,gaussian": ["threads=1", "collector.num_envs=4", "exploration=gaussian"],
    "num_envs=8,gaussian": ["threads=1", "collector.num_envs=8", "exploration=gaussian"],
    # the second core: TorchRL's prefetch samples the next batch in a worker thread
    "prefetch": ["threads=1", "replay_buffer.prefetch=1"],
    "num_envs=4,prefetch": ["threads=1", "collector.num_envs=4", "replay_buffer.prefetch=1"],
    # the second core for the update itself: torch's intra-op threads
    "threads=2,num_envs=4": ["threads=2", "collector.num_envs=4"],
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
SOTA_ARGS = ["env.name=HalfCheetah-v5", "logger.backend="]
SOTA_BATCH = 1000  #: the script's collector.frames_per_batch: one timeit print per batch


#: CleanRL's own pins (its requirements/requirements-mujoco.txt) for what
#: ddpg_continuous_action.py imports; torch is this environment's version instead of its 2.4.1
#: (the same torch on both sides, and PyPI's 2.4.1 for Linux is the multi-GB CUDA build).
CLEANRL_PINS = [
    "gymnasium==0.29.1",
    "mujoco==2.3.3",
    "numpy==1.24.4",
    "tyro==0.5.10",
    "tensorboard==2.11.2",
    "psutil==5.9.5",
    "imageio==2.28.1",  # gymnasium 0.29.1 imports it with any MuJoCo env
]
CLEANRL_SPS = re.compile(r"^SPS: ")
CLEANRL_VARIANTS = {"1 thread": "1", "2 threads": "2"}  # its OMP_NUM_THREADS (torch's threads)


def run_ours_once(overrides: list[str], init_frames: int, learn_frames: int) -> dict:
    """Runs one variant of our loop in this process and returns its figures."""
    import torch
    from hydra import compose, initialize_config_dir

    from torchrl_select.training.train import close, run, setup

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
    parts, device = setup(cfg)
    with tempfile.TemporaryDirectory() as tmp:
        progress = run(cfg, parts, device, tmp)
    # The learning phase on the system-wide monotonic clock, for a job run beside it
    # (--paired); its end includes the last evaluation and the final checkpoint (about 1 s).
    learn_end = time.perf_counter()
    learn_window = [learn_end - progress.timings.learn_time_s, learn_end]
    batches = [parts.replay_buffer.sample().to(device) for _ in range(320)]
    for batch in batches[:20]:
        parts.learner.update(batch)
    t0 = time.perf_counter()
    for batch in batches[20:]:
        parts.learner.update(batch)
    bare = (len(batches) - 20) / (time.perf_counter() - t0)
    close(parts)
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
        "learn_window": learn_window,
    }


def pinned_to(cpu: int | None):
    """A ``preexec_fn`` that keeps the child on core ``cpu`` (``None``: no pinning)."""
    return None if cpu is None else lambda: os.sched_setaffinity(0, {cpu})


def run_ours(
    name: str, overrides: list[str], args: argparse.Namespace, cpu: int | None = None
) -> dict:
    """Runs :func:`run_ours_once` in a fresh subprocess (threads and compile state are global),
    on core ``cpu`` if given."""
    cmd = [sys.executable, __file__, "--one", json.dumps(overrides)]
    cmd += ["--init-frames", str(args.init_frames), "--learn-frames", str(args.learn_frames)]
    env = {**os.environ, "OMP_NUM_THREADS": overrides_threads(overrides)}
    out = subprocess.run(
        cmd, capture_output=True, text=True, env=env, cwd=ROOT, preexec_fn=pinned_to(cpu)
    )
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


def run_sota(
    name: str, script: Path, env_vars: dict, extra: list[str], init_frames: int, learn_frames: int
) -> dict:
    """Runs TorchRL's sota DDPG script for ``init_frames`` random and ``learn_frames`` learning
    frames (multiples of its 1000-frame batches) and derives updates/s from its timeit prints."""
    if init_frames % SOTA_BATCH or learn_frames % SOTA_BATCH or init_frames < 2 * SOTA_BATCH:
        raise SystemExit(
            f"--sota needs --init-frames (at least {2 * SOTA_BATCH}) and --learn-frames in "
            f"multiples of its {SOTA_BATCH}-frame batches; got {init_frames} and {learn_frames}"
        )
    frames = [
        f"collector.total_frames={init_frames + learn_frames}",
        f"collector.init_random_frames={init_frames}",
    ]
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, str(script), *SOTA_ARGS, *frames, *extra, f"hydra.run.dir={tmp}"]
        t0 = time.perf_counter()
        out = subprocess.run(
            cmd, capture_output=True, text=True, env={**os.environ, **env_vars}, cwd=script.parent
        )
        wall = time.perf_counter() - t0
    text = out.stdout + out.stderr
    if out.returncode:
        raise RuntimeError(f"sota [{name}] failed:\n{text[-3000:]}")
    stamps = [datetime.strptime(m.group(1), "%Y-%m-%d %H:%M:%S,%f") for m in _STAMP.finditer(text)]
    # Print k (k = 1, 2, ...) happens at the start of iteration k; iteration k learns when
    # (k + 1) * 1000 >= init_frames, so the intervals from print init_frames / 1000 - 1 on
    # (index init_frames / 1000 - 2) are the learning iterations.
    intervals = [(b - a).total_seconds() for a, b in zip(stamps, stamps[1:], strict=False)]
    learning = intervals[init_frames // SOTA_BATCH - 2 :]
    updates = [float(x) for x in _UPDATE.findall(text)]
    samples = [float(x) for x in _SAMPLE.findall(text)]
    collects = [float(x) for x in _COLLECT.findall(text)]
    return {
        "updates_per_s": 1000 / statistics.median(learning),
        "updates_per_s_incl_eval": 1000 * len(learning) / sum(learning),
        "update_ms": statistics.median(updates) if updates else None,
        "sample_ms": statistics.median(samples) if samples else None,
        "collect_s_per_1000": statistics.median(collects[init_frames // SOTA_BATCH - 1 :]) / 1000
        if collects
        else None,
        "wall_s": wall,
    }


def cleanrl_python(venv: Path) -> Path:
    """The Python of CleanRL's venv, made on first use (``python -m venv``, then pip); a venv
    whose install did not finish, or with other pins, is installed into again."""
    import torch

    pins = [*CLEANRL_PINS, f"torch=={torch.__version__.split('+')[0]}"]
    python, record = venv / "bin" / "python", venv / "installed_pins.txt"
    if record.is_file() and record.read_text().split() == pins:
        return python
    print(f"making CleanRL's venv {venv}: {' '.join(pins)}", flush=True)
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    out = subprocess.run(
        [str(python), "-m", "pip", "install", "-q", *pins], capture_output=True, text=True
    )
    if out.returncode:
        raise RuntimeError(
            f"pip could not install CleanRL's pins into {venv}:\n{out.stderr[-3000:]}"
        )
    record.write_text("\n".join(pins) + "\n")
    return python


def cleanrl_utils_dir(script: Path) -> Path:
    """The folder holding ``cleanrl_utils/`` (the script's own, or the repository root)."""
    for folder in (script.parent, script.parent.parent):
        if (folder / "cleanrl_utils" / "buffers.py").is_file():
            return folder
    raise SystemExit(
        f"--cleanrl {script}: no cleanrl_utils/buffers.py beside it or one level up; the script "
        "imports its ReplayBuffer from there (fetch it from the same CleanRL commit)."
    )


def run_cleanrl(
    script: Path,
    venv: Path,
    init_frames: int,
    learn_frames: int,
    threads: str = "1",
    cpu: int | None = None,
) -> dict:
    """Runs CleanRL's DDPG (``threads`` torch threads, CPU; on core ``cpu`` if given) and
    derives its learning-phase updates/s from the arrival times of its ``SPS:`` lines, one per
    100 steps (= 100 updates)."""
    python = cleanrl_python(venv)
    cmd = [
        str(python), str(script.resolve()),
        "--env-id", "HalfCheetah-v4",
        "--total-timesteps", str(init_frames + learn_frames),
        "--learning-starts", str(init_frames),
        "--policy-frequency", "1",
        "--batch-size", "256",
        "--no-cuda",
    ]  # fmt: skip
    env = {
        **os.environ,
        "OMP_NUM_THREADS": threads,
        "PYTHONUNBUFFERED": "1",
        "PYTHONPATH": str(cleanrl_utils_dir(script.resolve())),
    }
    stamps, tail = [], []
    with tempfile.TemporaryDirectory() as tmp:  # its runs/ (TensorBoard) go there
        t0 = time.perf_counter()
        proc = subprocess.Popen(
            cmd,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env=env,
            cwd=tmp,
            preexec_fn=pinned_to(cpu),
        )
        for line in proc.stdout:
            if CLEANRL_SPS.match(line):
                stamps.append(time.perf_counter())
            tail = [*tail[-40:], line]
        wall = time.perf_counter() - t0
    if proc.wait() or len(stamps) < 2:
        raise RuntimeError(f"cleanrl failed (rc {proc.returncode}):\n{''.join(tail)[-3000:]}")
    intervals = [b - a for a, b in zip(stamps, stamps[1:], strict=False)]
    return {
        "updates_per_s": 100 / statistics.median(intervals),
        "updates_per_s_mean": 100 * len(intervals) / sum(intervals),
        "intervals": len(intervals),
        "wall_s": wall,
        "stamps": stamps,  # time.perf_counter(): the system-wide monotonic clock on Linux
    }


def rate_within(cleanrl: dict, window: list[float], minimum: int = 10) -> float:
    """CleanRL's updates/s from its ``SPS:`` intervals that lie inside ``window``."""
    low, high = window
    inside = [
        b - a for a, b in zip(cleanrl["stamps"], cleanrl["stamps"][1:], strict=False)
        if low <= a and b <= high
    ]  # fmt: skip
    if len(inside) < minimum:
        raise RuntimeError(
            f"only {len(inside)} CleanRL intervals overlap the learning phase of ours beside it "
            f"(at least {minimum} needed): raise --learn-frames"
        )
    return 100 / statistics.median(inside)


def bench_eval(rounds: int, episodes: int = 10) -> dict:
    """Seconds per ``episodes``-episode evaluation (ours) and per ``1000 * episodes`` plain
    Gymnasium steps, interleaved; the ratio's median over rounds."""
    import gymnasium as gym
    import torch
    from hydra import compose, initialize_config_dir

    from torchrl_select.training.train import close, evaluate, setup

    overrides = [f"logger.eval_episodes={episodes}", "logger.backend=none", "threads=1"]
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=overrides)
    parts, _ = setup(cfg)
    raw = gym.make(cfg.env.name)
    raw.reset(seed=0)
    raw.action_space.seed(0)

    def ours() -> None:
        evaluate(parts.eval_env, parts.actor, episodes, cfg.env.max_episode_steps)

    def plain() -> None:
        for _ in range(cfg.env.max_episode_steps * episodes):
            _, _, terminated, truncated, _ = raw.step(raw.action_space.sample())
            if terminated or truncated:
                raw.reset()

    times: dict[str, list[float]] = {"ours": [], "plain": []}
    jobs = {"ours": ours, "plain": plain}
    ours(), plain()  # warm up
    for _ in range(rounds):
        for name in random.sample(list(jobs), 2):
            t0 = time.perf_counter()
            jobs[name]()
            times[name].append(time.perf_counter() - t0)
    close(parts)
    ratios = [a / b for a, b in zip(times["ours"], times["plain"], strict=True)]
    return {
        "ours_s": statistics.median(times["ours"]),
        "plain_s": statistics.median(times["plain"]),
        "ratio": statistics.median(ratios),
        "ratio_range": (min(ratios), max(ratios)),
        "threads": torch.get_num_threads(),
    }


def _ratio_line(label: str, ratios: list[float]) -> str:
    low, high = min(ratios), max(ratios)
    median = statistics.median(ratios)
    return f"{label}: {median:.2f}x (rounds: {low:.2f}-{high:.2f}, n={len(ratios)})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--init-frames", type=int, default=10_000)
    parser.add_argument("--learn-frames", type=int, default=10_000)
    parser.add_argument("--variants", nargs="*", default=["threads=1"], choices=list(OURS_VARIANTS))
    parser.add_argument("--sota", type=Path, default=None, help="path to sota ddpg.py")
    parser.add_argument(
        "--sota-variants", nargs="*", default=["1 thread + compile"], choices=list(SOTA_VARIANTS)
    )
    parser.add_argument(
        "--cleanrl", type=Path, default=None, help="CleanRL's ddpg_continuous_action.py"
    )
    parser.add_argument(
        "--cleanrl-venv", type=Path, default=Path("/tmp/cleanrl_venv"), help="its venv (made once)"
    )
    parser.add_argument(
        "--cleanrl-variants", nargs="*", default=["1 thread"], choices=list(CLEANRL_VARIANTS)
    )
    parser.add_argument("--rounds", type=int, default=1, help="interleaved rounds of every job")
    parser.add_argument(
        "--paired",
        action="store_true",
        help="run each variant of ours at the same time as CleanRL, one core each",
    )
    parser.add_argument("--eval", action="store_true", help="also time a 10-episode evaluation")
    parser.add_argument("--eval-rounds", type=int, default=11)
    parser.add_argument("--one", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one is not None:
        result = run_ours_once(json.loads(args.one), args.init_frames, args.learn_frames)
        print("RESULT " + json.dumps(result), flush=True)
        return

    if args.paired:
        rounds = run_paired(args)
        summarise_paired(args.variants, rounds)
        if args.eval:
            print_eval(bench_eval(args.eval_rounds))
        return
    jobs = [("ours", v) for v in args.variants]
    jobs += [("sota", v) for v in args.sota_variants] if args.sota is not None else []
    jobs += [("cleanrl", v) for v in args.cleanrl_variants] if args.cleanrl is not None else []
    rounds: list[dict] = []
    for number in range(args.rounds):
        order = jobs if number == 0 and args.rounds == 1 else random.sample(jobs, len(jobs))
        results = {}
        for who, variant in order:
            t = time.strftime("%H:%M:%S")
            print(f"[{t}] round {number + 1}/{args.rounds}, running {who}: {variant}", flush=True)
            if who == "ours":
                results[(who, variant)] = run_ours(variant, OURS_VARIANTS[variant], args)
            elif who == "sota":
                env_vars, extra = SOTA_VARIANTS[variant]
                results[(who, variant)] = run_sota(
                    variant, args.sota, env_vars, extra, args.init_frames, args.learn_frames
                )
            else:
                results[(who, variant)] = run_cleanrl(
                    args.cleanrl, args.cleanrl_venv, args.init_frames, args.learn_frames,
                    CLEANRL_VARIANTS[variant],
                )  # fmt: skip
            print(f"    {_shown(results[(who, variant)])}", flush=True)
        rounds.append(results)
    eval_result = bench_eval(args.eval_rounds) if args.eval else None
    summarise(jobs, rounds, eval_result)


def run_paired(args: argparse.Namespace) -> list[dict[str, tuple[dict, dict]]]:
    """Each round runs every variant of ours (shuffled) at the same time as a CleanRL run at
    1 thread, each pinned to its own core, the cores swapped from pair to pair. Both jobs of a
    pair see the same drift of a shared host, so their ratio does not carry it; one job at a
    time cannot tell a 5 % difference on a VM whose speed moves 20 % between minutes."""
    if args.cleanrl is None or args.sota is not None:
        raise SystemExit("--paired pairs ours with CleanRL: give --cleanrl, and no --sota")
    if len(os.sched_getaffinity(0)) < 2:
        raise SystemExit("--paired needs two cores, one per job of a pair")
    if any(overrides_threads(OURS_VARIANTS[v]) != "1" for v in args.variants):
        raise SystemExit("--paired runs each job on one core: use 1-thread variants only")
    cores = sorted(os.sched_getaffinity(0))[:2]
    cleanrl_python(args.cleanrl_venv)  # made before the first pair, not inside it
    rounds, pair = [], 0
    for number in range(args.rounds):
        results = {}
        for variant in random.sample(args.variants, len(args.variants)):
            ours_cpu, their_cpu = cores[pair % 2], cores[1 - pair % 2]
            pair += 1
            t = time.strftime("%H:%M:%S")
            print(
                f"[{t}] round {number + 1}/{args.rounds}, ours [{variant}] on core {ours_cpu} "
                f"beside cleanrl [1 thread] on core {their_cpu}",
                flush=True,
            )
            with ThreadPoolExecutor(2) as pool:
                # CleanRL starts learning sooner (its random phase is faster): its longer run
                # covers the whole learning phase of ours, which is where the two are compared.
                theirs = pool.submit(
                    run_cleanrl, args.cleanrl, args.cleanrl_venv, args.init_frames,
                    int(args.learn_frames * 1.4), "1", their_cpu,
                )  # fmt: skip
                ours = pool.submit(run_ours, variant, OURS_VARIANTS[variant], args, ours_cpu)
                mine, peer = ours.result(), theirs.result()
            peer["updates_per_s_beside"] = rate_within(peer, mine["learn_window"])
            results[variant] = (mine, peer)
            print(f"    ours {_shown(mine)}", flush=True)
            print(f"    cleanrl {_shown(peer)}", flush=True)
        rounds.append(results)
    return rounds


def summarise_paired(variants: list[str], rounds: list[dict[str, tuple[dict, dict]]]) -> None:
    """Prints, per variant of ours, the median rates and the median of the per-pair ratios
    (CleanRL's rate over the learning phase of ours beside it)."""
    print(
        f"\nupdates/s over the learning phase (collection included), HalfCheetah, batch 256; "
        f"each variant of ours run beside CleanRL at 1 thread, one core each; {len(rounds)} pair(s)"
    )
    for variant in variants:
        ours = [r[variant][0]["updates_per_s"] for r in rounds]
        theirs = [r[variant][1]["updates_per_s_beside"] for r in rounds]
        print(
            f"  ours {variant:22s} {statistics.median(ours):7.1f}   "
            f"cleanrl beside it {statistics.median(theirs):7.1f}"
        )
        print("  " + _ratio_line(f"ours [{variant}] / cleanrl beside it", _div(ours, theirs)))


def summarise(jobs: list[tuple[str, str]], rounds: list[dict], eval_result: dict | None) -> None:
    """Prints each job's median over rounds and the medians of the per-round ratios."""
    print(
        f"\nupdates/s over the learning phase (collection included), HalfCheetah, batch 256; "
        f"median over {len(rounds)} round(s)"
    )
    for job in jobs:
        runs = [r[job] for r in rounds]
        rate = statistics.median(r["updates_per_s"] for r in runs)
        last = runs[-1]
        who, variant = job
        if who == "ours":
            bare = statistics.median(r["bare_updates_per_s"] for r in runs)
            extra = (
                f"bare {bare:.1f}/s, ratio {rate / bare:.2f}, "
                f"frames/s {last['frames_per_s']:.1f}, split {last['split_s']}"
            )
        elif who == "sota":
            extra = f"update {last['update_ms']} ms, sample {last['sample_ms']} ms"
        else:
            extra = f"mean {last['updates_per_s_mean']:.1f}, {last['intervals']} intervals"
        print(f"  {who:4s} {variant:22s} {rate:7.1f}   {extra}")
    for who, variant in jobs:
        if who != "ours":
            continue
        ours = [r[(who, variant)]["updates_per_s"] for r in rounds]
        for peer in (v for w, v in jobs if w == "cleanrl"):
            theirs = [r[("cleanrl", peer)]["updates_per_s"] for r in rounds]
            print("  " + _ratio_line(f"ours [{variant}] / cleanrl [{peer}]", _div(ours, theirs)))
        if any(w == "sota" for w, _ in jobs):
            best = [
                max(v["updates_per_s"] for (w, _), v in r.items() if w == "sota") for r in rounds
            ]
            print("  " + _ratio_line(f"ours [{variant}] / best sota", _div(ours, best)))
    if eval_result is not None:
        print_eval(eval_result)


def print_eval(e: dict) -> None:
    low, high = e["ratio_range"]
    print(
        f"\nevaluation, HalfCheetah-v5, 10 episodes: ours {e['ours_s']:.3f} s, plain gymnasium "
        f"10,000 steps {e['plain_s']:.3f} s; ours / plain {e['ratio']:.2f}x "
        f"(rounds: {low:.2f}-{high:.2f}; target <= 1.5x)"
    )


def _shown(result: dict) -> str:
    """A job's figures as one JSON line, without CleanRL's per-line time stamps."""
    return json.dumps({k: v for k, v in result.items() if k != "stamps"})


def _div(a: list[float], b: list[float]) -> list[float]:
    return [x / y for x, y in zip(a, b, strict=True)]


if __name__ == "__main__":
    main()
