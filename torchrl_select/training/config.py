"""The training config: the schema, its validation, and where this install's configs are.

The YAML files (``conf/``; inside the wheel, ``torchrl_select/conf``: :data:`CONF_DIR`) are
merged onto the dataclasses below (:data:`SCHEMA_NAME` heads ``conf/config.yaml``'s defaults),
so an unknown key or a value of the wrong type fails at composition, naming the key. Range
checks are declared next to each field and run by :func:`validate` before anything is built.
The groups (:data:`GROUPS`) are ``_target_`` nodes.
"""

from __future__ import annotations

import difflib
import importlib.util
import math
import os
import re
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig, OmegaConf

SCHEMA_NAME = "torchrl_select_train_schema"
# Not mlflow or trackio: TorchRL's get_logger cannot rebuild them from a checkpoint's state,
# so a resumed run could not continue them (records.make_logger).
LOGGER_BACKENDS = ("csv", "tensorboard", "wandb", "none", "")
STORAGES = ("lazy_tensor", "lazy_memmap")
GROUPS = ("sampler", "exploration", "network", "algo")  #: the config groups of ``_target_`` nodes
BACKEND_MODULES = {"tensorboard": "tensorboard", "wandb": "wandb"}
AUTO_RESUME = "auto"  #: ``resume=auto``: continue this run directory if it holds a checkpoint
EVAL_SEED_OFFSET = 10_000  # the evaluation env's seed is seed + this
#: NumPy (Gymnasium's env generators, the global RNG state) takes seeds below 2**32.
MAX_SEED = 2**32 - 1 - EVAL_SEED_OFFSET


class ConfigError(ValueError):
    """A config value or key that cannot run; the message (one line: the entry point prints it)
    names the key and what is allowed."""


# A check is (rule, predicate): a value that fails it is refused as "must be <rule>".
POSITIVE = ("> 0", lambda v: v > 0)
NON_NEGATIVE = (">= 0", lambda v: v >= 0)
UNIT = ("in [0, 1]", lambda v: 0.0 <= v <= 1.0)
UNIT_OPEN = ("in (0, 1)", lambda v: 0.0 < v < 1.0)
FINITE_POSITIVE = ("a finite number > 0", lambda v: math.isfinite(v) and v > 0)
FINITE_NON_NEGATIVE = ("a finite number >= 0", lambda v: math.isfinite(v) and v >= 0)
#: ``optim.utd_ratio`` at most: 1000 updates per collected frame. High-UTD methods use about 20
#: (REDQ) to a few hundred; beyond this a run would not end (``1e9`` is a typo, not a method).
MAX_UTD_RATIO = 1000
UTD_RATIO = (
    f"a finite number in (0, {MAX_UTD_RATIO}]",
    lambda v: math.isfinite(v) and 0 < v <= MAX_UTD_RATIO,
)
#: At most this many candidates (``sampler.T * optim.batch_size``) per batch: the cap of
#: :class:`~torchrl_select.TopKRewardSampler` (``torchrl_select.topk.MAX_CANDIDATES``, equal by a
#: test), restated here so that the check runs before torch is imported.
MAX_CANDIDATES = 2**24
#: The devices the trainer takes, checked before torch is imported (``parts.resolve_device``).
DEVICE = (
    "auto, cpu, cuda, cuda:<index> or mps",
    lambda v: re.fullmatch(r"auto|cpu|mps|cuda(:[0-9]+)?", str(v)) is not None,
)


def _num(default: Any, check: tuple[str, Callable[[Any], bool]] | None = None) -> Any:
    return field(default=default, metadata={"check": check} if check else {})


def _one_of(default: str, allowed: tuple[str, ...]) -> Any:
    return _num(default, (f"one of {allowed}", lambda v: v in allowed))


@dataclass
class EnvConfig:
    """``env.*``: which Gymnasium task and how episodes are cut."""

    name: str = "HalfCheetah-v5"
    library: str = "gymnasium"
    max_episode_steps: int = _num(1000, POSITIVE)


@dataclass
class CollectorConfig:
    """``collector.*``: frame budget; ``total_frames`` includes the random frames.

    Learning starts with the collector batch that brings the frame count to
    ``init_random_frames`` (that batch already learns), as TorchRL's sota scripts count.
    """

    total_frames: int = _num(1_000_000, POSITIVE)
    init_random_frames: int = _num(25_000, NON_NEGATIVE)
    frames_per_batch: int = _num(1000, POSITIVE)
    num_envs: int = _num(1, POSITIVE)  # envs stepped together; frames count over all of them


