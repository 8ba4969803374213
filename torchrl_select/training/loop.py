"""The training loop: collect → extend → sample → update, evaluate every ``logger.eval_iter``.

Why not TorchRL's config-driven ``DDPGTrainer`` (``torchrl.trainers.algorithms``)? We weighed
it: it would own the loop through hooks (replay-buffer, UTD, target-update, logging hooks),
takes one optimizer with gradient clipping on by default, logs on its own cadence and has no
place for the two things this project is about — recording the sampled batch's rewards
and a noise-free evaluation on the frame axis — without writing custom hooks that a reader
must chase across files. Its components are the same TorchRL parts used here (``Collector``,
``TensorDictReplayBuffer``, ``DDPGLoss``, ``SoftUpdate``, loggers), so the explicit loop
below loses nothing and reads top to bottom in the order it runs; it also let us measure
and remove per-update overhead (benchmarks/bench_training.py).
"""

from __future__ import annotations

import json
import logging
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf
from tensordict import TensorDictBase
from torchrl._utils import timeit
from torchrl.checkpoint import StopOnSignal
from torchrl.data.replay_buffers.samplers import Sampler
from tqdm import tqdm

from torchrl_select import rundir
from torchrl_select.training.build import Parts, build, instantiate_groups, resolve_device
from torchrl_select.training.checkpoint import (
    AUTO_RESUME,
    RunCheckpoints,
    auto_resume_decision,
    resume_run_config,
    set_aside_unverified,
    truncate_metrics,
)
from torchrl_select.training.evaluation import evaluate
from torchrl_select.training.records import (
    FINISHED_FILE,
    BatchRewardWriter,
    log_attempt,
    make_logger,
    plot_curve,
    write_finished,
    write_run_record,
)
from torchrl_select.training.schema import validate
from torchrl_select.training.submitit_job import stop_signals
from torchrl_select.training.video import write_policy_video

REWARD_KEY = ("next", "reward")
log = logging.getLogger(__name__)


@dataclass
class Progress:
    """Counters of a run (and, later, of a checkpoint)."""

    frames: int = 0
    updates: int = 0
    evals: int = 0
    eval_frames: list[int] = field(default_factory=list)
    eval_returns: list[float] = field(default_factory=list)
    learn_time_s: float = 0.0  # wall time of the learning phase, evaluation excluded
    learn_frames: int = 0
    split: dict[str, float] = field(default_factory=dict)  # seconds per timeit split
    stopped_by: str | None = None  # signal that stopped the run after a checkpoint
    iteration_s: list[float] = field(default_factory=list)  # per learning iteration, no eval

    @property
    def updates_per_s(self) -> float:
        """Optimizer steps per wall-clock second of the learning phase, collection included."""
        return self.updates / self.learn_time_s if self.learn_time_s else 0.0


def setup(cfg: DictConfig) -> tuple[Parts, torch.device]:
    """Validates ``cfg``, sets threads and seeds, and builds the run's parts."""
    validate(cfg)
    torch.set_num_threads(cfg.threads)
    torch.set_flush_denormal(cfg.flush_denormal)
    torch.manual_seed(cfg.seed)
    np.random.seed(cfg.seed)
    device = resolve_device(cfg.device)
    builders = instantiate_groups(cfg)  # fails fast: before any env exists
    return build(cfg, builders, device), device


def stored_keys(parts: Parts) -> list:
    """Keys kept in the replay buffer: what the loss reads, what the sampler selects on (its
    ``selection_key``, if it has one) and the reward (recorded in ``batch_rewards.csv``)."""
    keys = [k if isinstance(k, str) else tuple(k) for k in parts.learner.loss_module.in_keys]
    selection_key = getattr(parts.replay_buffer.sampler, "selection_key", None)
    if selection_key is not None:
        keys.append(selection_key)
    return [*keys, REWARD_KEY]


def _episode_metrics(data: TensorDictBase) -> dict[str, float]:
    done = data["next", "done"].squeeze(-1)
    if not done.any():
        return {}
    return {
        "train/episode_reward": data["next", "episode_reward"][done].mean().item(),
        "train/episode_length": data["next", "step_count"][done].float().mean().item(),
    }


