"""Which config a resume runs: the checkpoint's own, checked against the command line.

``resume=<run dir>`` continues a run with the config saved in its newest verified checkpoint.
A command line may restate that config (a relaunched sweep does, with its preset and
overrides); then every key it sets must agree with the saved one, even a key equal to the
default, and only :data:`RESUME_MAY_CHANGE` may differ. Every ``_target_`` of the saved config
is checked against the allow-list before anything could instantiate it
(:mod:`~torchrl_select.training.targets`).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from itertools import takewhile
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf
from torchrl.checkpoint import Checkpoint, CheckpointError, resume_config

from torchrl_select.training.checkpoint import ResumePoint
from torchrl_select.training.targets import CONF_DIR, check_targets, config_dirs

#: Keys a resume may change; any other difference from the checkpoint's config is an error.
RESUME_MAY_CHANGE = (
    "resume",
    "checkpoint_every",
    "collector.total_frames",
    "threads",
    "logger.progress_bar",
    "logger.plot",
    "logger.video",
)


def resume_run_config(
    cfg: DictConfig, point: ResumePoint, overrides: Sequence[str] | None = None
) -> DictConfig:
    """The config of the run ``cfg.resume`` names: its saved config plus allowed overrides.

    Under Hydra, ``resume=<run dir>`` alone continues the run as it was configured, and a
    command line that repeats the original overrides is accepted too. Every override typed,
    other than the keys in :data:`RESUME_MAY_CHANGE`, must agree with the saved config, even
    one equal to the default: ``key=value`` is compared at ``key``, ``group=option`` at every
    key the option sets. Outside Hydra (no ``overrides``), ``cfg`` itself is the request, all
    of it. A disagreement raises ``ValueError`` naming each key with its saved and requested
    value. Before that, every ``_target_`` of the saved config is checked against the
    allow-list (:func:`~torchrl_select.training.targets.check_targets`).

    Args:
        cfg: the config composed for this invocation (``resume`` set).
        point: the checkpoint the resume continues from
            (:func:`~torchrl_select.training.checkpoint.find_resume`).
        overrides: this invocation's command-line overrides. Defaults to Hydra's task
            overrides; outside a Hydra app, ``None`` means "all of ``cfg``".

    Returns:
        The config to run, with ``resume`` set.
    """
    path = point.checkpoint
    try:
        saved = Checkpoint.read_component(path, "config")
    except (KeyError, CheckpointError, OSError, ValueError) as err:
        raise ValueError(f"Checkpoint {str(path)!r} has no readable config: {err}") from err
    check_targets(saved, str(path))  # before anything could instantiate it
    if overrides is None:
        from hydra.core.hydra_config import HydraConfig

        if HydraConfig.initialized():
            overrides = list(HydraConfig.get().overrides.task)
    if overrides is None:  # a config built in code: all of it is the request
        _check_same_config(saved, OmegaConf.to_container(cfg, resolve=False), path)
        resumed = OmegaConf.create(saved)
        for key in RESUME_MAY_CHANGE:
            OmegaConf.update(resumed, key, OmegaConf.select(cfg, key), merge=False)
        return resumed
    allowed = [o for o in overrides if _override_key(o) in RESUME_MAY_CHANGE]
    typed = [o for o in overrides if _override_key(o) not in RESUME_MAY_CHANGE]
    if typed:  # the command line restates (part of) a config: it must agree
        keys = _typed_keys(typed, allowed)
        asked = _flat(OmegaConf.to_container(cfg, resolve=False))
        _check_same_config(_within(_flat(saved), keys), _within(asked, keys), path)
    resumed = resume_config(cfg, path, overrides=allowed)
    resumed.resume = str(cfg.resume)
    return resumed


def _within(flat: dict[str, Any], keys: set[str]) -> dict[str, Any]:
    """The entries of ``flat`` at or below any of ``keys``."""
    return {
        k: v for k, v in flat.items() if any(k == key or k.startswith(f"{key}.") for key in keys)
    }


@contextmanager
def _composer() -> Iterator[Any]:
    """Yields ``compose(overrides)`` on this run's primary config (Hydra's, or ``conf/``)."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.hydra_config import HydraConfig

    name = HydraConfig.get().job.config_name if HydraConfig.initialized() else "config"
    if GlobalHydra.instance().is_initialized():
        yield lambda overrides: compose(name, overrides)
        return
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        yield lambda overrides: compose(name, overrides)


