"""What several test files share: the repository's config, composed in-process, the tiny-run
configs, and reading a run's metrics."""

from __future__ import annotations

import os
from pathlib import Path

from hydra import compose as hydra_compose
from hydra import initialize_config_dir
from omegaconf import DictConfig

ROOT = Path(__file__).resolve().parent.parent
CONF = ROOT / "conf"
SCRIPT = ROOT / "examples" / "ddpg_halfcheetah.py"
ENV = {**os.environ, "OMP_NUM_THREADS": "1"}  # for the scripts run as subprocesses

# A run of seconds: Pendulum, 200 random frames, then 200 frames of updates, one eval episode.
TINY_PENDULUM = [
    "env=pendulum",
    "collector.total_frames=400",
    "collector.init_random_frames=200",
    "collector.frames_per_batch=100",
    "replay_buffer.size=1000",
    "optim.batch_size=32",
    "logger.eval_iter=200",
    "logger.eval_episodes=1",
    "logger.progress_bar=false",
    "logger.plot=false",
]


def compose(overrides: list[str], *, hydra: bool = False) -> DictConfig:
    """``conf/config.yaml`` with ``overrides``, as the scripts would see it."""
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return hydra_compose("config", overrides=overrides, return_hydra_config=hydra)


# The tiny run with checkpoints: batches of 200 frames, so every batch boundary is an episode
# boundary of Pendulum (200 steps) and a resume is exact; TINY runs to 1000, SMALL to 400.
TINY = [
    *(o for o in TINY_PENDULUM if not o.startswith(("collector.", "replay_buffer."))),
    "collector.total_frames=1000",
    "collector.init_random_frames=200",
    "collector.frames_per_batch=200",
    "replay_buffer.size=2000",
    "checkpoint_every=400",
]
SMALL = [*(o for o in TINY if not o.startswith(("collector.total", "checkpoint"))),
         "collector.total_frames=400", "checkpoint_every=200"]  # fmt: skip


def metrics(run_dir: Path) -> dict[str, list[tuple[int, float]]]:
    """Every metric of a run but the wall-clock timings, as ``(step, value)`` rows."""
    scalars = run_dir / "metrics" / "scalars"
    out = {}
    for path in sorted(scalars.rglob("*.csv")):
        name = path.relative_to(scalars).with_suffix("").as_posix()
        if not name.startswith("time/"):  # wall-clock timings differ between any two runs
            rows = [line.split(",") for line in path.read_text().splitlines()]
            out[name] = [(int(s), float(v)) for s, v in rows]
    return out
