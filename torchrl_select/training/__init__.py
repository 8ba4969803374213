"""Training on TorchRL's parts: builders, the loop, and the structured-config schema.

Importing this package registers the schema in Hydra's ConfigStore (see ``schema``).
"""

from torchrl_select.training.config import SCHEMA_NAME, TrainConfig, register_schema, validate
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