def batches_per_record(sampler: Sampler) -> int:
    """How many consecutive batches one ``batch_rewards.csv`` record holds: a whole cycle.

    A sampler with a pattern (:class:`~torchrl_select.IntervalSampler` alternates selected and
    uniform batches) says how many batches one cycle holds in its ``period``; one batch would
    always come from the same phase. Samplers without one (TorchRL's): one batch.
    """
    return int(getattr(sampler, "period", 1))


def _learn(
    parts: Parts,
    num_updates: int,
    device: torch.device,
    *,
    done: int = 0,
    delay: int = 1,
    keep_last: int = 1,
) -> tuple[dict, list[TensorDictBase]]:
    """``num_updates`` sample+update steps; returns the mean losses and the last ``keep_last``
    batches, in the order drawn.

    The actor and the targets move on every ``delay``-th update, counting the ``done`` before.
    """
    keys, acc = None, None
    last_batches: deque[TensorDictBase] = deque(maxlen=keep_last)
    for i in range(num_updates):
        with timeit("sample"):
            batch = parts.replay_buffer.sample().to(device)
        last_batches.append(batch)
        with timeit("update"):
            losses = parts.learner.update(batch, update_actor=(done + i + 1) % delay == 0)
        if keys is None:
            keys = [k for k in losses.keys(include_nested=False) if k.startswith("loss_")]
            acc = torch.zeros(len(keys))
        acc += torch.stack([losses[k] for k in keys]).cpu()
    means = (acc / num_updates).tolist()
    return {f"train/{k}": v for k, v in zip(keys, means, strict=True)}, list(last_batches)


def train(cfg: DictConfig, run_dir: str | Path) -> Progress:
    """Trains per ``cfg`` and writes the run directory's files (see ``records``).

    Args:
        cfg: the composed config (``conf/config.yaml``).
        run_dir: the Hydra run directory.

    Returns:
        The final :class:`Progress`.
    """
    start = time.perf_counter()
    if cfg.resume == AUTO_RESUME:
        decision = auto_resume_decision(run_dir, cfg.collector.total_frames)
        if decision == "finished":
            log.info("resume=auto: %s is finished; nothing to do.", run_dir)
            return _finished_progress(run_dir)
        if decision == "fresh":
            set_aside_unverified(run_dir)  # checkpoints that fail verification: kept, not used
            truncate_metrics(run_dir, 0)  # rows an earlier, uncheckpointed attempt logged
        cfg = cfg.copy()
        cfg.resume = str(run_dir) if decision == "resume" else None
    if cfg.resume:  # continue that run in place, with its saved config
        cfg = resume_run_config(cfg)
        run_dir = cfg.resume
    # SIGTERM, Ctrl-C, USR2 (submitit's time-limit signal): finish the batch, checkpoint, return
    with StopOnSignal(stop_signals()) as stop:
        parts, device = setup(cfg)
        progress = run(cfg, parts, device, run_dir, stop=stop)
        close(parts)
    if progress.stopped_by is not None:
        log_attempt(run_dir, "stopped", progress.frames, signal=progress.stopped_by)
        return progress
    if cfg.logger.plot and progress.eval_frames:
        arm = rundir.arm_name(OmegaConf.to_container(cfg.sampler, resolve=True))  # as run.json
        title = f"{cfg.env.name} · {arm} · seed {cfg.seed}"
        plot_curve(run_dir, progress.eval_frames, progress.eval_returns, title)
    if cfg.logger.video:
        write_policy_video(cfg, parts.actor, run_dir)  # logs, never raises
    wall_time_s = time.perf_counter() - start
    log_attempt(run_dir, "finished", progress.frames, wall_time_s=round(wall_time_s, 3))
    write_finished(run_dir, progress.frames, progress.updates, wall_time_s)
    return progress


def _finished_progress(run_dir: str | Path) -> Progress:
    done = json.loads((Path(run_dir) / FINISHED_FILE).read_text())
    return Progress(frames=done["frames"], updates=done["updates"])


def close(parts: Parts) -> None:
    """Shuts the collector down and closes both environments."""
    parts.collector.shutdown()
    for env in (parts.env, parts.eval_env):
        if not env.is_closed:
            env.close()


