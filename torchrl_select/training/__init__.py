"""Training on TorchRL's parts: builders, the loop, and the structured-config schema.

Importing this package registers the schema in Hydra's ConfigStore (see ``schema``).
"""

from torchrl_select.training.build import Parts, build, instantiate_groups, resolve_device
from torchrl_select.training.evaluation import evaluate
from torchrl_select.training.learner import Learner, ddpg
from torchrl_select.training.loop import close, run, setup, train
from torchrl_select.training.progress import Progress, Timings
from torchrl_select.training.schema import SCHEMA_NAME, TrainConfig, register_schema, validate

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
