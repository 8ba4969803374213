"""What a saved config may name as code: the exact ``_target_`` allow-list of resume.

Resuming instantiates the ``_target_`` entries of the config saved in the checkpoint, so
before Hydra imports anything, :func:`check_targets` compares every ``_target_`` string of
that config, at any depth, with :func:`allowed_targets`: the ``_target_`` values written in
this install's ``conf/`` YAML files and in the nodes of Hydra's ConfigStore once TorchRL's
trainer configs and this package's sampler nodes are registered. Anything else is refused,
naming it.

A run that uses a class of your own resumes only if you say so: set the environment variable
``TORCHRL_SELECT_TRUSTED_TARGETS`` to a comma-separated list of module prefixes
(``TORCHRL_SELECT_TRUSTED_TARGETS=mypkg.samplers`` allows ``mypkg.samplers.MySampler``).
"""

from __future__ import annotations

import functools
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, ListConfig, OmegaConf

from torchrl_select.training.configdir import CONF_DIR

TRUST_ENV = "TORCHRL_SELECT_TRUSTED_TARGETS"


def iter_targets(node: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """Yields ``(key, value)`` for every ``_target_`` entry below ``node`` (dicts and lists).

    Examples:
        >>> list(iter_targets({"a": {"_target_": "m.f", "x": [{"_target_": "m.g"}]}}))
        [('a._target_', 'm.f'), ('a.x.0._target_', 'm.g')]
    """
    if isinstance(node, DictConfig | ListConfig):
        node = OmegaConf.to_container(node, resolve=False)
    if isinstance(node, dict):
        for key, value in node.items():
            if key == "_target_":
                yield f"{prefix}{key}", value
            else:
                yield from iter_targets(value, f"{prefix}{key}.")
    elif isinstance(node, list):
        for index, value in enumerate(node):
            yield from iter_targets(value, f"{prefix}{index}.")


def _conf_targets(conf_dir: Path) -> set[str]:
    targets = set()
    for path in sorted(conf_dir.rglob("*.yaml")):
        content = OmegaConf.load(path)
        targets.update(v for _, v in iter_targets(content) if isinstance(v, str))
    return targets


def _store_targets() -> set[str]:
    from hydra.core.config_store import ConfigStore

    import torchrl_select.configs  # noqa: F401  registers TorchRL's trainer configs and ours

    def nodes(repo: dict) -> Iterator[Any]:
        for value in repo.values():
            yield from nodes(value) if isinstance(value, dict) else (value.node,)

    return {
        v
        for node in nodes(ConfigStore.instance().repo)
        for _, v in iter_targets(node)
        if isinstance(v, str)
    }


@functools.cache
def _allowed(conf_dirs: tuple[Path, ...]) -> frozenset[str]:
    targets = _store_targets()
    for conf_dir in conf_dirs:
        targets |= _conf_targets(conf_dir)
    return frozenset(targets)


def config_dirs() -> tuple[Path, ...]:
    """``conf/`` of this install, plus the file-based config sources of a running Hydra app."""
    dirs = [CONF_DIR]
    from hydra.core.hydra_config import HydraConfig

    if HydraConfig.initialized():
        for source in HydraConfig.get().runtime.config_sources:
            if source.provider != "hydra" and source.schema == "file":
                dirs.append(Path(source.path))
    return tuple(dict.fromkeys(d.resolve() for d in dirs if d.is_dir()))


def allowed_targets() -> frozenset[str]:
    """The ``_target_`` strings resume instantiates without an opt-in.

    Examples:
        >>> allowed = allowed_targets()
        >>> "torchrl_select.TopKRewardSampler" in allowed, "torch.load" in allowed
        (True, False)
    """
    return _allowed(config_dirs())


def trusted_prefixes() -> tuple[str, ...]:
    """The module prefixes named in ``TORCHRL_SELECT_TRUSTED_TARGETS`` (none when unset).

    Raises:
        ValueError: an entry is not a dotted Python name.
    """
    prefixes = tuple(p.strip() for p in os.environ.get(TRUST_ENV, "").split(",") if p.strip())
    for prefix in prefixes:
        if not all(part.isidentifier() for part in prefix.split(".")):
            raise ValueError(
                f"Environment variable {TRUST_ENV}: {prefix!r} is not a module prefix; give "
                "comma-separated dotted names, e.g. 'mypkg.samplers,otherpkg'."
            )
    return prefixes


def check_targets(config: Any, source: str) -> None:
    """Raises ``ValueError`` naming every ``_target_`` of ``config`` that resume may not import.

    Args:
        config: the saved config (a dict or an OmegaConf node).
        source: where it came from, for the message (the checkpoint's path).
    """
    found = list(iter_targets(config))
    if not found:
        return
    allowed, prefixes = allowed_targets(), trusted_prefixes()

    def trusted(target: Any) -> bool:
        if not isinstance(target, str):
            return False
        return target in allowed or any(target == p or target.startswith(f"{p}.") for p in prefixes)

    refused = [(key, value) for key, value in found if not trusted(value)]
    if refused:
        listed = "\n  ".join(f"{key}: {value!r}" for key, value in refused)
        raise ValueError(
            f"Config key 'resume': the config saved in {source!r} names code that resume does "
            f"not import:\n  {listed}\nResume instantiates only the _target_s of this "
            f"install's conf/ and of TorchRL's ConfigStore nodes ({len(allowed)} names, e.g. "
            "'torchrl_select.TopKRewardSampler'). To resume a run that uses your own class, "
            f"name its module prefix in the environment variable {TRUST_ENV} (comma-separated, "
            f"e.g. {TRUST_ENV}=mypkg.samplers)."
        )
