"""Training on TorchRL's parts: the Hydra app, the config schema, the loop and its records.

Importing this package registers the schema in Hydra's ConfigStore and imports no torch, so the
entry point (``app``) can check a command line's config first. Import from the submodules:
``from torchrl_select.training.train import train``.
"""

from torchrl_select.training.config import SCHEMA_NAME, ConfigError, TrainConfig, validate

__all__ = ["SCHEMA_NAME", "ConfigError", "TrainConfig", "validate"]
