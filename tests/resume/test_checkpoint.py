"""Checkpoint tests: a run stopped by SIGTERM (and one killed outright) and resumed ends with the
metrics of its uninterrupted twin; resume refuses other configs and corrupt checkpoints.
"""

from __future__ import annotations

import json
import logging
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from _tiny import ENV, SCRIPT, SMALL, TINY, compose, metrics

import torchrl_select.training.train as training
from torchrl_select.training.records import log_attempt, write_finished
from torchrl_select.training.resume import (
    ResumeError,
    RunLock,
    checkpoint_dir,
    find_resume,
    latest_checkpoint,
    resume_config,
    seal,
    truncate_metrics,
)

_compose, _metrics = compose, metrics


def _start(args: list[str], hydra_dir: Path) -> subprocess.Popen:
    cmd = [sys.executable, str(SCRIPT), *args, f"hydra.run.dir={hydra_dir}"]
    with (hydra_dir.parent / f"{hydra_dir.name}.log").open("w") as log:  # the child keeps its fd
        return subprocess.Popen(
            cmd, stdout=log, stderr=subprocess.STDOUT, env=ENV, cwd=hydra_dir.parent
        )


def _wait_for(predicate, proc: subprocess.Popen, timeout: float = 240.0) -> None:
    end = time.monotonic() + timeout
    while not predicate():
        assert proc.poll() is None, f"run ended (rc {proc.returncode}) before the condition"
        assert time.monotonic() < end, "timed out"
        time.sleep(0.05)


def _last_eval_step(run_dir: Path) -> int:
    path = run_dir / "metrics" / "scalars" / "eval" / "reward.csv"
    lines = path.read_text().splitlines() if path.is_file() else []
    return int(lines[-1].split(",")[0]) if lines and lines[-1].endswith(tuple("0123456789")) else 0


@pytest.mark.slow
def test_stopped_and_killed_run_resumes_to_the_metrics_of_its_twin(tmp_path):
    twin = _start(TINY, tmp_path / "twin")  # alongside the first run: two cores
    run_dir = tmp_path / "run"
    # 1. SIGTERM once the first checkpoint exists: the loop ends its batch, saves, exits 143.
    first = _start(TINY, run_dir)
    _wait_for(lambda: latest_checkpoint_or_none(run_dir) is not None, first)
    first.send_signal(signal.SIGTERM)
    assert first.wait(timeout=120) == 128 + signal.SIGTERM
    assert not (run_dir / "finished.json").exists()
    stopped_at = _step_of(latest_checkpoint(run_dir))
    # 2. Resume, then SIGKILL after it logged a frame past its last checkpoint: no clean save.
    second = _start([f"resume={run_dir}"], tmp_path / "resume1")
    _wait_for(lambda: _last_eval_step(run_dir) > stopped_at, second)  # a batch before the next
    second.kill()
    second.wait(timeout=60)
    killed_at, logged = _step_of(latest_checkpoint(run_dir)), _last_eval_step(run_dir)
    # Rows past the checkpoint to drop; a kill delayed past the next save (a busy machine)
    # leaves none, and truncate_metrics is then only covered by its own test below.
    print(f"SIGKILL: checkpoint at {killed_at}, rows logged to {logged}")
    # 3. Resume again, restating the command line: the rows logged after the checkpoint are
    # dropped, then logged once more.
    third = _start([*TINY, f"resume={run_dir}"], tmp_path / "resume2")
    assert third.wait(timeout=300) == 0, (tmp_path / "resume2.log").read_text()[-3000:]
    assert twin.wait(timeout=300) == 0, (tmp_path / "twin.log").read_text()[-3000:]

    ours, theirs = _metrics(run_dir), _metrics(tmp_path / "twin")
    assert ours.keys() == theirs.keys()
    for name in theirs:
        steps = [s for s, _ in ours[name]]
        assert steps == [s for s, _ in theirs[name]], name  # no duplicated or missing rows
        for (_, a), (_, b) in zip(ours[name], theirs[name], strict=True):
            assert math.isclose(a, b, rel_tol=1e-6, abs_tol=1e-9), (name, a, b)
    print("eval/reward resumed:", ours["eval/reward"])
    print("eval/reward twin:   ", theirs["eval/reward"])
    assert (run_dir / "batch_rewards.csv").read_text() == (
        tmp_path / "twin" / "batch_rewards.csv"
    ).read_text()
    finished = json.loads((run_dir / "finished.json").read_text())
    twin_finished = json.loads((tmp_path / "twin" / "finished.json").read_text())
    assert (finished["frames"], finished["updates"]) == (1000, 1000)
    assert (twin_finished["frames"], twin_finished["updates"]) == (1000, 1000)
    assert len(list(checkpoint_dir(run_dir).glob("checkpoint-*"))) <= 2
    # attempts.jsonl lists every leg: started, stopped by SIGTERM, resumed twice (the kill
    # leaves no line of its own), finished.
    attempts = [json.loads(line) for line in (run_dir / "attempts.jsonl").read_text().splitlines()]
    events = [(a["event"], a["frame"]) for a in attempts]
    assert events == [
        ("start", 0),
        ("stopped", stopped_at),
        ("resume", stopped_at),
        ("resume", killed_at),
        ("finished", 1000),
    ], events
    assert attempts[1]["signal"] == "SIGTERM" and all(a["host"] for a in attempts)


