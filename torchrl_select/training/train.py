"""Training, top to bottom: setup → loop (collect → extend → sample → update → evaluate) → finish.

Not TorchRL's ``DDPGTrainer``: it owns the loop through hooks and has no place for what this
project records (the sampled batches' selection key, a noise-free evaluation on the frame
axis). Its parts are the ones used here, so the explicit loop loses nothing.
"""

from __future__ import annotations

import logging
import sys
import time
import uuid
from collections import deque
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl._utils import timeit
from torchrl.checkpoint import StopOnSignal
from torchrl.data.replay_buffers.samplers import Sampler
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type
from tqdm import tqdm

from torchrl_select import rundir
from torchrl_select.training.config import AUTO_RESUME, validate
from torchrl_select.training.parts import Parts, build, record_key, resolve_device, stored_keys
from torchrl_select.training.records import (
    BatchRewardWriter,
    Progress,
    log_attempt,
    make_logger,
    plot_curve,
    write_finished,
    write_run_record,
)
from torchrl_select.training.resume import (
    ResumePoint,
    RunCheckpoints,
    RunLock,
    checkpoint_dir,
    clear_stale,
    find_resume,
    finished_progress,
    resume_config,
    truncate_metrics,
)
from torchrl_select.training.slurm import stop_signals
from torchrl_select.training.video import write_policy_video

log = logging.getLogger(__name__)


def train(
    cfg: DictConfig,
    run_dir: str | Path,
    *,
    overrides: Sequence[str] | None = None,
    config_name: str = "config",
) -> Progress:
    """Trains per ``cfg`` in ``run_dir`` and writes its files, holding its lock; returns the
    final :class:`Progress`.

    ``resume=<run dir>`` continues that run in place; ``resume=auto`` continues ``run_dir``
    if it holds a checkpoint (:mod:`~torchrl_select.training.resume`). A finished run with
    nothing to extend is left as it is. ``overrides`` (of the primary config ``config_name``)
    are what ``cfg`` was composed from, which ``run.json`` records for a resume: Hydra's under
    the app, else ``None`` (a config built in code, which a resume compares instead).

    Raises:
        ResumeError: the run cannot be resumed as asked, or another process writes it.
    """
    start = time.perf_counter()
    if overrides is None and HydraConfig.initialized():
        overrides = list(HydraConfig.get().overrides.task)
        config_name = HydraConfig.get().job.config_name
    if cfg.resume and cfg.resume != AUTO_RESUME:
        run_dir = cfg.resume  # continue that run in place
    else:
        Path(run_dir).mkdir(parents=True, exist_ok=True)
    with RunLock(run_dir):
        cfg, point = _resumed(cfg, Path(run_dir), overrides, config_name)
        done = finished_progress(run_dir) if cfg.resume else None
        if done is not None and done.frames >= cfg.collector.total_frames:
            print(
                f"{run_dir} is finished at {done.frames:,} frames: nothing to extend (raise "
                "collector.total_frames to extend it); its records are left as they are.",
                file=sys.stderr,
            )
            return done
        choices = None if overrides is None else (config_name, overrides)
        record = (
            {"id": uuid.uuid4().hex, "choices": choices} if point is None else {"id": point.run_id}
        )
        with StopOnSignal(stop_signals()) as stop:
            parts, device = setup(cfg)
            progress = run(cfg, parts, device, run_dir, stop=stop, point=point, record=record)
            close(parts)
        if progress.stopped_by is not None:
            log_attempt(run_dir, "stopped", progress.frames, signal=progress.stopped_by)
            return progress
        _finish(cfg, parts, progress, Path(run_dir), time.perf_counter() - start)
    return progress


def _resumed(
    cfg: DictConfig, run_dir: Path, overrides: Sequence[str] | None, config_name: str
) -> tuple[DictConfig, ResumePoint | None]:
    """The config to run and the checkpoint to continue from (``None``: a fresh start); under
    the run's lock, so what a cut-off save left is cleared first."""
    if not cfg.resume:
        return cfg, None
    clear_stale(checkpoint_dir(run_dir))
    if cfg.resume == AUTO_RESUME:
        done = finished_progress(run_dir)
        finished = done is not None and done.frames >= cfg.collector.total_frames
        point = None if finished else find_resume(run_dir, required=False)
        cfg = cfg.copy()
        cfg.resume = str(run_dir) if finished or point is not None else None
        if cfg.resume is None:
            truncate_metrics(run_dir, 0)  # rows an earlier, uncheckpointed attempt logged
    else:
        point = find_resume(run_dir)
    if point is None:
        return cfg, None
    return resume_config(cfg, point, overrides, config_name), point


