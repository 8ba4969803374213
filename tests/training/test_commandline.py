"""What a user sees when the command line is wrong, or when a run is stopped: one short message."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
from _tiny import CONF, ROOT

from torchrl_select.training.app import config_error

SCRIPT = ROOT / "examples" / "ddpg_halfcheetah.py"
#: Seconds a subprocess may take: generous, since a loaded machine is slow, not wrong.
TIMEOUT = 1800
HEAVY = {"torch", "torchrl", "tensordict", "mujoco"}  # the imports a config check must not pay
PENDULUM = ["env=pendulum", "collector.total_frames=1000", "collector.init_random_frames=200",
            "collector.frames_per_batch=200", "replay_buffer.size=2000", "optim.batch_size=32",
            "logger.eval_iter=200", "logger.eval_episodes=1", "logger.progress_bar=false",
            "logger.plot=false"]  # fmt: skip


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (
            ["optim.batchsize=64"],
            "Config key 'optim.batchsize' does not exist. Did you mean 'optim.batch_size'? 'optim' "
            "has the keys actor_lr, ",
        ),
        (["seeed=1"], "Config key 'seeed' does not exist. Did you mean 'seed'? The top level"),
        (
            ["sampler=uniform", "sampler.T=2"],
            "Config key 'sampler.T' does not exist. 'sampler' (torchrl.data.RandomSampler) takes "
            "no keys. Another option of the group may have it: sampler=<option>.",
        ),
        (
            ["sampler=topk", "sampler.T=0"],
            "Config group 'sampler' (torchrl_select.TopKRewardSampler): T must be an int >= 1, "
            "got 0.",
        ),
        (
            ["optim.batch_size=abc"],
            "Error merging override optim.batch_size=abc: Value 'abc' of type 'str' could not be "
            "converted to Integer",
        ),
        (
            ["device=cuda:7"],
            "Config key 'device=cuda:7': no such device on this machine; allowed here: auto, cpu",
        ),
        (["seed=-1"], "Config key 'seed' must be in [0, 4294957295]"),
        # (TorchRL's ConfigStore, once imported, adds its own sampler options to the list.)
        (["sampler=nope"], "Could not find 'sampler/nope'. Available options in 'sampler': "),
        (
            ["optim.critic_lr=inf"],
            "Config key 'optim.critic_lr' must be a finite number > 0, got inf.",
        ),  # fmt: skip
        (
            ["optim.utd_ratio=1e9"],
            "Config key 'optim.utd_ratio' must be a finite number in (0, 1000], got 1000000000.0.",
        ),  # fmt: skip
        (
            ["threads=1000"],
            f"Config key 'threads' must be at most the {os.cpu_count()} CPUs of "
            "this machine (os.cpu_count()), got 1000.",
        ),  # fmt: skip
        (
            ["sampler=topk", "sampler.T=70000", "optim.batch_size=256"],
            "Config keys 'sampler.T' (70000) x 'optim.batch_size' (256) = 17,920,000 candidates",
        ),
        (
            ["env.name=NoSuchEnv-v0"],
            "Config key 'env.name=NoSuchEnv-v0': Gymnasium has no such environment.",
        ),
        (
            ["device=cude"],
            "Config key 'device' must be auto, cpu, cuda, cuda:<index> or mps, got 'cude'.",
        ),
    ],
    ids=[
        "typo",
        "top_level_typo",
        "key_of_another_option",
        "value",
        "type",
        "device",
        "seed",
        "option",
        "lr",
        "utd_ratio",
        "threads",
        "candidates",
        "env",
        "device_name",
    ],  # fmt: skip
)
def test_a_bad_command_line_gets_one_message_naming_the_key(overrides, message):
    got = config_error(overrides, str(CONF))
    print(got)
    assert got is not None and got.startswith(message)
    assert "use +" not in got and (
        "topk2, " in got or "nope" not in message
    )  # never Hydra's "To append to your config use +key=value"


def test_a_resume_is_checked_against_its_saved_config_not_the_defaults():
    # total_frames=600 is below the default init_random_frames (25,000), but the run's saved
    # config may have fewer: the check leaves values to the resume, which reads that config.
    assert config_error(["resume=/some/run", "collector.total_frames=600"], str(CONF)) is None
    unknown = config_error(["resume=/some/run", "collector.total_frame=600"], str(CONF))
    assert unknown.startswith("Config key 'collector.total_frame' does not exist.")


def test_a_good_command_line_has_no_error():
    assert config_error(["sampler=topk", "sampler.T=2", "seed=3"], str(CONF)) is None


def test_the_check_of_a_bad_value_imports_no_torch():
    # A config error shows in seconds: validation runs before torch, TorchRL and MuJoCo load.
    # Gymnasium (NumPy) is imported only to look up an env id.
    bad = [["optim.batch_size=0"], ["device=cude"], ["env.name=NoSuchEnv-v0"]]
    probe = (
        "import sys; from torchrl_select.training.app import config_error, CONF_DIR\n"
        f"for overrides in {bad}:\n"
        f"    print(config_error(overrides, str(CONF_DIR)), sorted(sys.modules.keys() & {HEAVY}))"
    )
    cmd = [sys.executable, "-c", probe]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT)
    assert out.returncode == 0, out.stderr[-2000:]
    print(out.stdout)
    said = ["'optim.batch_size' must be > 0", "'device' must be auto, cpu",
            "'env.name=NoSuchEnv-v0': Gymnasium has no"]  # fmt: skip
    lines = out.stdout.splitlines()
    assert len(lines) == len(said)
    for line, start in zip(lines, said, strict=True):  # each its message, and no heavy import
        assert line.startswith(f"Config key {start}") and line.endswith(" []")


def _script(args, **kwargs):
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    env.pop("HYDRA_FULL_ERROR", None)
    return subprocess.Popen([sys.executable, str(SCRIPT), *args], env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, **kwargs)  # fmt: skip


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["optim.batchsize=64"], "error: Config key 'optim.batchsize' does not exist."),
        (
            ["env.name=NoSuchEnv-v0"],
            "error: Config key 'env.name=NoSuchEnv-v0': Gymnasium has no such environment.",
        ),
        (["sampler=topk", "sampler.T=70000"], "error: Config keys 'sampler.T' (70000) x 'optim."),
        (["device=cude"], "error: Config key 'device' must be auto, cpu, cuda, cuda:<index> or "),
    ],
)
def test_the_script_prints_one_line_and_exits_2(tmp_path, args, message):
    proc = _script([*args, f"hydra.run.dir={tmp_path}"], cwd=tmp_path)
    _, err = proc.communicate(timeout=TIMEOUT)
    lines = [line for line in err.splitlines() if line.strip() and "[torchrl]" not in line]
    print(err)
    assert proc.returncode == 2 and lines == [lines[0]] and lines[0].startswith(message)


@pytest.mark.slow
def test_no_mujoco_log_file_or_deprecation_warning_in_the_working_directory(tmp_path):
    # HalfCheetah's own asset triggers MuJoCo's 'settotalmass' warning: routed to the run's log.
    proc = _script(["collector.total_frames=1000", "collector.init_random_frames=1000",
                    "logger.eval_episodes=1", "logger.eval_iter=1000", "checkpoint_every=0",
                    "logger.progress_bar=false", f"hydra.run.dir={tmp_path / 'run'}"],
                   cwd=tmp_path)  # fmt: skip
    out, err = proc.communicate(timeout=TIMEOUT)
    assert proc.returncode == 0, err[-2000:]
    assert "settotalmass" not in out + err
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


@pytest.mark.slow
def test_a_stopped_run_says_where_it_stopped_and_how_to_resume(tmp_path):
    run_dir = tmp_path / "run"
    proc = _script([*PENDULUM, "checkpoint_every=200", f"hydra.run.dir={run_dir}"], cwd=tmp_path)
    deadline = time.monotonic() + TIMEOUT
    while not list((run_dir / "checkpoints").glob("checkpoint-*")):
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=TIMEOUT)
    print(err[-500:])
    assert proc.returncode == 128 + signal.SIGTERM
    assert "Stopped by SIGTERM at frame " in err and "; checkpoint " in err
    assert f"resume={run_dir}" in err


@pytest.mark.slow
def test_a_buffer_too_large_for_memory_stops_the_run_before_it_collects(tmp_path):
    run_dir = tmp_path / "run"
    proc = _script([*PENDULUM, "replay_buffer.size=1000000000000", f"hydra.run.dir={run_dir}"],
                   cwd=tmp_path)  # fmt: skip
    out, err = proc.communicate(timeout=TIMEOUT)
    lines = [line for line in err.splitlines() if line.strip() and "[torchrl]" not in line]
    print(out, err)
    assert proc.returncode == 2 and len(lines) == 1
    assert lines[0].startswith("error: Config key 'replay_buffer.size' (1,000,000,000,000 ")
    assert out.startswith(f"run directory: {run_dir}\n")
    assert not (run_dir / "attempts.jsonl").exists()  # no attempt started: nothing collected
    log = (run_dir / "ddpg_pendulum.log").read_text()
    assert "[ERROR] - error: Config key 'replay_buffer.size'" in log
