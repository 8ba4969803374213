"""What several test files share: the repository's config, composed in-process, the tiny-run
configs, and reading a run's metrics."""

from __future__ import annotations

import io
import logging
import os
import runpy
import signal
import subprocess
import sys
import tempfile
import time
import traceback
import warnings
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


def run_forked(
    script: Path, args: list[str], *, cwd: Path, env: dict | None = None, timeout: float = 300
) -> subprocess.CompletedProcess:
    """``python script *args`` in ``cwd`` with ``env`` (default: this one with
    ``OMP_NUM_THREADS=1``), run in a fork of this process: ``subprocess.run(...,
    capture_output=True, text=True)`` without importing torch and TorchRL again (about 6 s of
    CPU a run).

    The child is a process of its own (exit code, signals, locks, working directory and
    environment are its own) and runs the script as ``__main__``. What a fresh interpreter
    would catch and a fork cannot (an import the script forgot, that this process made) is
    left to the tests that run each entry point as a real subprocess.
    """
    env = {**os.environ, "OMP_NUM_THREADS": "1"} if env is None else env
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        pid = os.fork()
        if pid == 0:  # the child: never returns into pytest
            code = 1
            try:
                code = _run_child(script, args, cwd, env, out.fileno(), err.fileno())
            finally:
                os._exit(code)
        end = time.monotonic() + timeout
        while (done := os.waitpid(pid, os.WNOHANG))[0] == 0:
            if time.monotonic() > end:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                raise subprocess.TimeoutExpired([str(script), *args], timeout)
            time.sleep(0.05)
        out.seek(0), err.seek(0)
        stdout, stderr = (f.read().decode(errors="replace") for f in (out, err))
    return subprocess.CompletedProcess(
        [sys.executable, str(script), *args], os.waitstatus_to_exitcode(done[1]), stdout, stderr
    )


def _run_child(script: Path, args: list[str], cwd: Path, env: dict, out: int, err: int) -> int:
    """The forked child's half of :func:`run_forked`: pytest's streams, logging, warnings and
    signal handlers are put back to what a fresh interpreter has, then the script runs."""
    os.dup2(os.open(os.devnull, os.O_RDONLY), 0)
    os.dup2(out, 1)
    os.dup2(err, 2)
    sys.stdin = sys.__stdin__ = io.TextIOWrapper(io.FileIO(0, "r", closefd=False))
    sys.stdout = sys.__stdout__ = io.TextIOWrapper(
        io.FileIO(1, "w", closefd=False), write_through=True
    )
    sys.stderr = sys.__stderr__ = io.TextIOWrapper(
        io.FileIO(2, "w", closefd=False), write_through=True
    )
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGUSR2):
        signal.signal(sig, signal.default_int_handler if sig == signal.SIGINT else signal.SIG_DFL)
    root = logging.getLogger()
    for handler in root.handlers[:]:  # pytest's capture handlers
        root.removeHandler(handler)
    warnings.resetwarnings()  # pytest's filters; the interpreter's own defaults come back
    warnings.showwarning = _show_warning
    for category in (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning):
        warnings.simplefilter("ignore", category)
    warnings.filterwarnings("default", category=DeprecationWarning, module="__main__")
    os.chdir(cwd)
    os.environ.clear()
    os.environ.update(env)
    from hydra.core.global_hydra import GlobalHydra

    GlobalHydra.instance().clear()
    sys.argv = [str(script), *args]
    sys.path.insert(0, str(Path(script).resolve().parent))  # as `python script` does
    try:
        runpy.run_path(str(script), run_name="__main__")
        code = 0
    except SystemExit as stop:
        code = stop.code if isinstance(stop.code, int) else (stop.code is not None)
        if isinstance(stop.code, str):
            print(stop.code, file=sys.stderr)
    except BaseException:
        traceback.print_exc()
        code = 1
    import multiprocessing.util

    multiprocessing.util._exit_function()  # the child's own finalizers (its semaphores) only
    logging.shutdown()
    sys.stdout.flush(), sys.stderr.flush()
    return code


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))
