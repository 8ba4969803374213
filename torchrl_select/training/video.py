"""A video of the trained, noise-free policy (``logger.video=true``): ``video.mp4`` and
``video_strip.png``, rendered with Gymnasium and written with imageio (TorchRL's mp4 path needs
torchcodec). MuJoCo renders headless through OSMesa or EGL (``MUJOCO_GL``)."""

from __future__ import annotations

import importlib
import logging
import os
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig
from tensordict.nn import TensorDictModuleBase
from torchrl.envs import Compose, DoubleToFloat, StepCounter, TransformedEnv
from torchrl.envs.libs.gym import GymEnv, set_gym_backend
from torchrl.envs.utils import ExplorationType, set_exploration_type

from torchrl_select import rundir

log = logging.getLogger(__name__)

VIDEO_FILE, STRIP_FILE = rundir.VIDEO, rundir.VIDEO_STRIP
VIDEO_SEED_OFFSET = 20_000  # the clip's episode is seeded apart from training and evaluation
INSTALL_HINT = (
    "Rendering MuJoCo without a display needs OSMesa (Debian/Ubuntu: apt-get install "
    "libosmesa6; MUJOCO_GL=osmesa PYOPENGL_PLATFORM=osmesa) or a GPU with EGL (MUJOCO_GL=egl); "
    "mp4 needs pip install imageio imageio-ffmpeg."
)


def set_gl_defaults() -> None:
    """Defaults ``MUJOCO_GL`` and ``PYOPENGL_PLATFORM`` to ``osmesa`` when no display is set
    (values already set are kept); call it before the first render context is made."""
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        os.environ.setdefault("MUJOCO_GL", "osmesa")
    backend = os.environ.get("MUJOCO_GL")
    if backend in ("osmesa", "egl"):
        os.environ.setdefault("PYOPENGL_PLATFORM", backend)


def check_gl(env_name: str) -> None:
    """Raises unless MuJoCo can make a 1x1 OpenGL context with the ``MUJOCO_GL`` backend, for a
    MuJoCo task (``MUJOCO_GL`` unset: Gymnasium tries each backend itself). Failing here, before
    Gymnasium's renderer, leaves nothing half-made to print tracebacks from ``__del__``: the
    caller logs the error as one line (no such backend, PyOpenGL or libOSMesa missing, no EGL).
    """
    import gymnasium

    try:
        mujoco_task = "mujoco" in str(gymnasium.spec(env_name).entry_point)
    except gymnasium.error.Error:
        mujoco_task = False
    backend = os.environ.get("MUJOCO_GL")
    if backend is None or not mujoco_task:
        return
    module = importlib.import_module(f"mujoco.{backend}")
    # A subclass whose context defaults to None: if __init__ fails, __del__ has nothing to free.
    type("GLProbe", (module.GLContext,), {"_context": None})(1, 1).free()


def render_policy(
    env_cfg: DictConfig, actor: TensorDictModuleBase, *, seed: int, steps: int = 150
) -> tuple[np.ndarray, int]:
    """Rolls out the noise-free ``actor`` for up to ``steps`` frames in a 320x240 rendering copy
    of the task, filmed by MuJoCo's ``track`` camera (it follows the body); returns uint8 frames
    ``[T, H, W, 3]`` and the task's ``render_fps``."""
    if steps <= 0:
        raise ValueError(f"render_policy: steps must be > 0, got {steps}.")
    set_gl_defaults()
    check_gl(env_cfg.name)
    pixels = {"from_pixels": True, "pixels_only": False, "width": 320, "height": 240}
    with set_gym_backend(env_cfg.library):
        try:
            base = GymEnv(env_cfg.name, camera_name="track", **pixels)
        except TypeError:  # a task that takes no camera_name (not MuJoCo)
            base = GymEnv(env_cfg.name, **pixels)
    env = TransformedEnv(base, Compose(DoubleToFloat(), StepCounter(env_cfg.max_episode_steps)))
    try:
        env.set_seed(seed)
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            rollout = env.rollout(steps, actor, break_when_any_done=True)
        fps = int(base._env.metadata.get("render_fps") or 30)
        return rollout["pixels"].cpu().numpy(), fps
    finally:
        env.close()


def strip(frames: np.ndarray, count: int = 6, gap: int = 4) -> np.ndarray:
    """``count`` evenly spaced frames of ``[T, H, W, 3]`` side by side, ``gap`` white pixels
    apart.

    Examples:
        >>> import numpy as np
        >>> strip(np.zeros((10, 2, 3, 3), dtype=np.uint8), count=4, gap=1).shape
        (2, 15, 3)
    """
    if frames.ndim != 4 or frames.shape[0] == 0:
        raise ValueError(f"strip: expected frames [T, H, W, C] with T > 0, got {frames.shape}.")
    picks = np.linspace(0, frames.shape[0] - 1, min(count, frames.shape[0])).round().astype(int)
    white = np.full((frames.shape[1], gap, frames.shape[3]), 255, dtype=frames.dtype)
    return np.concatenate([x for i in picks for x in (white, frames[i])][1:], axis=1)


def write_policy_video(
    cfg: DictConfig, actor: TensorDictModuleBase, run_dir: str | Path, *, steps: int = 150
) -> list[Path]:
    """Writes ``video.mp4`` and ``video_strip.png`` of the noise-free policy into ``run_dir``;
    returns the paths written. Never raises: a missing GL backend, renderer or encoder is
    logged with :data:`INSTALL_HINT`, and what could not be made is left out."""
    run_dir = Path(run_dir)
    try:
        frames, fps = render_policy(cfg.env, actor, seed=cfg.seed + VIDEO_SEED_OFFSET, steps=steps)
    except Exception as err:  # GL/pygame/renderer errors come in many types
        log.error(
            "logger.video: could not render %s (MUJOCO_GL=%s): %s: %s. %s The run's results "
            "are unaffected.",
            cfg.env.name,
            os.environ.get("MUJOCO_GL"),
            type(err).__name__,
            str(err).rstrip("."),
            INSTALL_HINT,
        )
        return []
    import imageio.v2 as imageio

    written = [run_dir / STRIP_FILE]
    imageio.imwrite(written[0], strip(frames))
    path = run_dir / VIDEO_FILE
    try:
        imageio.mimwrite(path, list(frames), fps=fps)
        written.append(path)
    except Exception as err:  # imageio-ffmpeg missing, or no codec
        log.error("logger.video: could not write %s: %s. %s", path, err, INSTALL_HINT)
    log.info("logger.video: wrote %s (%d frames)", ", ".join(map(str, written)), len(frames))
    return written
