"""A sampler of one's own needs no edit of the training loop.

The sampler below lives only in this test module. It selects on a key no sampler of this
package reads: ``("next", "episode_reward")``, the running return that TorchRL's
``RewardSum`` transform writes on every transition. Named by ``_target_`` in the config, it
trains end to end through :func:`torchrl_select.training.train.train`: the loop keeps that key in
the buffer (the sampler's ``selection_key``) and records its values in ``batch_rewards.csv``.
"""

from __future__ import annotations

import csv
import math
from typing import Any

import pytest
import torch
from _tiny import TINY_PENDULUM, compose
from omegaconf import OmegaConf
from torchrl.data.replay_buffers.samplers import Sampler
from torchrl.data.replay_buffers.storages import Storage

from torchrl_select.analysis.runs import load_run
from torchrl_select.training.train import train


class HighReturnSampler(Sampler):
    """Of ``2 * batch_size`` uniform candidates, keeps those with the highest running return."""

    selection_key = ("next", "episode_reward")  # read by the loop: stored, and recorded
    built: list[HighReturnSampler] = []  # the instances the run made, for the test to inspect

    def __init__(self, seed: int = 0) -> None:
        self.generator = torch.Generator().manual_seed(seed)
        self.draws = 0
        self.last_values: torch.Tensor | None = None
        HighReturnSampler.built.append(self)

    def sample(self, storage: Storage, batch_size: int) -> tuple[torch.Tensor, dict]:
        candidates = torch.randint(len(storage), (2 * batch_size,), generator=self.generator)
        scores = storage[candidates].get(self.selection_key).reshape(-1)
        kept = scores.topk(batch_size).indices
        self.draws += 1
        self.last_values = scores[kept]
        return candidates[kept], {}

    def _empty(self) -> None:
        pass

    def state_dict(self) -> dict[str, Any]:
        return {"draws": self.draws}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        self.draws = state_dict["draws"]

    def dumps(self, path: Any) -> None:
        raise NotImplementedError

    def loads(self, path: Any) -> None:
        raise NotImplementedError


@pytest.mark.slow
def test_a_sampler_of_the_test_module_trains_on_its_own_key(tmp_path):
    HighReturnSampler.built.clear()
    cfg = compose([*TINY_PENDULUM, "logger.backend=csv"])
    cfg.sampler = OmegaConf.create({"_target_": f"{__name__}.HighReturnSampler", "seed": 3})
    progress = train(cfg, tmp_path)

    (sampler,) = HighReturnSampler.built
    assert progress.frames == 400 and progress.updates == 300
    assert sampler.draws == progress.updates  # every update's batch came from it
    with (tmp_path / "batch_rewards.csv").open() as f:
        header, *rows = list(csv.reader(f))
    assert header == ["frame", *(f"next.episode_reward[{i}]" for i in range(32))]
    assert [row[0] for row in rows] == ["200", "400"]
    recorded = [float(v) for v in rows[-1][1:]]  # the last batch the sampler handed out
    expected = sampler.last_values.abs().tolist()
    print(f"recorded |episode_reward| of the last batch: mean {sum(recorded) / 32:.1f}")
    assert all(math.isclose(a, b, rel_tol=1e-5) for a, b in zip(recorded, expected, strict=True))
    notes = load_run(tmp_path).notes  # the analysis reads it, and keeps it out of the histogram
    assert any("records |next.episode_reward|, not the reward" in note for note in notes), notes