def setup(cfg: DictConfig) -> tuple[Parts, torch.device]:
    """Validates ``cfg``, sets threads and seeds, and builds the run's parts."""
    validate(cfg)
    torch.set_num_threads(cfg.threads)
    torch.set_flush_denormal(cfg.flush_denormal)
    torch.manual_seed(cfg.seed)
    np.random.seed(cfg.seed)
    device = resolve_device(cfg.device)
    return build(cfg, device), device


def run(
    cfg: DictConfig,
    parts: Parts,
    device: torch.device,
    run_dir: str | Path,
    stop: StopOnSignal | None = None,
    point: ResumePoint | None = None,
    record: dict | None = None,
) -> Progress:
    """The loop proper: collect, store, learn, evaluate, log — until ``collector.total_frames``;
    returns the :class:`Progress` (its ``timings`` cover this process's learning phase).

    Once ``stop`` has seen a signal (:func:`~torchrl_select.training.slurm.stop_signals`), the
    loop checkpoints and returns after the batch. ``point`` is the checkpoint a resume continues
    from; ``record`` a fresh run's ``id`` and ``choices`` for ``run.json``, a resumed run's
    ``id`` (:func:`train`).
    """
    run_dir, c, rb = Path(run_dir), cfg.collector, parts.replay_buffer
    logger = make_logger(cfg, run_dir, point)
    record = record or {"id": None, "choices": None}
    checkpoints = RunCheckpoints(cfg, parts, logger, run_dir, point, record["id"])
    restored = checkpoints.restore()  # None unless cfg.resume
    progress = restored or Progress()
    log_attempt(run_dir, "start" if restored is None else "resume", progress.frames)
    if restored is None:  # a resume keeps the record of the run's start
        write_run_record(run_dir, cfg, record["choices"], record["id"])
    key, per_record = record_key(rb.sampler), batches_per_record(rb.sampler)
    batch_log = BatchRewardWriter(
        run_dir, cfg.optim.batch_size, key=key, append=restored is not None
    )
    updates = int(c.frames_per_batch * cfg.optim.utd_ratio)
    bar_off = not cfg.logger.progress_bar
    bar = tqdm(total=c.total_frames, initial=progress.frames, disable=bar_off, unit="frame")
    keep = stored_keys(parts)  # leaner rows: faster sampling, less memory
    last_batches: deque[TensorDictBase] = deque()
    timeit.erase()
    collector = iter(parts.collector)
    while progress.frames < c.total_frames:
        tick = time.perf_counter()
        with timeit("collect"):
            data = next(collector)
        parts.noise.step(data.numel())  # anneal the exploration noise, stepped by name
        with timeit("extend"):
            rb.extend(data.select(*keep, strict=False).reshape(-1))
        progress.frames += data.numel()
        metrics = _episode_metrics(data)
        learning = progress.frames >= c.init_random_frames  # as config.CollectorConfig says
        if learning:  # the learner keeps its own schedule (e.g. TD3's delay)
            names, total = None, None
            last_batches = deque(maxlen=per_record)  # this batch's last updates, for the record
            for _ in range(updates):
                with timeit("sample"):
                    batch = rb.sample().to(device)
                last_batches.append(batch)
                with timeit("update"):
                    losses = parts.learner.update(batch)
                if names is None:
                    names = [k for k in losses.keys(include_nested=False) if k.startswith("loss_")]
                    total = torch.zeros(len(names))
                total += torch.stack([losses[k] for k in names]).cpu()
            means = (total / updates).tolist()
            metrics.update({f"train/{k}": v for k, v in zip(names, means, strict=True)})
            progress.updates += updates
            progress.timings.add_iteration(
                time.perf_counter() - tick, frames=data.numel(), updates=updates
            )
        eval_due = progress.frames // cfg.logger.eval_iter > progress.evals  # passed eval_iter
        if eval_due or progress.frames >= c.total_frames:
            metrics["eval/reward"] = _evaluate(cfg, parts, progress)
            # Before learning starts, draw what the sampler would hand out now.
            recorded = list(last_batches) or [rb.sample() for _ in range(per_record)]
            batch_log.write_batches(progress.frames, recorded)
        splits = timeit.todict(percall=False)  # this iteration's, reset after
        timeit.erase()
        metrics.update({f"time/{k}": v for k, v in splits.items()})
        if learning:
            progress.timings.add_splits(splits)
            metrics["time/updates_per_s"] = progress.timings.updates_per_s
            metrics["time/frames_per_s"] = progress.timings.frames_per_s
        last = f"{progress.eval_returns[-1]:.1f}" if progress.eval_returns else "-"
        bar.set_postfix(upd_s=f"{progress.timings.updates_per_s:.0f}", eval=last, refresh=False)
        if logger is not None:
            for name, value in metrics.items():
                logger.log_scalar(name, value, step=progress.frames)
        bar.update(data.numel())
        checkpoints.save(progress, force=stop is not None and stop.requested)
        if stop is not None and stop.requested:
            progress.stopped_by = stop.signal_name
            break
    bar.close()
    if progress.stopped_by is None and cfg.checkpoint_every > 0:
        checkpoints.save(progress, force=True)  # the final state: extend or render it
    if logger is not None:
        logger.close()  # W&B ends its run, TensorBoard flushes its events: a resume reopens them
    return progress


