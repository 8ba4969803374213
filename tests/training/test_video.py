"""Video tests: the PNG strip layout, a HalfCheetah render where OSMesa is installed, and a run
that cannot render still finishing.
"""

from __future__ import annotations

import ctypes.util
import gc
import json
import logging
import os
import sys
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pytest
from hydra import compose, initialize_config_dir

import torchrl_select.training.video as video
from torchrl_select.training.parts import make_env, sota_mlp
from torchrl_select.training.train import train

CONF = Path(__file__).resolve().parents[2] / "conf"
HAS_DISPLAY = bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
needs_gl = pytest.mark.skipif(
    ctypes.util.find_library("OSMesa") is None and not HAS_DISPLAY,
    reason="no OSMesa and no display: apt-get install libosmesa6 (.ci/run does)",
)


def _compose(overrides: list[str]):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose("config", overrides=overrides)


def _halfcheetah_actor(cfg):
    env = make_env(cfg.env, 0)
    actor, _ = sota_mlp(env.observation_spec["observation"].shape[-1], env.action_spec_unbatched)
    env.close()
    return actor


def test_strip_puts_evenly_spaced_frames_side_by_side():
    frames = np.stack([np.full((4, 5, 3), i, dtype=np.uint8) for i in range(11)])
    image = video.strip(frames, count=3, gap=2)
    assert image.shape == (4, 3 * 5 + 2 * 2, 3)
    assert [image[0, x, 0] for x in (0, 7, 14)] == [0, 5, 10]  # first, middle, last frame
    assert (image[:, 5:7] == 255).all()  # white gap
    with pytest.raises(ValueError, match="T > 0"):
        video.strip(frames[:0])


@needs_gl
def test_renders_halfcheetah_frames_and_writes_clip_and_strip(tmp_path):
    cfg = _compose(["seed=3"])
    written = video.write_policy_video(cfg, _halfcheetah_actor(cfg), tmp_path, steps=4)
    assert written == [tmp_path / video.STRIP_FILE, tmp_path / video.VIDEO_FILE]
    image = imageio.imread(tmp_path / video.STRIP_FILE)
    assert image.shape == (240, 4 * 320 + 3 * 4, 3)
    assert image[:, :320].std() > 10  # a rendered scene, not a blank frame
    clip = imageio.mimread(tmp_path / video.VIDEO_FILE)
    assert len(clip) == 4 and clip[0].shape == (240, 320, 3)


def test_unknown_gl_backend_is_reported_not_raised(tmp_path, monkeypatch, caplog):
    monkeypatch.setenv("MUJOCO_GL", "no-such-backend")
    cfg = _compose([])
    with caplog.at_level(logging.ERROR):
        written = video.write_policy_video(cfg, _halfcheetah_actor(cfg), tmp_path, steps=2)
    assert written == []
    print(caplog.text)
    assert "logger.video: could not render HalfCheetah-v5" in caplog.text
    assert "libosmesa6" in caplog.text


class _AbsentFunction:
    """What PyOpenGL holds for a function of a library it did not find: false, and calling
    it raises ``NullFunctionError`` (as ``OSMesaCreateContextExt`` without libOSMesa)."""

    def __bool__(self) -> bool:
        return False

    def __call__(self, *args: object) -> None:
        from OpenGL.error import NullFunctionError

        raise NullFunctionError("Attempt to call an undefined function OSMesaCreateContextExt")


def test_without_osmesa_only_the_clear_message_is_printed(tmp_path, monkeypatch, capfd, caplog):
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    monkeypatch.setenv("PYOPENGL_PLATFORM", "osmesa")
    try:
        from OpenGL import osmesa
    except ImportError as err:  # PyOpenGL set up for another platform in this process
        pytest.skip(f"PyOpenGL's OSMesa platform cannot be imported here: {err}")
    monkeypatch.setattr(osmesa, "OSMesaCreateContextExt", _AbsentFunction())
    # Python's own hook: what a user sees on stderr (pytest would turn it into a warning)
    monkeypatch.setattr(sys, "unraisablehook", sys.__unraisablehook__)
    cfg = _compose([])
    actor = _halfcheetah_actor(cfg)
    with caplog.at_level(logging.ERROR):
        written = video.write_policy_video(cfg, actor, tmp_path, steps=2)
        gc.collect()  # a renderer left half-made would print its __del__ traceback now
    stderr = capfd.readouterr().err
    print(caplog.text)
    assert written == []
    assert "Exception ignored" not in stderr and "Traceback" not in stderr, stderr
    assert "NullFunctionError: Attempt to call an undefined function OSMesaCreateContextExt" in (
        caplog.text
    )
    assert "apt-get install libosmesa6" in caplog.text


@pytest.mark.slow
def test_a_run_that_cannot_render_still_finishes(tmp_path, monkeypatch, caplog):
    def no_renderer(*args, **kwargs):
        raise RuntimeError("No OpenGL backend could be imported.")

    monkeypatch.setattr(video, "render_policy", no_renderer)
    cfg = _compose(
        [
            "env=pendulum",
            "collector.total_frames=200",
            "collector.init_random_frames=200",
            "collector.frames_per_batch=200",
            "replay_buffer.size=1000",
            "optim.batch_size=32",
            "logger.eval_iter=200",
            "logger.eval_episodes=1",
            "logger.progress_bar=false",
            "logger.backend=none",
            "logger.plot=false",
            "logger.video=true",
        ]
    )
    with caplog.at_level(logging.ERROR):
        train(cfg, tmp_path)
    assert "No OpenGL backend" in caplog.text
    assert json.loads((tmp_path / "finished.json").read_text())["frames"] == 200
    assert not (tmp_path / video.STRIP_FILE).exists()


def test_gl_defaults_to_osmesa_without_a_display(monkeypatch):
    for name in ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL", "PYOPENGL_PLATFORM"):
        monkeypatch.delenv(name, raising=False)
    video.set_gl_defaults()
    assert os.environ["MUJOCO_GL"] == "osmesa" and os.environ["PYOPENGL_PLATFORM"] == "osmesa"
    monkeypatch.setenv("MUJOCO_GL", "egl")
    monkeypatch.delenv("PYOPENGL_PLATFORM")
    video.set_gl_defaults()
    assert os.environ["PYOPENGL_PLATFORM"] == "egl"  # an explicit choice is kept
