"""Training on TorchRL's parts: builders, the loop, and the structured-config schema.

Importing this package registers the schema in Hydra's ConfigStore (see ``schema``). The
names below that need torch are imported on first use, so that the entry point can check a
command line's config before torch, TorchRL and MuJoCo are loaded (``app``).
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import TYPE_CHECKING

from torchrl_select.training.config import SCHEMA_NAME, TrainConfig, register_schema, validate

if TYPE_CHECKING:
    from torchrl_select.training.parts import (
        Learner,
        Parts,
        build,
        ddpg,
        instantiate_groups,
        resolve_device,
    )
    from torchrl_select.training.records import Progress, Timings
    from torchrl_select.training.train import close, evaluate, run, setup, train

register_schema()

__all__ = [
    "SCHEMA_NAME",
    "Learner",
    "Parts",
    "Progress",
    "Timings",
    "TrainConfig",
    "build",
    "close",
    "ddpg",
    "evaluate",
    "instantiate_groups",
    "register_schema",
    "resolve_device",
    "run",
    "setup",
    "train",
    "validate",
]

_HOMES = {
    **dict.fromkeys(
        ("Learner", "Parts", "build", "ddpg", "instantiate_groups", "resolve_device"), "parts"
    ),
    **dict.fromkeys(("Progress", "Timings"), "records"),
    **dict.fromkeys(("close", "evaluate", "run", "setup", "train"), "train"),
}


def __getattr__(name: str):
    if name in _HOMES:
        value = getattr(importlib.import_module(f"{__name__}.{_HOMES[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])


class _Package(types.ModuleType):
    """Keeps ``training.train`` the function: importing the submodule ``train`` would bind
    the package's attribute ``train`` to the module (as the eager imports did not)."""

    def __setattr__(self, name: str, value: object) -> None:
        if name == "train" and isinstance(value, types.ModuleType):
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
