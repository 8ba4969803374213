"""What a run leaves in its directory (the contract the analysis code reads).

* ``metrics/scalars/<name>.csv`` — TorchRL's ``CSVLogger(exp_name="metrics")``, ``step,value``
  lines, the step being the collected frame count (other backends write elsewhere);
* ``batch_rewards.csv`` — ``frame,r0,...,r{N-1}``: |reward| of the batches drawn just before each
  evaluation, one row per batch (the last batch, or the last whole cycle of an
  ``IntervalSampler``: see ``loop.batches_per_record``);
* ``learning_curve.png`` — eval return against frames;
* ``attempts.jsonl`` — one JSON line per start, resume and end of the run (UTC time, host,
  process, frame, and how it ended), so a study can list every job's starts and resumes;
* ``finished.json`` — written last, only by a completed run.
"""

from __future__ import annotations

import csv
import json
import os
import platform
import subprocess
from collections.abc import Sequence
from datetime import datetime, timezone
from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf
from torchrl.record.loggers import Logger, get_logger

METRICS_EXP_NAME = "metrics"
BATCH_REWARDS_FILE = "batch_rewards.csv"
FINISHED_FILE = "finished.json"
ATTEMPTS_FILE = "attempts.jsonl"
CURVE_FILE = "learning_curve.png"


def make_logger(logger_cfg: DictConfig, run_dir: str | Path, cfg: DictConfig) -> Logger | None:
    """TorchRL logger for ``logger.backend``: ``csv``, ``tensorboard``, ``wandb``; ``none``: none.

    Args:
        logger_cfg: the ``logger`` config node.
        run_dir: the Hydra run directory.
        cfg: the whole config (sent to wandb).

    Returns:
        The logger, or ``None``.
    """
    backend = logger_cfg.backend
    if backend in (None, "", "none"):
        return None
    wandb_kwargs = {
        "project": logger_cfg.project_name,
        "mode": logger_cfg.mode,
        "config": OmegaConf.to_container(cfg, resolve=True),
        "name": logger_cfg.exp_name,
    }
    try:
        return get_logger(
            backend,
            logger_name=str(run_dir),
            experiment_name=METRICS_EXP_NAME,
            wandb_kwargs=wandb_kwargs,
        )
    except ImportError as err:
        raise ValueError(f"Config key 'logger.backend={backend}' needs a package: {err}") from err


class BatchRewardWriter:
    """Appends ``frame,r0,...,r{N-1}`` rows (|reward| of one batch each) to ``batch_rewards.csv``.

    Args:
        run_dir: the run directory.
        batch_size: N, the number of values per row.
        append: keep an existing file (a resumed run). Defaults to ``False``.
    """

    def __init__(self, run_dir: str | Path, batch_size: int, *, append: bool = False) -> None:
        self.path = Path(run_dir) / BATCH_REWARDS_FILE
        self.batch_size = batch_size
        if append and self.path.is_file():
            return
        with self.path.open("w", newline="") as f:
            csv.writer(f).writerow(["frame", *(f"r{i}" for i in range(batch_size))])

    def write(self, frame: int, rewards: torch.Tensor) -> None:
        """Writes one row: ``frame`` and the N absolute values of ``rewards`` (any shape)."""
        values = rewards.detach().abs().reshape(-1).tolist()
        if len(values) != self.batch_size:
            raise ValueError(f"expected {self.batch_size} rewards, got {len(values)}")
        with self.path.open("a", newline="") as f:
            csv.writer(f).writerow([frame, *(f"{v:.6g}" for v in values)])


def plot_curve(
    run_dir: str | Path, frames: Sequence[int], returns: Sequence[float], title: str
) -> Path:
    """Saves the eval-return curve as ``learning_curve.png`` and returns its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(frames, returns, marker="o", markersize=3)
    ax.set_xlabel("collected frames")
    ax.set_ylabel("eval return (mean of noise-free episodes)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    path = Path(run_dir) / CURVE_FILE
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def write_finished(run_dir: str | Path, frames: int, updates: int, wall_time_s: float) -> Path:
    """Writes ``finished.json``; call it as the very last step of a completed run."""
    path = Path(run_dir) / FINISHED_FILE
    payload = {"frames": frames, "updates": updates, "wall_time_s": round(wall_time_s, 3)}
    path.write_text(json.dumps(payload) + "\n")
    return path


def code_commit() -> str | None:
    """The git commit of this package's checkout (with ``+dirty`` when edited), else ``None``."""
    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True, text=True
        )
        dirty = subprocess.run(
            ["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no", "."],
            capture_output=True,
            text=True,
        )
    except OSError:  # no git on this machine
        return None
    if head.returncode != 0:  # an installed wheel, not a checkout
        return None
    return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")


def log_attempt(run_dir: str | Path, event: str, frame: int, **details: object) -> Path:
    """Appends one line to ``attempts.jsonl``: ``event`` (``start``, ``resume``, ``stopped``,
    ``finished``) at collected ``frame``, with the UTC time, host, process id and the git
    commit of the training code.

    Examples:
        >>> import json, tempfile
        >>> path = log_attempt(tempfile.mkdtemp(), "start", 0)
        >>> sorted(json.loads(path.read_text()))
        ['code', 'event', 'frame', 'host', 'pid', 'time']
    """
    path = Path(run_dir) / ATTEMPTS_FILE
    line = {
        "time": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "event": event,
        "frame": frame,
        "host": platform.node(),
        "pid": os.getpid(),
        "code": code_commit(),
        **details,
    }
    with path.open("a") as f:
        f.write(json.dumps(line) + "\n")
    return path