@dataclass
class ReplayBufferConfig:
    """``replay_buffer.*``: capacity and storage kind (``lazy_tensor`` or ``lazy_memmap``)."""

    size: int = _num(1_000_000, POSITIVE)
    storage: str = _one_of("lazy_tensor", STORAGES)
    scratch_dir: str | None = None
    prefetch: int = _num(0, NON_NEGATIVE)


@dataclass
class OptimConfig:
    """``optim.*``: key names follow TorchRL's sota DDPG config where one exists."""

    batch_size: int = _num(256, POSITIVE)
    utd_ratio: float = _num(1.0, UTD_RATIO)
    actor_lr: float = _num(3e-4, FINITE_POSITIVE)
    critic_lr: float = _num(3e-4, FINITE_POSITIVE)
    weight_decay: float = _num(1e-4, FINITE_NON_NEGATIVE)
    critic_weight_decay: float | None = _num(None, FINITE_NON_NEGATIVE)
    gamma: float = _num(0.99, UNIT)
    loss_function: str = _one_of("l2", ("l1", "l2", "smooth_l1"))
    target_update_polyak: float = _num(0.995, UNIT_OPEN)
    policy_update_delay: int = _num(1, POSITIVE)  # TD3: actor and targets every this many updates
    adam_eps: float = _num(1e-8, FINITE_POSITIVE)
    fused: bool = True


@dataclass
class LoggerConfig:
    """``logger.*``: backend, evaluation cadence and progress bar."""

    backend: str | None = _one_of("csv", LOGGER_BACKENDS)
    project_name: str = "torchrl_select"
    exp_name: str = "ddpg"
    mode: str = "offline"
    eval_iter: int = _num(25_000, POSITIVE)
    eval_episodes: int = _num(10, POSITIVE)
    progress_bar: bool = True
    plot: bool = True
    video: bool = False  # end of run: mp4 clip + PNG strip of the noise-free policy (video.py)


@dataclass
class TrainConfig:
    """The whole training config (``conf/config.yaml``)."""

    seed: int = 0
    device: str = _num("auto", DEVICE)
    threads: int = _num(1, POSITIVE)
    compile: bool = False
    flush_denormal: bool = True
    checkpoint_every: int = _num(100_000, NON_NEGATIVE)  # frames; 0: only on SIGTERM/Ctrl-C
    resume: str | None = None  # a run directory to continue, or 'auto' (training/resume.py)
    env: EnvConfig = field(default_factory=EnvConfig)
    collector: CollectorConfig = field(default_factory=CollectorConfig)
    replay_buffer: ReplayBufferConfig = field(default_factory=ReplayBufferConfig)
    optim: OptimConfig = field(default_factory=OptimConfig)
    logger: LoggerConfig = field(default_factory=LoggerConfig)
    sampler: Any = None
    exploration: Any = None
    network: Any = None
    algo: Any = None


ConfigStore.instance().store(name=SCHEMA_NAME, node=TrainConfig)  # conf/config.yaml's first default


def _walk(schema: type, node: Any, prefix: str) -> None:
    names = {f.name for f in fields(schema)}
    for key in node:  # keys added with Hydra's ``+key=value`` bypass the schema's struct flag
        if key not in names:
            raise ConfigError(f"Config key '{prefix}{key}' is not in the schema ({sorted(names)}).")
    for f in fields(schema):
        value, key = node[f.name], f"{prefix}{f.name}"
        if is_dataclass(f.default_factory):  # a nested section such as ``optim``
            _walk(f.default_factory, value, key + ".")
            continue
        rule, ok = f.metadata.get("check", (None, None))
        if ok is not None and value is not None and not ok(value):
            raise ConfigError(f"Config key '{key}' must be {rule}, got {value!r}.")