def latest_checkpoint_or_none(run_dir: Path) -> Path | None:
    try:
        return latest_checkpoint(run_dir)
    except ValueError:
        return None


def _step_of(path: Path) -> int:
    return int(path.name.split("-")[-1])


# --------------------------------------------------------------------------- errors


def test_resume_needs_an_existing_run_with_a_checkpoint(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        training.train(_compose([*TINY, f"resume={tmp_path / 'nope'}"]), tmp_path)
    with pytest.raises(ValueError, match="no complete checkpoint"):
        training.train(_compose([*TINY, f"resume={tmp_path}"]), tmp_path)


def test_resume_with_another_config_names_the_keys(run_copy):
    cfg = _compose([*SMALL, "optim.batch_size=64", f"resume={run_copy}"])
    with pytest.raises(ValueError, match="different config") as err:
        resume_config(
            cfg, find_resume(run_copy), overrides=["optim.batch_size=64", f"resume={run_copy}"]
        )
    print(err.value)
    assert "optim.batch_size: 32 in the checkpoint, 64 asked" in str(err.value)
    with pytest.raises(ValueError, match="optim.batch_size: 32 in the checkpoint, 64 asked"):
        training.train(cfg, run_copy)  # a config built in code is checked whole


def test_resume_alone_or_restated_uses_the_saved_config(run_copy):
    alone = resume_config(
        _compose([f"resume={run_copy}"]), find_resume(run_copy), overrides=[f"resume={run_copy}"]
    )
    assert alone.env.name == "Pendulum-v1" and alone.optim.batch_size == 32
    assert alone.resume == str(run_copy)
    longer = [*SMALL, "collector.total_frames=600", f"resume={run_copy}"]
    restated = resume_config(_compose(longer), find_resume(run_copy), overrides=longer)
    assert restated.collector.total_frames == 600  # extending a run is allowed


def test_resume_extends_a_finished_run_in_place(run_copy):
    cfg = _compose([*SMALL, f"resume={run_copy}", "collector.total_frames=600"])
    progress = training.train(cfg, run_copy / "elsewhere")  # a config built in code
    assert progress.frames == 600 and progress.eval_frames == [200, 400, 600]
    evals = (run_copy / "metrics" / "scalars" / "eval" / "reward.csv").read_text().splitlines()
    assert [line.split(",")[0] for line in evals] == ["200", "400", "600"]
    assert json.loads((run_copy / "finished.json").read_text())["frames"] == 600


def test_auto_resume_leaves_a_finished_run_alone(run_copy):
    before = {p: p.stat().st_mtime_ns for p in run_copy.rglob("*") if p.is_file()}
    done = json.loads((run_copy / "finished.json").read_text())
    progress = training.train(_compose([*SMALL, "resume=auto"]), run_copy)
    assert (progress.frames, progress.updates) == (done["frames"], done["updates"]) == (400, 400)
    assert {p: p.stat().st_mtime_ns for p in run_copy.rglob("*") if p.is_file()} == before


def test_auto_resume_continues_a_checkpointed_run(run_copy):
    (run_copy / "finished.json").unlink()  # as if killed after its last checkpoint
    progress = training.train(_compose([*SMALL, "resume=auto"]), run_copy)
    assert progress.frames == 400 and progress.eval_frames == [200, 400]
    evals = (run_copy / "metrics" / "scalars" / "eval" / "reward.csv").read_text().splitlines()
    assert [line.split(",")[0] for line in evals] == ["200", "400"]  # logged once each
    extended = training.train(
        _compose([*SMALL, "resume=auto", "collector.total_frames=600"]), run_copy
    )
    assert extended.frames == 600 and extended.eval_frames == [200, 400, 600]


def test_auto_resume_starts_afresh_without_a_checkpoint(tmp_path):
    stale = tmp_path / "metrics" / "scalars" / "eval" / "reward.csv"
    stale.parent.mkdir(parents=True)
    stale.write_text("200,-1234.5\n")  # an earlier attempt, killed before any checkpoint
    progress = training.train(_compose([*SMALL, "resume=auto", "checkpoint_every=0"]), tmp_path)
    assert progress.frames == 400
    evals = stale.read_text().splitlines()
    assert [line.split(",")[0] for line in evals] == ["200", "400"]
    assert "-1234.5" not in stale.read_text()
    assert json.loads((tmp_path / "finished.json").read_text())["frames"] == 400


def test_corrupt_checkpoint_is_an_error_not_a_fresh_start(run_copy):
    latest = latest_checkpoint(run_copy)
    payload = next(p for p in (latest / "components").rglob("*") if "progress" in str(p))
    shutil.rmtree(payload) if payload.is_dir() else payload.unlink()
    seal(latest, _run_id(run_copy))  # consistent with its record, yet it cannot be restored
    with pytest.raises(ValueError, match="cannot be restored") as err:
        more = [*SMALL, "collector.total_frames=600", f"resume={run_copy}"]
        training.train(_compose(more), run_copy)
    print(err.value)
    assert str(latest) in str(err.value)


def test_half_written_checkpoint_is_never_resumed(run_copy):
    latest = latest_checkpoint(run_copy)
    (latest / "manifest.json").write_text('{"format": "torchrl.checkpoint", "compo')  # torn
    assert latest_checkpoint(run_copy) != latest  # the one before it is resumed instead
    for path in checkpoint_dir(run_copy).glob("checkpoint-*"):
        (path / "manifest.json").unlink()
    with pytest.raises(ValueError, match="no complete checkpoint"):
        training.train(_compose([*SMALL, f"resume={run_copy}"]), run_copy)


def _run_id(run_dir: Path) -> str | None:
    return json.loads((run_dir / "run.json").read_text()).get("id")


def test_a_checkpoint_of_another_run_is_refused_naming_both_runs(run_copy, tmp_path):
    other = tmp_path / "other"
    training.train(_compose(SMALL), other)  # the same config, another run
    (run_copy / "finished.json").unlink()
    foreign = latest_checkpoint(other)
    shutil.copytree(foreign, checkpoint_dir(run_copy) / "checkpoint-000000000600")
    with pytest.raises(ValueError, match="belongs to run") as err:
        training.train(_compose([*SMALL, f"resume={run_copy}"]), run_copy)
    print(err.value)
    assert _run_id(other) in str(err.value) and _run_id(run_copy) in str(err.value)
    assert "\n" not in str(err.value)


def test_resuming_a_finished_run_with_nothing_to_extend_changes_nothing(run_copy, capsys):
    before = {p: p.stat().st_mtime_ns for p in run_copy.rglob("*")}
    progress = training.train(_compose([*SMALL, f"resume={run_copy}"]), run_copy)
    assert progress.frames == 400 and "nothing to extend" in capsys.readouterr().err
    assert {p: p.stat().st_mtime_ns for p in run_copy.rglob("*")} == before


def test_an_unreadable_finished_record_is_one_line_naming_it_and_the_fix(run_copy):
    (run_copy / "finished.json").write_text("")  # a disk that filled up at the very end
    with pytest.raises(ValueError, match="finished.json' is unreadable") as err:
        training.train(_compose([*SMALL, "resume=auto"]), run_copy)
    assert "delete it and resume" in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("resume", ["auto", "run dir"])
def test_a_finished_record_without_its_updates_is_one_line_too(run_copy, resume):
    # A finished run with nothing to extend returns both counts of finished.json: a missing one
    # is the same one-line error (a ResumeError: the app exits 2), however the run is resumed.
    (run_copy / "finished.json").write_text('{"frames": 400}\n')
    asked = "resume=auto" if resume == "auto" else f"resume={run_copy}"
    with pytest.raises(ResumeError, match="finished.json' is unreadable") as err:
        training.train(_compose([*SMALL, asked]), run_copy)
    assert "delete it and resume" in str(err.value) and "\n" not in str(err.value)


@pytest.fixture(scope="module")
def script_run(tmp_path_factory) -> Path:
    """A finished 400-frame run made by the script (so it has Hydra's .hydra/ and log)."""
    where = tmp_path_factory.mktemp("script")
    proc = _start(SMALL, where / "run")
    assert proc.wait(timeout=600) == 0, (where / "run.log").read_text()[-3000:]
    return where / "run"


@pytest.mark.slow
def test_a_resume_through_the_script_leaves_no_stray_directory(script_run, tmp_path):
    hydra_files = {p: p.read_bytes() for p in (script_run / ".hydra").iterdir()}
    (log,) = script_run.glob("*.log")  # the run's log: the attempt is appended to it
    logged = log.read_bytes()
    before = {p: p.stat().st_mtime_ns for p in script_run.rglob("*") if p != log}
    out = subprocess.run(
        [sys.executable, str(SCRIPT), f"resume={script_run}"],
        capture_output=True, text=True, env=ENV, cwd=tmp_path,
    )  # fmt: skip
    assert out.returncode == 0 and "nothing to extend" in out.stderr, out.stderr[-2000:]
    assert list(tmp_path.iterdir()) == []  # no outputs/<date>/<time> of its own
    assert {p: p.stat().st_mtime_ns for p in script_run.rglob("*") if p != log} == before
    assert log.read_bytes().startswith(logged)  # the log only grows
    assert {p: p.read_bytes() for p in (script_run / ".hydra").iterdir()} == hydra_files


@pytest.mark.slow
def test_a_second_process_on_a_run_exits_with_one_line_naming_the_holder(script_run, tmp_path):
    with RunLock(script_run):  # this process writes the run
        out = subprocess.run(
            [sys.executable, str(SCRIPT), f"resume={script_run}", "collector.total_frames=600"],
            capture_output=True, text=True, env=ENV, cwd=tmp_path,
        )  # fmt: skip
    print(out.stderr)
    assert out.returncode == 2, out.stderr[-2000:]
    (line,) = out.stderr.strip().splitlines()
    assert line.startswith("error: Run directory") and f"in use by process {os.getpid()}" in line
    assert json.loads((script_run / "finished.json").read_text())["frames"] == 400


def test_truncate_metrics_drops_rows_after_the_frame(tmp_path):
    scalars = tmp_path / "metrics" / "scalars" / "eval"
    scalars.mkdir(parents=True)
    (scalars / "reward.csv").write_text("200,-1.5\n400,-1.25\n600,-1.0\n")
    (tmp_path / "batch_rewards.csv").write_text("frame,r0\r\n200,1\r\n600,2\r\n")
    assert truncate_metrics(tmp_path, 400) == 2
    assert (scalars / "reward.csv").read_text() == "200,-1.5\n400,-1.25\n"
    assert (tmp_path / "batch_rewards.csv").read_bytes() == b"frame,r0\r\n200,1\r\n"


def test_truncate_metrics_drops_a_last_row_cut_off_mid_write(tmp_path):
    # A job killed while writing leaves "400,-1.2" with no newline; appending the next row
    # would glue them ("400,-1.2600,-1.0"), so the torn row goes even at a frame kept.
    scalars = tmp_path / "metrics" / "scalars" / "eval"
    scalars.mkdir(parents=True)
    (scalars / "reward.csv").write_text("200,-1.5\n400,-1.2")
    (tmp_path / "batch_rewards.csv").write_text("frame,r0\n200,1\n400,")
    assert truncate_metrics(tmp_path, 1000) == 2
    assert (scalars / "reward.csv").read_text() == "200,-1.5\n"
    assert (tmp_path / "batch_rewards.csv").read_text() == "frame,r0\n200,1\n"


def test_finished_record_is_never_left_half_written(tmp_path, monkeypatch):
    # A full disk or a kill while writing finished.json must not leave an empty file that
    # later resumes and analyses trip on: the file is whole or absent.
    def disk_full(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", disk_full)
    with pytest.raises(OSError, match="No space left"):
        write_finished(tmp_path, 1000, 10, 1.0)
    assert list(tmp_path.iterdir()) == []
    monkeypatch.undo()
    path = write_finished(tmp_path, 1000, 10, 1.0)
    assert json.loads(path.read_text()) == {"frames": 1000, "updates": 10, "wall_time_s": 1.0}
    assert [p.name for p in tmp_path.iterdir()] == ["finished.json"]


def test_attempts_are_written_atomically_and_an_unreadable_log_named_with_the_fix(
    tmp_path, monkeypatch
):
    log_attempt(tmp_path, "start", 0)
    before = (tmp_path / "attempts.jsonl").read_bytes()

    def disk_full(fd):
        raise OSError(28, "disk full")

    monkeypatch.setattr(os, "fsync", disk_full)
    with pytest.raises(OSError, match="disk full"):
        log_attempt(tmp_path, "stopped", 200, signal="SIGTERM")
    monkeypatch.undo()
    assert (tmp_path / "attempts.jsonl").read_bytes() == before  # the old file, whole
    assert [p.name for p in tmp_path.iterdir()] == ["attempts.jsonl"]  # no temporary left
    log_attempt(tmp_path, "resume", 0)
    lines = (tmp_path / "attempts.jsonl").read_text().splitlines()
    assert [json.loads(line)["event"] for line in lines] == ["start", "resume"]
    (tmp_path / "attempts.jsonl").write_text(lines[0] + "\n" + lines[1][:20])  # torn by hand
    with pytest.raises(ValueError, match="attempts.jsonl' is unreadable") as err:
        log_attempt(tmp_path, "finished", 400)
    print(err.value)
    assert "move it aside" in str(err.value) and "\n" not in str(err.value)


def test_mid_episode_checkpoint_resumes_with_a_new_episode_and_says_so(tmp_path, caplog):
    # 100-frame batches and 200-step episodes: the checkpoint at 300 frames is mid-episode.
    mid = [*SMALL, "collector.frames_per_batch=100", "checkpoint_every=100"]
    training.train(_compose([*mid, "collector.total_frames=300"]), tmp_path)
    with caplog.at_level(logging.WARNING):
        cfg = _compose([*mid, "collector.total_frames=400", f"resume={tmp_path}"])
        progress = training.train(cfg, tmp_path)
    assert "taken mid-episode" in caplog.text
    assert progress.frames == 400
    # The episode under way at 300 would have ended at 400; a fresh one began at 300 instead.
    assert [step for step, _ in _metrics(tmp_path)["train/episode_length"]] == [200]


def test_a_checkpoint_from_before_the_learner_schedule_is_refused_in_one_line(run_copy):
    # Older code saved no "learner" component (TD3's update count): such a checkpoint is
    # refused rather than resumed with a guessed schedule.
    (run_copy / "finished.json").unlink()
    latest = latest_checkpoint(run_copy)
    manifest = json.loads((latest / "manifest.json").read_text())
    shutil.rmtree(latest / manifest["components"].pop("learner")["path"])
    (latest / "manifest.json").write_text(json.dumps(manifest))
    seal(latest, _run_id(run_copy))
    with pytest.raises(ValueError, match="cannot be restored") as err:
        training.train(_compose([*SMALL, f"resume={run_copy}"]), run_copy)
    print(err.value)
    assert str(latest) in str(err.value) and "learner" in str(err.value)
    assert "\n" not in str(err.value)
