"""TorchRL's config-driven DDPG trainer with this library's sampler (see config.yaml).

python examples/torchrl_trainer/train.py
"""

import hydra
from omegaconf import DictConfig

import torchrl_select.configs  # noqa: F401  (TorchRL's ConfigStore, plus topk_reward / interval_reward)


@hydra.main(version_base="1.3", config_path=".", config_name="config")
def main(cfg: DictConfig) -> None:
    trainer = hydra.utils.instantiate(cfg.trainer)
    print(f"replay buffer sampler: {trainer.replay_buffer.sampler!r}")
    trainer.train()


if __name__ == "__main__":
    main()
