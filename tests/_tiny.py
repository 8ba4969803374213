"""What several test files share: the repository's config, composed in-process, and a tiny run."""

from __future__ import annotations

from pathlib import Path

from hydra import compose as hydra_compose
from hydra import initialize_config_dir
from omegaconf import DictConfig

ROOT = Path(__file__).resolve().parent.parent
CONF = ROOT / "conf"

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
