"""A resumed run continues its W&B run and its TensorBoard directory: the logger is rebuilt from
the checkpoint's saved state. Each run here is stopped after its checkpoint at frame 200 (the
final checkpoint and ``finished.json`` removed, as if killed) and resumed to frame 400.
"""

from __future__ import annotations

import shutil
import struct
from pathlib import Path

import pytest
from _tiny import TINY_PENDULUM, compose

import torchrl_select.training.train as training

OVERRIDES = [*TINY_PENDULUM, "checkpoint_every=200"]  # checkpoints at frames 200 and 400


def _train_stop_and_resume(run_dir: Path, backend: str) -> None:
    overrides = [*OVERRIDES, f"logger.backend={backend}"]
    training.train(compose(overrides), run_dir)
    (run_dir / "finished.json").unlink()
    *_, final = sorted((run_dir / "checkpoints").glob("checkpoint-*"))
    shutil.rmtree(final)  # the next start resumes from frame 200
    training.train(compose([*overrides, f"resume={run_dir}"]), run_dir)


# --------------------------------------------------------------------------- W&B


def _wandb_records(path: Path):
    """The protobuf records of an offline run's ``.wandb`` file.

    wandb 0.31 has no Python reader for its transaction log (its Go core reads it); the file
    is W&B's 7-byte header, then LevelDB's log format: 32 KiB blocks of chunks, each with a
    7-byte header (CRC, length, type: 1 full, 2 first, 3 middle, 4 last).
    """
    from wandb.proto.wandb_internal_pb2 import Record

    data = path.read_bytes()
    assert data[:4] == b":W&B", path
    pos, block, pending = 7, 32 * 1024, b""
    while pos + 7 <= len(data):
        if block - pos % block < 7:  # a block's tail too short for a header is padding
            pos += block - pos % block
            continue
        _, length, kind = struct.unpack("<IHB", data[pos : pos + 7])
        if kind == 0:  # zero padding up to the block's end
            pos += block - pos % block
            continue
        pending += data[pos + 7 : pos + 7 + length]
        pos += 7 + length
        if kind in (1, 4):
            record = Record()
            record.ParseFromString(pending)
            pending = b""
            yield record


def _wandb_attempt(path: Path) -> tuple[str, dict[str, list[int]]]:
    """The run id an offline run file logs to, and the steps logged per metric."""
    run_id, steps = None, {}
    for record in _wandb_records(path):
        kind = record.WhichOneof("record_type")
        if kind == "run":
            run_id = record.run.run_id
        elif kind == "history":
            items = record.history.item
            row = {item.key or "/".join(item.nested_key): item.value_json for item in items}
            for name in ("eval/reward", "train/loss_value"):
                if name in row:
                    steps.setdefault(name, []).append(int(row[f"{name.split('/')[0]}/step"]))
    return run_id, steps


@pytest.mark.slow
def test_a_resumed_wandb_run_logs_to_the_same_run(tmp_path, monkeypatch):
    pytest.importorskip("wandb")
    for name, value in {
        "WANDB_MODE": "offline",
        "WANDB_DIR": tmp_path / "wandb_dir",
        "WANDB_CONFIG_DIR": tmp_path / "wandb_config",
        "WANDB_CACHE_DIR": tmp_path / "wandb_cache",
        "WANDB_DATA_DIR": tmp_path / "wandb_data",
        "WANDB_SILENT": "true",
    }.items():
        monkeypatch.setenv(name, str(value))
    run_dir = tmp_path / "run"
    _train_stop_and_resume(run_dir, "wandb")
    # one offline run directory per attempt (named by start time, then id), both in the run dir
    files = sorted(run_dir.glob("wandb/offline-run-*/run-*.wandb"))
    (first_id, first), (second_id, second) = map(_wandb_attempt, files)
    print("run ids:", first_id, second_id, "| steps:", first, second)
    assert first_id and second_id == first_id  # the resume continues the saved run
    assert len(files) == 2
    # the stopped attempt logged up to frame 400; the resume logs again from frame 300 on
    assert first == {"eval/reward": [200, 400], "train/loss_value": [200, 300, 400]}
    assert second == {"eval/reward": [400], "train/loss_value": [300, 400]}


# --------------------------------------------------------------------------- TensorBoard


def _tensorboard_steps(path: Path, tag: str) -> list[tuple[int, float]]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    accumulator = EventAccumulator(str(path))
    accumulator.Reload()
    return [(event.step, event.value) for event in accumulator.Scalars(tag)]


def test_a_resumed_tensorboard_run_keeps_one_directory_and_each_step_once(tmp_path):
    pytest.importorskip("tensorboard")
    run_dir = tmp_path / "run"
    _train_stop_and_resume(run_dir, "tensorboard")
    event_files = sorted(run_dir.rglob("events.out.tfevents.*"))
    assert {path.parent for path in event_files} == {run_dir / "metrics"}  # one run directory
    assert len(event_files) == 2  # one per attempt
    # each attempt's file alone: the resume logged frames 300 and 400 again
    stopped, resumed = (
        [step for step, _ in _tensorboard_steps(path, "train/loss_value")] for path in event_files
    )
    assert (stopped, resumed) == ([200, 300, 400], [300, 400])
    # the run as TensorBoard reads it: each step once, with the resumed attempt's values
    shown = _tensorboard_steps(run_dir / "metrics", "train/loss_value")
    print("train/loss_value as TensorBoard shows it:", shown)
    assert [step for step, _ in shown] == [200, 300, 400]
    assert shown[1:] == _tensorboard_steps(event_files[1], "train/loss_value")
    assert [step for step, _ in _tensorboard_steps(run_dir / "metrics", "eval/reward")] == [
        200,
        400,
    ]