def run(
    cfg: DictConfig,
    parts: Parts,
    device: torch.device,
    run_dir: str | Path,
    stop: StopOnSignal | None = None,
) -> Progress:
    """The loop proper: collect, store, learn, evaluate, log — until ``collector.total_frames``.

    Args:
        cfg: the validated config.
        parts: the output of :func:`setup`.
        device: device of the networks.
        run_dir: where metrics, ``batch_rewards.csv`` and ``checkpoints/`` go.
        stop: when it has seen a signal, the loop checkpoints and returns after the batch.

    Returns:
        The final :class:`Progress` (``learn_time_s`` and ``split`` cover the learning phase).
    """
    run_dir = Path(run_dir)
    logger = make_logger(cfg.logger, run_dir, cfg)
    progress = Progress()
    checkpoints = RunCheckpoints(cfg, parts, progress, logger, run_dir)
    resumed = checkpoints.restore()  # no-op unless cfg.resume
    log_attempt(run_dir, "resume" if resumed else "start", progress.frames)
    if not resumed:
        write_run_record(run_dir, cfg)  # a resume keeps the record of the run's start
    batch_log = BatchRewardWriter(run_dir, cfg.optim.batch_size, append=resumed)
    c = cfg.collector
    updates_per_batch = int(c.frames_per_batch * cfg.optim.utd_ratio)
    bar = tqdm(
        total=c.total_frames,
        initial=progress.frames,
        disable=not cfg.logger.progress_bar,
        unit="frame",
    )
    keep = stored_keys(parts)  # leaner rows: faster sampling, less memory
    record_batches = batches_per_record(parts.replay_buffer.sampler)
    last_batches: list[TensorDictBase] = []
    timeit.erase()

    collector_iter = iter(parts.collector)
    while progress.frames < c.total_frames:
        learning = False  # does this iteration update the networks?
        tick = time.perf_counter()
        with timeit("collect"):
            data = next(collector_iter)
        parts.noise.step(data.numel())  # anneal the exploration noise, stepped by name
        with timeit("extend"):
            parts.replay_buffer.extend(data.select(*keep, strict=False).reshape(-1))
        progress.frames += data.numel()
        metrics = _episode_metrics(data)

        if progress.frames >= c.init_random_frames:
            learning = True
            loss_metrics, last_batches = _learn(
                parts,
                updates_per_batch,
                device,
                done=progress.updates,
                delay=cfg.optim.policy_update_delay,
                keep_last=record_batches,
            )
            progress.updates += updates_per_batch
            metrics.update(loss_metrics)
        if learning:
            progress.iteration_s.append(time.perf_counter() - tick)
            progress.learn_time_s += progress.iteration_s[-1]
            progress.learn_frames += data.numel()

        if progress.frames // cfg.logger.eval_iter > progress.evals or (
            progress.frames >= c.total_frames
        ):
            with timeit("eval"):
                eval_return = evaluate(
                    parts.eval_env, parts.actor, cfg.logger.eval_episodes, cfg.env.max_episode_steps
                )
            progress.evals = progress.frames // cfg.logger.eval_iter
            progress.eval_frames.append(progress.frames)
            progress.eval_returns.append(eval_return)
            metrics["eval/reward"] = eval_return
            # Before learning starts, draw what the sampler would hand out now.
            recorded = last_batches or [parts.replay_buffer.sample() for _ in range(record_batches)]
            for batch in recorded:
                batch_log.write(progress.frames, batch[REWARD_KEY])

        splits = timeit.todict(percall=False)
        timeit.erase()
        metrics.update({f"time/{k}": v for k, v in splits.items()})
        if learning:
            for k, v in splits.items():
                progress.split[k] = progress.split.get(k, 0.0) + v
            metrics["time/updates_per_s"] = progress.updates_per_s
            metrics["time/frames_per_s"] = progress.learn_frames / progress.learn_time_s
        bar.set_postfix(
            upd_s=f"{progress.updates_per_s:.0f}",
            eval=f"{progress.eval_returns[-1]:.1f}" if progress.eval_returns else "-",
            refresh=False,
        )
        if logger is not None:
            for name, value in metrics.items():
                logger.log_scalar(name, value, step=progress.frames)
        bar.update(data.numel())
        checkpoints.save(progress.frames, force=stop is not None and stop.requested)
        if stop is not None and stop.requested:
            progress.stopped_by = stop.signal_name
            break
    bar.close()
    if progress.stopped_by is None and cfg.checkpoint_every > 0:
        checkpoints.save(progress.frames, force=True)  # the final state: extend or render it
    if logger is not None:
        logger.close()  # W&B ends its run, TensorBoard flushes its events: a resume reopens them
    return progress