def _typed_keys(typed: list[str], allowed: list[str]) -> set[str]:
    """The config keys the ``typed`` overrides set, whatever their values.

    ``key=value`` (and ``+key``, ``~key``) sets ``key``. ``group=option`` sets the group's
    node (``env``, or its ``@package``) whole, every key written in the option's file (a
    ``_global_`` preset's keys at the root) or in a config its defaults list pulls in, and
    every key whose value the option changes (composing with the option and without the group).
    """
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    parsed = OverridesParser.create().parse_overrides(typed)
    keys: set[str] = set()
    with _composer() as compose:

        def flat(overrides: list[str]) -> dict[str, Any]:
            return _flat(OmegaConf.to_container(compose(overrides), resolve=False))

        groups = set(GlobalHydra.instance().config_loader().list_groups(""))
        for line, override in zip(typed, parsed, strict=True):
            name = override.key_or_group
            if override.is_hydra_override():
                continue
            if name not in groups and "/" not in name:
                keys.add(name)
                continue
            option = override.value() if isinstance(override.value(), str) else None
            keys.update(_option_keys(name, option, override.package))
            try:
                with_option = flat([*allowed, line])
            except (HydraException, OmegaConfBaseException):  # it needs the other overrides:
                keys.update(flat([*allowed, *typed]))  # compare the whole config then
                continue
            try:
                without_option = flat([*allowed, f"~{name}"])
            except (HydraException, OmegaConfBaseException):  # a group that cannot be left out
                without_option = flat(allowed)
            keys.update(
                k
                for k in with_option.keys() | without_option.keys()
                if with_option.get(k, _ABSENT) != without_option.get(k, _ABSENT)
            )
    return keys


def _option_keys(
    group: str, option: str | None, package: str | None, _seen: frozenset[str] = frozenset()
) -> set[str]:
    """The group's package node, the keys written in ``<group>/<option>.yaml``, and those of
    every config its own ``defaults`` list pulls in (``- seed_study``, ``override /network:
    ddpg_paper``), so that a preset's key counts even where it equals the root default."""
    header = None
    written: set[str] = set()
    included: set[str] = set()
    for conf_dir in config_dirs():
        path = conf_dir / group / f"{option}.yaml"
        if option is None or not path.is_file() or str(path) in _seen:
            continue
        lines = path.read_text(encoding="utf-8").splitlines()
        comments = takewhile(lambda x: not x.strip() or x.lstrip().startswith("#"), lines)
        marks = (line.split("@package", 1)[1].strip() for line in comments if "@package" in line)
        header = next(marks, None)  # Hydra's '# @package' header, in the leading comments
        content = OmegaConf.to_container(OmegaConf.load(path), resolve=False)
        if isinstance(content, dict):
            written = set(_flat({k: v for k, v in content.items() if k != "defaults"}))
            for entry in content.get("defaults") or []:
                included |= _default_entry_keys(entry, group, _seen | {str(path)})
        break
    node = package or header or group.replace("/", ".")
    node = "" if node == "_global_" else node.removeprefix("_global_.")
    own = {f"{node}.{key}" if node else key for key in written} | ({node} if node else set())
    return own | included


def _default_entry_keys(entry: Any, group: str, seen: frozenset[str]) -> set[str]:
    """The keys one entry of a defaults list sets, read as Hydra does: a bare name is an
    option of the including config's own group, ``[override|optional] [/]group[@package]:
    option`` an option of another group (``/``: from the config root)."""
    if isinstance(entry, str):
        return set() if entry == "_self_" else _option_keys(group, entry, None, seen)
    if not isinstance(entry, dict) or len(entry) != 1:
        return set()
    ((key, option),) = entry.items()
    words = str(key).split()
    name, _, package_text = words[-1].partition("@")
    package = package_text or None
    if name.startswith("/"):
        name = name[1:]
    elif group:  # relative to the including config's group, as Hydra resolves it
        name = f"{group}/{name}"
    options = option if isinstance(option, list) else [option]
    keys: set[str] = set()
    for choice in options:
        keys |= _option_keys(name, choice if isinstance(choice, str) else None, package, seen)
    return keys


_ABSENT = object()


def _check_same_config(saved: dict, requested: dict, path: Path) -> None:
    a, b = _flat(saved), _flat(requested)
    diffs = [
        f"{key}: {a.get(key, '<absent>')!r} in the checkpoint, {b.get(key, '<absent>')!r} asked"
        for key in sorted(set(a) | set(b))
        if key not in RESUME_MAY_CHANGE and a.get(key) != b.get(key)
    ]
    if diffs:
        raise ValueError(
            f"Config key 'resume': the checkpoint {str(path)!r} was written by a different "
            "config:\n  " + "\n  ".join(diffs) + "\nResume with 'resume=<run dir>' alone (the "
            f"saved config) or with the original overrides; only {list(RESUME_MAY_CHANGE)} "
            "may change."
        )


def _override_key(override: str) -> str:
    return override.partition("=")[0].lstrip("+~")


def _flat(node: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(node, dict):
        out: dict[str, Any] = {}
        for key, value in node.items():
            out.update(_flat(value, f"{prefix}{key}."))
        return out
    return {prefix[:-1]: node}