def validate(cfg: DictConfig) -> None:
    """Checks the composed config's value ranges and cross-field rules; raises
    :class:`ConfigError` naming the key."""
    _walk(TrainConfig, cfg, "")
    c = cfg.collector
    if c.init_random_frames > c.total_frames:
        raise ConfigError(
            f"Config key 'collector.init_random_frames' ({c.init_random_frames}) must not "
            f"exceed 'collector.total_frames' ({c.total_frames})."
        )
    if c.frames_per_batch % c.num_envs:
        raise ConfigError(
            f"Config key 'collector.frames_per_batch' ({c.frames_per_batch}) must be a multiple "
            f"of 'collector.num_envs' ({c.num_envs})."
        )
    for group in GROUPS:
        node = cfg[group]
        if node is None or "_target_" not in node:
            raise ConfigError(f"Config group '{group}' needs an option with a '_target_'.")
    module = BACKEND_MODULES.get(cfg.logger.backend)
    if module is not None and importlib.util.find_spec(module) is None:
        raise ConfigError(
            f"Config key 'logger.backend={cfg.logger.backend}' needs the '{module}' package."
        )
    if OmegaConf.is_missing(cfg, "seed"):
        raise ConfigError("Config key 'seed' is missing.")
    if not 0 <= cfg.seed <= MAX_SEED:
        raise ConfigError(
            f"Config key 'seed' must be in [0, {MAX_SEED}] (NumPy seeds are below 2**32 and the "
            f"evaluation env uses seed + {EVAL_SEED_OFFSET}), got {cfg.seed}."
        )
    cpus = os.cpu_count() or 1
    if cfg.threads > cpus:
        raise ConfigError(
            f"Config key 'threads' must be at most the {cpus} CPUs of this machine "
            f"(os.cpu_count()), got {cfg.threads}."
        )
    rule, ok = FINITE_POSITIVE
    for key, value in cfg.algo.items():  # an algorithm's own rates, e.g. SAC's alpha_lr
        if str(key).endswith("_lr") and isinstance(value, (int, float)) and not ok(value):
            raise ConfigError(f"Config key 'algo.{key}' must be {rule}, got {value!r}.")
    T, batch_size = cfg.sampler.get("T"), cfg.optim.batch_size
    ours = str(cfg.sampler._target_).startswith("torchrl_select.")
    if ours and isinstance(T, int) and T * batch_size > MAX_CANDIDATES:
        raise ConfigError(
            f"Config keys 'sampler.T' ({T}) x 'optim.batch_size' ({batch_size}) = "
            f"{T * batch_size:,} candidates per batch; at most {MAX_CANDIDATES:,} (2**24) are "
            f"allowed: lower sampler.T or optim.batch_size."
        )
    updates = int(c.frames_per_batch * cfg.optim.utd_ratio)
    if updates < 1:
        raise ConfigError(
            f"Config key 'optim.utd_ratio' ({cfg.optim.utd_ratio}) gives {updates} updates per "
            f"collector batch of {c.frames_per_batch} frames ('collector.frames_per_batch'); "
            f"every batch needs at least one: utd_ratio >= 1 / frames_per_batch = "
            f"{1 / c.frames_per_batch:g}."
        )
    _check_env(cfg.env)


def unknown_env(name: str, err: Exception) -> ConfigError:
    """The error for an ``env.name`` that Gymnasium's registry lacks (``err``: Gymnasium's)."""
    import gymnasium

    near = difflib.get_close_matches(name, list(gymnasium.registry), n=3, cutoff=0.6)
    hint = f"Did you mean {', '.join(near)}?" if near else f"({err})"
    return ConfigError(f"Config key 'env.name={name}': Gymnasium has no such environment. {hint}")


def _check_env(env: DictConfig) -> None:
    """``env.name`` must be in Gymnasium's registry, looked up as ``gymnasium.make`` does
    (Gymnasium imports NumPy only). A ``module:Env-v0`` id is left to the job: checking it would
    import that module, code that a resumed run's config names."""
    if env.library != "gymnasium" or ":" in env.name:
        return
    import gymnasium
    from gymnasium.envs.registration import find_highest_version, parse_env_id

    try:
        namespace, name, version = parse_env_id(env.name)
        if version is None and find_highest_version(namespace, name) is not None:
            return  # no version: make takes the latest
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            gymnasium.spec(env.name)  # raises, saying why (NameNotFound, VersionNotFound, …)
    except gymnasium.error.Error as err:
        raise unknown_env(env.name, err) from err


#: The primary configs of the entry point (``--config-name``): DDPG, TD3, SAC.
PRIMARY_CONFIGS = ("config", "td3", "sac")
_PACKAGE = Path(__file__).resolve().parents[1]  # torchrl_select/


def find_conf_dir(package: Path = _PACKAGE) -> Path:
    """The config directory of the ``torchrl_select`` package directory ``package``:
    ``<package>/conf`` (an installed wheel), else ``<package>/../conf`` (a clone).

    Examples:
        >>> (find_conf_dir() / "config.yaml").is_file()
        True
    """
    candidates = (package / "conf", package.parent / "conf")
    for candidate in candidates:
        if (candidate / "config.yaml").is_file():
            return candidate
    where = " or ".join(str(c) for c in candidates)
    raise FileNotFoundError(
        f"torchrl_select's configs are missing: no config.yaml in {where}. Install the package "
        "from its wheel or from a clone of the repository (README.md, section Install)."
    )


CONF_DIR: Path = find_conf_dir()  #: this install's config directory
