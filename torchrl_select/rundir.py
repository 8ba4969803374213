"""The run directory: every file a run leaves, named in one place, and the run's own record.

Training (:mod:`torchrl_select.training`) writes, checkpoint truncation rewrites, the export
copies and the analysis reads these files; all of them take the names from here:

* ``run.json`` (:data:`RUN_RECORD`) — written when the run starts: what the run is (algorithm,
  environment id, sampler arm and its arguments, seed, frame budget), the software (package
  versions, Python, git commit of the code or ``null``) and the machine (CPU model, cores);
* ``attempts.jsonl`` — one JSON line per start, resume, stop and end of the run;
* ``metrics/scalars/<name>.csv`` — TorchRL's ``CSVLogger(exp_name="metrics")``: ``step,value``
  lines, the step being collected frames; the eval return is ``metrics/scalars/eval/reward.csv``;
* ``batch_rewards.csv`` — the batches drawn just before each evaluation, one row per batch:
  ``frame``, then the absolute values of the key the sampler selects on, one per transition;
  the header names that key (:func:`batch_record_header`): ``frame,r0,...,r{N-1}`` for the
  reward (every reward sampler, and TorchRL's samplers), ``frame,<key>[0],...`` for another;
* ``checkpoints/`` — never exported (it holds the replay buffer);
* ``learning_curve.png``, ``video.mp4``, ``video_strip.png`` — pictures of the run;
* ``finished.json`` — written last, only by a completed run.

Hydra adds ``.hydra/`` (its ``config.yaml`` is the run's whole config). Runs exported before
``run.json`` existed carry ``environment.json`` instead (the exporting machine's versions and
CPU): :func:`record_from_config` builds their record from those two files.

The *arm* names the sampler by what it is, not by how it was chosen: the class (``uniform``,
``topk``, ``interval``), ``T``, then every argument that differs from the class's default. A
run launched from a notebook through ``torchrl_select.training.train.train(cfg, run_dir)`` is named
from ``cfg.sampler`` exactly like a Hydra job, so ``sampler=topk2`` and ``sampler=topk
sampler.T=2`` are one arm.

This module needs only the standard library (no torch), so any tool can read a run.

Examples:
    >>> arm_name({"_target_": "torchrl_select.TopKRewardSampler", "T": 2, "check_finite": True})
    'topk2'
    >>> arm_name({"_target_": "torchrl_select.IntervalSampler", "T": 3, "uniform_batches": 2})
    'interval3,uniform_batches=2'
    >>> arm_name({"_target_": "torchrl.data.RandomSampler"})
    'uniform'
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import subprocess
import warnings
from collections.abc import Mapping, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

RUN_RECORD = "run.json"
ATTEMPTS = "attempts.jsonl"
METRICS = "metrics"  # the CSV logger's experiment name: its files go to metrics/scalars/
SCALARS = "metrics/scalars"
EVAL_RETURN = "metrics/scalars/eval/reward.csv"
BATCH_REWARDS = "batch_rewards.csv"
CHECKPOINTS = "checkpoints"
CURVE = "learning_curve.png"
VIDEO = "video.mp4"
VIDEO_STRIP = "video_strip.png"
FINISHED = "finished.json"
HYDRA = ".hydra"
HYDRA_CONFIG = ".hydra/config.yaml"
ENVIRONMENT = "environment.json"  # runs exported before run.json: the exporter's machine
#: What the export copies: everything but checkpoints and videos.
EXPORTED = (HYDRA, METRICS, BATCH_REWARDS, RUN_RECORD, FINISHED, ATTEMPTS, CURVE)

#: Versions recorded in ``run.json``; this package's own version names the code of a wheel
#: install, where there is no git commit to record.
PACKAGES = (
    "torchrl_select",
    "torch",
    "torchrl",
    "tensordict",
    "gymnasium",
    "mujoco",
    "hydra-core",
    "numpy",
)
_ARM_BASES = {
    "RandomSampler": "uniform",
    "TopKRewardSampler": "topk",
    "TopKSampler": "topk",
    "IntervalSampler": "interval",
}
#: Constructor defaults of the samplers above (tests/training/test_rundir.py checks them): arguments
#: at these values are left out of the arm name.
SAMPLER_DEFAULTS: dict[str, Any] = {
    "T": 2,
    "reward_key": ["next", "reward"],
    "absolute": True,
    "selected_batches": 1,
    "uniform_batches": 1,
    "check_finite": True,
    "return_info": False,
}


#: The key ``batch_rewards.csv`` records for reward samplers, dotted; its columns are ``r<i>``.
REWARD = "next.reward"


def batch_record_header(key: str | Sequence[str], batch_size: int) -> list[str]:
    """The header of ``batch_rewards.csv`` for a stored ``key`` (a nested key as a tuple).

    Examples:
        >>> batch_record_header(("next", "reward"), 2)
        ['frame', 'r0', 'r1']
        >>> batch_record_header(("next", "episode_reward"), 2)
        ['frame', 'next.episode_reward[0]', 'next.episode_reward[1]']
    """
    name = key if isinstance(key, str) else ".".join(key)
    if name == REWARD:
        return ["frame", *(f"r{i}" for i in range(batch_size))]
    return ["frame", *(f"{name}[{i}]" for i in range(batch_size))]


def batch_record_key(header: Sequence[str]) -> str:
    """The dotted key a ``batch_rewards.csv`` header names (:func:`batch_record_header`).

    Examples:
        >>> batch_record_key(["frame", "r0", "r1"])
        'next.reward'
        >>> batch_record_key(["frame", "td_error[0]"])
        'td_error'

    Raises:
        ValueError: ``header`` is no such header.
    """
    if len(header) < 2 or header[0] != "frame":
        raise ValueError(f"not a {BATCH_REWARDS} header: {list(header)[:3]}")
    first = header[1]
    if first == "r0":
        return REWARD
    if not first.endswith("[0]"):
        raise ValueError(f"not a {BATCH_REWARDS} header: {list(header)[:3]}")
    return first.removesuffix("[0]")


def arm_name(sampler: Mapping[str, Any]) -> str:
    """The arm of a sampler config node (``_target_`` and arguments); see the module docstring."""
    cls = str(sampler.get("_target_", "")).rsplit(".", 1)[-1]
    base = _ARM_BASES.get(cls, cls or "unknown")
    args = {k: list(v) if isinstance(v, tuple) else v for k, v in sampler.items()}
    if base in ("topk", "interval"):
        base += str(args.pop("T", SAMPLER_DEFAULTS["T"]))
    extra = [
        f"{k}={v}"
        for k, v in sorted(args.items())
        if not k.startswith("_") and SAMPLER_DEFAULTS.get(k, object()) != v
    ]
    return ",".join([base, *extra])


def describe(config: Mapping[str, Any]) -> dict[str, Any]:
    """What a run is, from its whole config (``.hydra/config.yaml`` or the composed config).

    Examples:
        >>> config = {"seed": 1, "env": {"name": "Pendulum-v1"}, "collector": {"total_frames": 400},
        ...           "algo": {"_target_": "torchrl_select.training.parts.sac"},
        ...           "sampler": {"_target_": "torchrl.data.RandomSampler"},
        ...           "logger": {"eval_episodes": 10}}
        >>> describe(config)["algorithm"], describe(config)["arm"]
        ('sac', 'uniform')
    """
    sampler = dict(config.get("sampler") or {})
    return {
        "algorithm": str((config.get("algo") or {}).get("_target_", "ddpg")).rsplit(".", 1)[-1],
        "env": (config.get("env") or {}).get("name"),
        "arm": arm_name(sampler),
        "sampler": {
            "class": sampler.get("_target_"),
            "args": {k: v for k, v in sampler.items() if not k.startswith("_")},
        },
        "seed": config.get("seed"),
        "total_frames": (config.get("collector") or {}).get("total_frames"),
        "eval_episodes": (config.get("logger") or {}).get("eval_episodes"),
    }


def code_commit() -> str | None:
    """The git commit of this package's checkout (with ``+dirty`` when edited), else ``None``."""
    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True, text=True
        )
        dirty = subprocess.run(
            ["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no", "."],
            capture_output=True,
            text=True,
        )
    except OSError:  # no git on this machine
        return None
    if head.returncode != 0:  # an installed wheel, not a checkout
        return None
    return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _version(name: str) -> str | None:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def this_machine(code: str | None = None) -> dict[str, Any]:
    """The ``software`` and ``machine`` parts of a record, for the running process."""
    return {
        "software": {
            "packages": {name: _version(name) for name in PACKAGES},
            "python": platform.python_version(),
            "code": code,
        },
        "machine": {
            "cpu": _cpu_model(),
            "cpu_count": os.cpu_count(),
            "platform": platform.platform(),
        },
    }