def _episode_metrics(data: TensorDictBase) -> dict[str, float]:
    done = data["next", "done"].squeeze(-1)
    if not done.any():
        return {}
    return {
        "train/episode_reward": data["next", "episode_reward"][done].mean().item(),
        "train/episode_length": data["next", "step_count"][done].float().mean().item(),
    }


def _evaluate(cfg: DictConfig, parts: Parts, progress: Progress) -> float:
    """Runs the noise-free evaluation and adds it to ``progress``."""
    with timeit("eval"):
        eval_return = evaluate(
            parts.eval_env, parts.actor, cfg.logger.eval_episodes, cfg.env.max_episode_steps
        )
    progress.evals = progress.frames // cfg.logger.eval_iter
    progress.eval_frames.append(progress.frames)
    progress.eval_returns.append(eval_return)
    log.info("frame %s: eval return %.2f", f"{progress.frames:,}", eval_return)
    return eval_return


def evaluate(env: EnvBase, actor: TensorDictModuleBase, episodes: int, max_steps: int) -> float:
    """Mean undiscounted return of ``episodes`` episodes (at most ``max_steps`` each) of the
    noise-free ``actor`` on the evaluation ``env``.

    A batched ``env`` (``make_eval_env(..., num_envs=E)``; the run's has ``E =
    logger.eval_episodes``) runs E episodes side by side, one actor call per step for all;
    each env's first episode counts (one that ends early is reset and stepped on, uncounted).
    An unbatched env runs the episodes one after another. ``env.step_mdp`` is the env's cached
    form of ``step_mdp``: the same next step, with less work per call."""
    returns: list[float] = []
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        while len(returns) < episodes:
            td = env.reset()
            rewards, counting = [], None
            for _ in range(max_steps):
                td = env.step(actor(td))
                done = td["next", "done"]
                counting = torch.ones_like(done) if counting is None else counting
                rewards.append(torch.where(counting, td["next", "reward"], 0.0))
                counting = counting & ~done
                if not counting.any():
                    break
                td = env.maybe_reset(env.step_mdp(td))  # resets only the envs that ended
            returns += torch.stack(rewards).sum(0).reshape(-1).tolist()
    return sum(returns[:episodes]) / episodes


def batches_per_record(sampler: Sampler) -> int:
    """Batches per ``batch_rewards.csv`` record: a sampler's whole cycle (its ``period``, as
    an alternating sampler has; one batch would always be the same phase), else one."""
    return int(getattr(sampler, "period", 1))


def _finish(cfg: DictConfig, parts: Parts, progress: Progress, run_dir: Path, wall: float) -> None:
    """The end of a completed run: its curve, its video, then ``finished.json``, last."""
    if cfg.logger.plot and progress.eval_frames:
        what = rundir.describe(OmegaConf.to_container(cfg, resolve=True))  # as run.json
        title = f"{what['env']} · {what['arm']} · seed {what['seed']}"
        plot_curve(run_dir, progress.eval_frames, progress.eval_returns, title)
    if cfg.logger.video:
        write_policy_video(cfg, parts.actor, run_dir)  # logs, never raises
    log_attempt(run_dir, "finished", progress.frames, wall_time_s=round(wall, 3))
    write_finished(run_dir, progress.frames, progress.updates, wall)


def close(parts: Parts) -> None:
    """Shuts the collector down and closes both environments."""
    parts.collector.shutdown()
    for env in (parts.env, parts.eval_env):
        if not env.is_closed:
            env.close()
