"""Sweeps on a real Slurm: ``hydra/launcher=slurm`` (Hydra's submitit launcher) against a
one-node cluster started for these tests (tests/_slurm.py), through the real entry point.

* a two-job Pendulum sweep runs as a Slurm array, writes its run directories, and the analysis
  CLI reads it; ``sacct`` lists both jobs COMPLETED;
* the script generated from ``conf/hydra/launcher/slurm.yaml`` is what sbatch accepts (and a
  node-sized ``mem_gb`` matters: one more GB than the node has is refused);
* a job sent submitit's time-limit signal (USR2) after its first checkpoint checkpoints, is
  requeued by submitit and resumed by ``resume=auto``, and ends with the metrics of an
  uninterrupted job of the same seed; the job beside it, finished, is left alone.

Without root or the Debian packages (``.ci/run`` installs them) the tests skip, saying why.
The terminal summary shows the cluster's ``sinfo`` line and every job's ``sacct`` states.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from _slurm import (
    OWNER,
    PARTITION,
    PREFIX,
    REPORT,
    SlurmCluster,
    SlurmUnavailable,
    _daemons_of,
    start_cluster,
    sweep_stale_clusters,
)
from _tiny import CONF, ROOT, TINY_PENDULUM

from torchrl_select.analysis.cli import main as analyse
from torchrl_select.training.slurm import end_stopped_job, stop_signals

ENTRY = ROOT / "examples" / "ddpg_halfcheetah.py"
# every run of these tests: the preset, on the test partition, with the environment activated
# the way a cluster user would (the preset's `setup` comment)
SLURM = ["-m", "hydra/launcher=slurm", f"hydra.launcher.partition={PARTITION}"]
ACTIVATE = Path(sys.prefix) / "bin" / "activate"
if ACTIVATE.is_file():
    SLURM.append(f"hydra.launcher.setup=['source {ACTIVATE}']")


@pytest.fixture(scope="module")
def slurm():
    """The running cluster; skips the module when it cannot start here."""
    start = time.monotonic()
    try:
        cluster = start_cluster()
    except SlurmUnavailable as why:
        REPORT.append(f"skipped: {why}")
        pytest.skip(f"no Slurm test cluster: {why}")
    REPORT.append(f"cluster up in {time.monotonic() - start:.0f} s; sinfo:")
    REPORT.extend(cluster.client("sinfo").splitlines())
    try:
        yield cluster
    finally:
        REPORT.append("sacct -D -X (every job, requeues included):")
        REPORT.extend(cluster.client("sacct", "-D", "-X", "-o", ACCT, check=False).splitlines())
        cluster.stop()
        REPORT.append(f"Slurm tests: {time.monotonic() - start:.0f} s, cluster start to stop")


ACCT = "JobID,JobName%16,Partition,State,ExitCode,Start,End,Elapsed"


def _sweep(cluster: SlurmCluster, args: list[str], cwd: Path, **popen) -> subprocess.Popen:
    env = {**cluster.env, "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, str(ENTRY), *SLURM, *args]
    return subprocess.Popen(
        cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, **popen
    )


def _finish(proc: subprocess.Popen, sweep: Path, timeout: float = 420) -> str:
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
        pytest.fail(f"sweep still running after {timeout} s:\n{out[-3000:]}\n{_job_logs(sweep)}")
    assert proc.returncode == 0, f"{out[-3000:]}\n{_job_logs(sweep)}"
    return out


def _job_logs(sweep: Path) -> str:
    logs = sorted((sweep / ".submitit").glob("*/*_log.*"))
    return "\n".join(f"--- {p}\n{p.read_text(errors='replace')[-1500:]}" for p in logs)


def _job_id(sweep: Path) -> str:
    """The sweep's Slurm job id: submitit names each job's folder ``<job id>[_<array task>]``."""
    folders = (p.name for p in (sweep / ".submitit").iterdir() if p.is_dir())
    (job,) = {name.split("_")[0] for name in folders if re.fullmatch(r"\d+(_\d+)?", name)}
    return job


def _states(cluster: SlurmCluster, job: str, expect: dict[str, list[str]]) -> dict:
    """``sacct -D`` states per array task (every run, requeues included), once accounting has
    caught up with ``expect`` (slurmctld reports to slurmdbd asynchronously)."""
    deadline = time.monotonic() + 60
    while True:
        out = cluster.client("sacct", "-D", "-X", "-n", "-P", "-o", "JobID,State", "-j", job)
        states: dict[str, list[str]] = {}
        for line in out.splitlines():
            task, state = line.split("|")
            states.setdefault(task, []).append(state)
        if states == expect or time.monotonic() > deadline:
            runs = "; ".join(f"{task} {' -> '.join(s)}" for task, s in states.items())
            REPORT.append(f"  job {job}: {runs}")
            return states
        time.sleep(1)


def _events(run: Path) -> list[str]:
    lines = (run / "attempts.jsonl").read_text().splitlines()
    return [json.loads(line)["event"] for line in lines]


@pytest.fixture(scope="module")
def two_job_sweep(slurm, tmp_path_factory):
    """``seed=0,1`` of tiny Pendulum runs as one Slurm array; returns the sweep directory."""
    cwd = tmp_path_factory.mktemp("slurm_sweep")
    sweep = cwd / "multirun"
    start = time.monotonic()
    proc = _sweep(slurm, ["seed=0,1", *TINY_PENDULUM, f"hydra.sweep.dir={sweep}"], cwd)
    out = _finish(proc, sweep)
    REPORT.append(f"two-job sweep: {time.monotonic() - start:.0f} s")
    return sweep, out


@pytest.mark.slow
def test_a_sweep_runs_as_a_slurm_array_and_the_analysis_reads_it(slurm, two_job_sweep, capsys):
    sweep, out = two_job_sweep
    assert "Submitit 'slurm' sweep output dir" in out
    job = _job_id(sweep)
    for task in ("0", "1"):
        log = (sweep / ".submitit" / f"{job}_{task}" / f"{job}_{task}_0_log.out").read_text()
        assert f"JobEnvironment(job_id={job}_{task}," in log  # submitit ran it as that Slurm job
        assert "Job completed successfully" in log
        run = sweep / task
        assert json.loads((run / "finished.json").read_text())["frames"] == 400, task
        assert (run / "metrics" / "scalars" / "eval" / "reward.csv").is_file(), task
        assert _events(run) == ["start", "finished"], task
    done = {f"{job}_0": ["COMPLETED"], f"{job}_1": ["COMPLETED"]}
    assert _states(slurm, job, done) == done

    assert analyse([str(sweep), "--reps", "200", "--curve-reps", "100"]) == 0
    assert "2 runs in 1 group(s), 0 skipped" in capsys.readouterr().out


@pytest.mark.slow
def test_the_preset_script_is_what_sbatch_accepts(slurm, two_job_sweep):
    sweep, _ = two_job_sweep
    (script,) = (sweep / ".submitit").glob("*/*_submission.sh")  # what submitit submitted
    text = script.read_text()
    for flag in ("--time=720", "--mem=4GB", "--cpus-per-task=1", "--signal=USR2@120"):
        assert f"#SBATCH {flag}\n" in text, flag  # the preset's values (conf/hydra/launcher)
    assert f"#SBATCH --partition={PARTITION}\n" in text and "--array=0-1%2" in text
    if ACTIVATE.is_file():
        assert f"source {ACTIVATE}\n" in text  # the setup line runs before srun

    def test_only(script_text: str) -> subprocess.CompletedProcess:
        path = script.with_name("test_only.sh")
        path.write_text(script_text)
        return subprocess.run(
            ["sbatch", "--test-only", str(path)], env=slurm.env, capture_output=True, text=True
        )

    accepted = test_only(text)
    assert accepted.returncode == 0 and "to start at" in accepted.stderr, accepted.stderr
    default_partition = test_only(text.replace(f"#SBATCH --partition={PARTITION}\n", ""))
    assert default_partition.returncode == 0, default_partition.stderr  # partition: null
    too_big = f"--mem={slurm.memory_mb // 1024 + 1}GB"
    refused = test_only(text.replace("--mem=4GB", too_big))
    assert refused.returncode != 0, refused.stderr
    assert "Requested node configuration is not available" in refused.stderr


def test_preset_comments_say_what_to_edit():
    text = (CONF / "hydra" / "launcher" / "slurm.yaml").read_text()
    edit = {m.group(1) for m in re.finditer(r"^(\w+):.*# EDIT", text, re.M)}
    assert {"partition", "account", "timeout_min", "mem_gb", "gpus_per_node", "setup"} <= edit
    assert re.search(r"^max_num_timeout: [1-9]", text, re.M)  # 0 would never requeue
    assert "must fit" in text and "source " in text and "resume=auto" in text


@pytest.mark.slow
def test_a_job_cut_by_the_time_limit_signal_is_requeued_and_ends_as_an_uninterrupted_one(
    slurm, tmp_path
):
    """Job 1 gets submitit's time-limit signal after its first checkpoint (``scancel
    --signal=USR2``, what submitit's own ``SlurmJob._interrupt(timeout=True)`` does; with
    ``timeout_min=5`` submitit counts it as a time-out, so the requeue uses
    ``max_num_timeout``). Job 0 is the same run with the same seed, never interrupted and
    never checkpointed. Batches of 200 frames are whole Pendulum episodes: exact resume."""
    sweep = tmp_path / "multirun"
    args = [*TINY_PENDULUM, "collector.frames_per_batch=200", "collector.total_frames=1000"]
    args += ["checkpoint_every=0,200", "resume=auto", "hydra.launcher.timeout_min=5"]
    start = time.monotonic()
    proc = _sweep(slurm, [*args, f"hydra.sweep.dir={sweep}"], tmp_path)
    _wait_for_checkpoint(proc, sweep / "1", sweep, start)
    job = _job_id(sweep)
    slurm.client("scancel", "--signal=USR2", f"{job}_1")
    _finish(proc, sweep)
    REPORT.append(f"time-limit signal and requeue: {time.monotonic() - start:.0f} s")

    log = (sweep / ".submitit" / f"{job}_1" / f"{job}_1_0_log.out").read_text()
    assert "this job is timed-out" in log and f"Requeued job {job}_1" in log, log
    assert _events(sweep / "1") == ["start", "stopped", "resume", "finished"]
    assert _events(sweep / "0") == ["start", "finished"]  # left alone
    expect = {f"{job}_0": ["COMPLETED"], f"{job}_1": ["REQUEUED", "COMPLETED"]}
    assert _states(slurm, job, expect) == expect

    # the same final metrics, row for row: evaluation, losses, episodes, sampled rewards
    scalars = [sweep / "0" / "metrics" / "scalars", sweep / "1" / "metrics" / "scalars"]
    files = sorted(p.relative_to(scalars[0]) for p in scalars[0].rglob("*.csv"))
    compared = [f for f in files if f.parts[0] != "time"]  # wall-clock timings differ
    assert Path("eval/reward.csv") in compared and Path("train/loss_value.csv") in compared
    for name in compared:
        assert (scalars[1] / name).read_bytes() == (scalars[0] / name).read_bytes(), name
    rewards = [sweep / job_dir / "batch_rewards.csv" for job_dir in ("0", "1")]
    assert rewards[0].read_bytes() == rewards[1].read_bytes()
    finished = [json.loads((sweep / d / "finished.json").read_text()) for d in ("0", "1")]
    assert [(f["frames"], f["updates"]) for f in finished] == [(1000, 1000)] * 2


def _wait_for_checkpoint(proc: subprocess.Popen, run: Path, sweep: Path, start: float) -> None:
    while not any(p.name.startswith("checkpoint-") for p in (run / "checkpoints").glob("*")):
        if proc.poll() is not None or time.monotonic() - start > 300:
            _finish(proc, sweep, timeout=1)
            pytest.fail(f"{run} wrote no checkpoint\n{_job_logs(sweep)}")
        time.sleep(0.2)


@pytest.mark.slow
def test_a_cancelled_job_checkpoints_and_returns_so_the_sweep_ends(slurm, tmp_path):
    """``scancel`` sends SIGTERM: the run checkpoints and, under submitit, returns instead of
    exiting 143, so submitit writes its result and the launcher does not wait forever."""
    sweep = tmp_path / "multirun"
    args = [*TINY_PENDULUM, "collector.frames_per_batch=200", "collector.total_frames=1000"]
    args += ["seed=0", "checkpoint_every=200", f"hydra.sweep.dir={sweep}"]
    start = time.monotonic()
    proc = _sweep(slurm, args, tmp_path)
    _wait_for_checkpoint(proc, sweep / "0", sweep, start)
    job = _job_id(sweep)
    slurm.client("scancel", job)
    out = _finish(proc, sweep)
    REPORT.append(f"cancelled job: {time.monotonic() - start:.0f} s")

    (stopped,) = [json.loads(line) for line in (sweep / "0" / "attempts.jsonl").open()][1:]
    assert stopped["event"] == "stopped" and stopped["signal"] == "SIGTERM"
    assert (sweep / "0" / "checkpoints" / f"checkpoint-{stopped['frame']:012d}").is_dir()
    assert not (sweep / "0" / "finished.json").exists()
    log = (sweep / ".submitit" / job / f"{job}_0_log.out").read_text()
    assert "Job completed successfully" in log, f"{log}\n{out[-2000:]}"
    (state,) = _states(slurm, job, {job: ["CANCELLED by 0"]})[job]
    assert state.startswith("CANCELLED")


def test_stop_signals_include_submitits_preemption_signal():
    assert set(stop_signals()) == {signal.SIGINT, signal.SIGTERM, signal.SIGUSR2}


@pytest.mark.parametrize(
    ("stopped_by", "resume", "handed_over"),
    [("SIGUSR2", "auto", True), ("SIGUSR2", None, False), ("SIGTERM", "auto", False)],
)
def test_a_stopped_job_hands_only_the_preemption_signal_back_to_submitit(
    stopped_by, resume, handed_over, monkeypatch, capsys
):
    monkeypatch.setenv("SUBMITIT_EXECUTOR", "slurm")
    seen = []
    previous = signal.signal(signal.SIGUSR2, lambda number, frame: seen.append(number))
    try:  # stands in for submitit's checkpoint_and_try_requeue
        end_stopped_job(stopped_by, resume)
    finally:
        signal.signal(signal.SIGUSR2, previous)
    assert seen == ([signal.SIGUSR2] if handed_over else [])
    err = capsys.readouterr().err
    assert ("not requeued" in err) is (stopped_by == "SIGUSR2" and not resume), err


def test_a_cluster_left_by_an_interrupted_session_is_stopped_by_the_next(tmp_path):
    # What a pytest killed during the Slurm tests leaves: a cluster directory whose owner is
    # gone, and a daemon whose environment names that cluster's slurm.conf.
    stale = tmp_path / f"{PREFIX}stale"
    (stale / "etc").mkdir(parents=True)
    dead = subprocess.Popen(["true"])
    dead.wait()
    (stale / OWNER).write_text(f"{dead.pid}\n")
    env = {**os.environ, "SLURM_CONF": str(stale / "etc" / "slurm.conf")}
    daemon = subprocess.Popen(["sleep", "300"], env=env)
    # Popen returns once exec has begun, which can be before the kernel has set the new
    # image's environment in /proc (then a sweep finds no daemon to SIGTERM, and SIGKILLs it
    # later); a daemon left by a session has long had it.
    deadline = time.monotonic() + 10
    while daemon.pid not in _daemons_of(stale) and time.monotonic() < deadline:
        time.sleep(0.01)
    live = tmp_path / f"{PREFIX}live"  # a running session's cluster: left alone
    live.mkdir()
    (live / OWNER).write_text(f"{os.getpid()}\n")
    try:
        assert sweep_stale_clusters(tmp_path) == [stale]
        assert daemon.wait(timeout=30) == -signal.SIGTERM
        assert not stale.exists() and live.is_dir()
    finally:
        if daemon.poll() is None:
            daemon.kill()
