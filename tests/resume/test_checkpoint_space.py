"""Checkpoints sized by what is stored, a full disk handled, and what cut-off saves left cleared."""

from __future__ import annotations

import logging
import shutil
from collections import namedtuple
from pathlib import Path

import pytest
import torch
from _tiny import SMALL
from _tiny import compose as _compose
from _tiny import metrics as _metrics

import torchrl_select.training as training
import torchrl_select.training.resume as diskspace
from torchrl_select.training.resume import (
    CheckpointSpaceError,
    SealedRotation,
    checkpoint_dir,
    clear_stale,
    data_checkpoint,
    latest_checkpoint,
    verify,
)

Usage = namedtuple("Usage", "total used free")


def _size(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def test_a_checkpoint_grows_with_the_stored_rows_not_the_capacity(tmp_path):
    # HalfCheetah, 3,000 frames into a 1M-row buffer: the capacity alone would be ~170 MB.
    cfg = _compose(["collector.total_frames=3000", "collector.init_random_frames=3000",
                    "replay_buffer.size=1000000", "logger.eval_iter=3000",
                    "logger.eval_episodes=1", "logger.progress_bar=false", "logger.plot=false",
                    "checkpoint_every=3000"])  # fmt: skip
    training.train(cfg, tmp_path)
    checkpoint = latest_checkpoint(tmp_path)
    size = _size(checkpoint)
    buffer = _size(next((checkpoint / "components").glob("*replay_buffer")))
    print(f"checkpoint {size / 1e6:.2f} MB, of which the buffer {buffer / 1e6:.2f} MB "
          f"({buffer / 3000:.0f} bytes per stored transition)")  # fmt: skip
    assert size < 5e6
    verify(checkpoint)


def test_a_resume_from_a_partly_filled_buffer_matches_the_uninterrupted_run(tmp_path):
    twin, run = tmp_path / "twin", tmp_path / "run"
    training.train(_compose([*SMALL, "checkpoint_every=200", "replay_buffer.size=5000"]), twin)
    half = [*SMALL, "collector.total_frames=200", "replay_buffer.size=5000"]  # the last wins
    training.train(_compose(half), run)
    # Outside Hydra the composed config is the request: restate the run's overrides.
    training.train(_compose([*half, f"resume={run}", "collector.total_frames=400"]), run)
    assert _metrics(run) == _metrics(twin)
    assert (run / "batch_rewards.csv").read_text() == (twin / "batch_rewards.csv").read_text()


def test_a_full_disk_skips_the_save_says_why_and_keeps_the_previous_checkpoint(
    tmp_path, monkeypatch, caplog
):
    run_dir = tmp_path / "run"
    training.train(_compose([*SMALL, "checkpoint_every=200"]), run_dir)
    kept = latest_checkpoint(run_dir)
    monkeypatch.setattr(diskspace.shutil, "disk_usage", lambda _: Usage(10**9, 10**9, 1000))
    with caplog.at_level(logging.ERROR):
        progress = training.train(
            _compose(
                [*SMALL, "checkpoint_every=200", f"resume={run_dir}", "collector.total_frames=800"]
            ),
            run_dir,  # fmt: skip
        )
    messages = [r.getMessage() for r in caplog.records if r.levelno >= logging.ERROR]
    print(messages[0])
    assert progress.frames == 800 and (run_dir / "finished.json").is_file()  # training went on
    assert "not written: No room for a checkpoint in" in messages[0]
    assert "MiB free. The previous checkpoints are kept" in messages[0]
    assert latest_checkpoint(run_dir) == kept  # and it verifies
    assert not [p for p in checkpoint_dir(run_dir).glob(".*") if p.is_dir()]  # nothing staged


def test_a_small_disk_with_room_for_the_checkpoints_takes_them(tmp_path, monkeypatch):
    # 5 MiB free, checkpoints of about 0.5 MiB: the check compares the last one's real size
    # (an estimate with a fixed 16 MiB margin refused every save here).
    monkeypatch.setattr(diskspace.shutil, "disk_usage", lambda _: Usage(10**9, 10**9, 5 << 20))
    training.train(_compose([*SMALL, "checkpoint_every=200"]), tmp_path)
    names = [p.name for p in checkpoint_dir(tmp_path).glob("checkpoint-*")]
    assert sorted(names) == ["checkpoint-000000000200", "checkpoint-000000000400"]
    assert _size(latest_checkpoint(tmp_path)) < 5 << 20


def test_an_enospc_while_writing_leaves_no_staging_directory(tmp_path, monkeypatch):
    rotation = SealedRotation(tmp_path, keep_last=2)
    checkpoint = data_checkpoint(weights=torch.nn.Linear(10, 10))
    rotation.save(checkpoint, step=1)
    real_save = type(checkpoint).save

    def full(self, destination, *args, **kwargs):  # the disk fills halfway through the write
        stage = Path(destination).parent / f".{Path(destination).name}.stage-deadbeef"
        stage.mkdir(parents=True)
        (stage / "half.memmap").write_bytes(b"x")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(type(checkpoint), "save", full)
    with pytest.raises(CheckpointSpaceError, match="Disk full while saving"):
        rotation.save(checkpoint, step=2)
    monkeypatch.setattr(type(checkpoint), "save", real_save)
    assert [p.name for p in tmp_path.iterdir()] == ["checkpoint-000000000001"]


def test_stale_staging_is_cleared_and_an_orphan_backup_put_back(tmp_path):
    good = tmp_path / "checkpoint-000000000005"
    SealedRotation(tmp_path, keep_last=2).save(data_checkpoint(n={"a": 1}), step=5)
    shutil.copytree(good, tmp_path / ".checkpoint-000000000005.backup-1")  # replaced: drop it
    (tmp_path / ".checkpoint-000000000007.stage-2").mkdir()  # a cut-off write
    shutil.copytree(good, tmp_path / ".checkpoint-000000000006.backup-3")  # its replacement lost
    handled = clear_stale(tmp_path)
    assert len(handled) == 3
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "checkpoint-000000000005", "checkpoint-000000000006"
    ]  # fmt: skip
