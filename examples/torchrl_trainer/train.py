"""TorchRL's config-driven DDPG trainer with this library's sampler (see config.yaml).

python examples/torchrl_trainer/train.py

It writes into Hydra's run directory (``outputs/<date>/<time>``: the CSV logger's files under
``<exp_name>/scalars/``), and ends by comparing the sampled batches' mean |reward| with the
buffer's: what the selection did.
"""

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, open_dict

import torchrl_select.configs  # noqa: F401  (TorchRL's ConfigStore, plus topk_reward / interval_reward)

BATCHES = 20  # batches drawn at the end to compare with the whole buffer


def selection_summary(replay_buffer, batches: int = BATCHES) -> str:
    """The mean |reward| (the sampler's selection key) of ``batches`` sampled batches and of
    every stored transition."""
    key = getattr(replay_buffer.sampler, "selection_key", ("next", "reward"))
    stored = replay_buffer.storage[: len(replay_buffer)][key].abs().mean().item()
    with torch.no_grad():
        drawn = [replay_buffer.sample()[key].abs().mean() for _ in range(batches)]
    sampled = torch.stack(drawn).mean().item()
    return (
        f"mean |reward|: {sampled:.3f} in {batches} sampled batches of "
        f"{replay_buffer.batch_size}, {stored:.3f} in the buffer's {len(replay_buffer):,} "
        f"transitions ({sampled / stored:.2f}x)"
    )


@hydra.main(version_base="1.3", config_path=".", config_name="config")
def main(cfg: DictConfig) -> None:
    run_dir = HydraConfig.get().runtime.output_dir
    if cfg.logger.get("log_dir") is None:  # TorchRL's CSVLogger would write ./csv_logs/
        with open_dict(cfg):
            cfg.logger.log_dir = run_dir
    print(f"run directory: {run_dir}")
    trainer = hydra.utils.instantiate(cfg.trainer)
    print(f"replay buffer sampler: {trainer.replay_buffer.sampler!r}")
    trainer.train()
    print(selection_summary(trainer.replay_buffer))
    print(f"metrics: {cfg.logger.log_dir}/{cfg.logger.exp_name}/scalars")


if __name__ == "__main__":
    main()
