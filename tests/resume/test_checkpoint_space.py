"""Checkpoints sized by what is stored, a full disk handled, and what cut-off saves left cleared."""

from __future__ import annotations

import errno
import logging
from pathlib import Path

import pytest
from _tiny import SMALL
from _tiny import compose as _compose
from _tiny import metrics as _metrics
from torchrl.checkpoint import Checkpoint

import torchrl_select.training.train as training
from torchrl_select.training.resume import (
    SealedRotation,
    checkpoint_dir,
    clear_stale,
    data_checkpoint,
    find_resume,
    latest_checkpoint,
    verify,
)


def _size(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def test_a_checkpoint_grows_with_the_stored_rows_not_the_capacity(tmp_path):
    # 400 Pendulum frames into a 1M-row buffer: at 64 bytes a row, the capacity is 64 MB.
    cfg = _compose([*SMALL, "collector.init_random_frames=400", "replay_buffer.size=1000000",
                    "checkpoint_every=400"])  # fmt: skip
    training.train(cfg, tmp_path)
    checkpoint = latest_checkpoint(tmp_path)
    size = _size(checkpoint)
    buffer = _size(next((checkpoint / "components").glob("*replay_buffer")))
    print(f"checkpoint {size / 1e6:.2f} MB, of which the buffer {buffer / 1e6:.2f} MB "
          f"({buffer / 400:.0f} bytes per stored transition)")  # fmt: skip
    assert buffer < 1e6 and size < 5e6  # the networks and their optimisers: ~2.5 MB
    verify(checkpoint)


@pytest.mark.slow
def test_a_resume_from_a_partly_filled_buffer_matches_the_uninterrupted_run(tmp_path):
    twin, run = tmp_path / "twin", tmp_path / "run"
    training.train(_compose([*SMALL, "checkpoint_every=200", "replay_buffer.size=5000"]), twin)
    half = [*SMALL, "collector.total_frames=200", "replay_buffer.size=5000"]  # the last wins
    training.train(_compose(half), run)
    # Outside Hydra the composed config is the request: restate the run's overrides.
    training.train(_compose([*half, f"resume={run}", "collector.total_frames=400"]), run)
    assert _metrics(run) == _metrics(twin)
    assert (run / "batch_rewards.csv").read_text() == (twin / "batch_rewards.csv").read_text()


@pytest.mark.slow
def test_a_full_disk_skips_the_save_says_where_and_keeps_the_last_good_checkpoint(
    tmp_path, monkeypatch, caplog
):
    run_dir = tmp_path / "run"
    training.train(_compose([*SMALL, "checkpoint_every=200"]), run_dir)
    (run_dir / "finished.json").unlink()
    kept = latest_checkpoint(run_dir)

    def full(self, destination, *args, **kwargs):  # the disk fills halfway through the write
        stage = Path(destination).parent / f".{Path(destination).name}.stage-deadbeef"
        stage.mkdir(parents=True)
        (stage / "half.memmap").write_bytes(b"x")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Checkpoint, "save", full)
    more = [*SMALL, "checkpoint_every=200", f"resume={run_dir}", "collector.total_frames=800"]
    with caplog.at_level(logging.ERROR):
        progress = training.train(_compose(more), run_dir)
    monkeypatch.undo()
    (message, *_) = [r.getMessage() for r in caplog.records if r.levelno >= logging.ERROR]
    print(message)
    assert progress.frames == 800 and (run_dir / "finished.json").is_file()  # training went on
    assert "\n" not in message and f"no space left in {str(checkpoint_dir(run_dir))!r}" in message
    assert not [p for p in checkpoint_dir(run_dir).glob(".*") if p.is_dir()]  # nothing staged
    (run_dir / "finished.json").unlink()
    assert find_resume(run_dir).checkpoint == kept  # the last good one verifies and resumes
    resumed = training.train(_compose([*more, "collector.total_frames=600"]), run_dir)
    assert resumed.frames == 600


def test_stale_staging_is_cleared_and_a_torn_checkpoint_of_the_same_step_replaced(tmp_path):
    rotation = SealedRotation(tmp_path, keep_last=2)
    good = rotation.save(data_checkpoint(n={"a": 1}), step=5)
    (tmp_path / ".checkpoint-000000000007.stage-2").mkdir()  # a cut-off write
    (tmp_path / ".checkpoint-000000000003.delete-4").mkdir()  # a cut-off prune
    assert len(clear_stale(tmp_path)) == 2
    assert [p.name for p in tmp_path.iterdir()] == [good.name]
    (good / "manifest.json").write_text('{"format": "torchrl.checkpoint", "compo')  # torn
    assert rotation.latest() is None
    assert rotation.save(data_checkpoint(n={"a": 2}), step=5) == good
    assert verify(good) is None and rotation.checkpoints() == (good,)