def record_from_config(
    config: Mapping[str, Any], environment: Mapping[str, Any] | None, code: str | None
) -> dict[str, Any]:
    """The record of a run made before ``run.json``: its config and ``environment.json``.

    Examples:
        >>> record = record_from_config({"seed": 0}, None, None)
        >>> record["run"]["arm"], record["machine"]["cpu"], record["software"]["code"]
        ('unknown', None, None)
    """
    env = environment or {}
    return {
        "run": describe(config),
        "software": {k: env.get(k) for k in ("packages", "python")} | {"code": code},
        "machine": {k: env.get(k) for k in ("cpu", "cpu_count", "platform")},
        "source": f"migrated from {HYDRA_CONFIG}" + (f" and {ENVIRONMENT}" if env else ""),
    }


def write_atomic(path: str | Path, text: str) -> Path:
    """Writes ``text`` to ``path`` through a temporary file in the same folder and a rename.

    A run can be cut off at any moment (a killed job, a full disk): the file is then either
    its old self or wholly new, never empty or half written.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with tmp.open("w") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def write_record(run_dir: str | Path, record: Mapping[str, Any]) -> Path:
    """Writes ``run.json`` atomically (:func:`write_atomic`); returns its path."""
    return write_atomic(Path(run_dir) / RUN_RECORD, json.dumps(record, indent=1) + "\n")


def read_record(run_dir: str | Path) -> dict[str, Any] | None:
    """The parsed ``run.json``, or ``None`` when the run has none (``ValueError`` if broken)."""
    path = Path(run_dir) / RUN_RECORD
    if not path.is_file():
        return None
    record = json.loads(path.read_text())
    if not isinstance(record, dict) or not isinstance(record.get("run"), dict):
        raise ValueError(f"{RUN_RECORD} has no 'run' object")
    return record


def copy_regular(path: Path, dest: Path) -> None:
    """Copies ``path`` (a file, or a folder recursively) to ``dest``: regular files only.

    ``shutil.copytree`` and ``copy2`` copy what a symbolic link points to, so a link in a run
    (to ``/etc/passwd``, say) would land as a real file where results are published. Here a
    link, or anything that is neither a file nor a folder, is skipped with a warning naming it.
    """
    if path.is_symlink() or (path.exists() and not (path.is_dir() or path.is_file())):
        kind = "a symbolic link" if path.is_symlink() else "not a regular file"
        warnings.warn(f"export: {path} is {kind}; not copied.", stacklevel=2)
        return
    if path.is_file():
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(path, dest, follow_symlinks=False)
    elif path.is_dir():
        dest.mkdir(parents=True, exist_ok=True)
        for child in sorted(path.iterdir()):
            copy_regular(child, dest / child.name)
