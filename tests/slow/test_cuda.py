"""On a CUDA GPU: the samplers on a CUDA storage, tiny DDPG/TD3/SAC runs with ``device=cuda``,
checkpoint and resume there, and ``compile=true``. Skipped without a GPU; on a GPU host
``benchmarks/gpu_check.sh`` runs this file and then times training.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
import torch
from _tiny import ROOT, TINY_PENDULUM
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, RandomSampler, TensorDictReplayBuffer

from torchrl_select import IntervalSampler, TopKRewardSampler

pytestmark = pytest.mark.skipif(
    os.environ.get("TORCHRL_SELECT_TEST_DEVICE", "cuda") == "cuda"
    and not torch.cuda.is_available(),
    reason="needs a CUDA GPU",
)
SCRIPT = ROOT / "examples" / "ddpg_halfcheetah.py"
DEVICE = os.environ.get("TORCHRL_SELECT_TEST_DEVICE", "cuda")  # "cpu": the same checks, here
SAMPLERS = {
    "topk": lambda: TopKRewardSampler(T=2),
    "interval": lambda: IntervalSampler(T=2),
    "uniform": RandomSampler,
}


def _buffer(sampler, storage_device: str, generator_device: str | None):
    generator = None
    if generator_device is not None:
        generator = torch.Generator(device=generator_device).manual_seed(0)
    rb = TensorDictReplayBuffer(
        storage=LazyTensorStorage(10_000, device=storage_device),
        sampler=sampler,
        batch_size=256,
        generator=generator,
    )
    rewards = torch.randn(10_000, 1, generator=torch.Generator().manual_seed(1))
    rb.extend(TensorDict({("next", "reward"): rewards}, batch_size=[10_000]))
    return rb


@pytest.mark.parametrize("generator_device", [None, "cpu", DEVICE])
@pytest.mark.parametrize("name", sorted(SAMPLERS))
def test_samplers_draw_on_a_cuda_storage_whatever_the_generators_device(name, generator_device):
    rb = _buffer(SAMPLERS[name](), DEVICE, generator_device)
    batch = rb.sample()
    assert batch.device.type == DEVICE and batch.shape == (256,)


@pytest.mark.parametrize("name", ["topk", "interval"])
def test_kept_batches_on_cuda_match_the_cpu_paths_statistics(name):
    # The indices differ by design (another generator); what selection keeps must not.
    means = {}
    for device in ("cpu", DEVICE):
        rb = _buffer(SAMPLERS[name](), device, device)
        means[device] = (
            torch.stack([rb.sample()["next", "reward"].abs().mean().cpu() for _ in range(400)])
            .mean()
            .item()
        )
    print(f"{name}: mean |reward| kept, cpu {means['cpu']:.4f}, {DEVICE} {means[DEVICE]:.4f}")
    assert means[DEVICE] == pytest.approx(means["cpu"], rel=0.02)


def _train(tmp_path, *overrides: str, run_dir: str = "run") -> subprocess.CompletedProcess:
    args = [*TINY_PENDULUM, f"device={DEVICE}", "logger.backend=csv", f"hydra.run.dir={run_dir}"]
    return subprocess.run([sys.executable, str(SCRIPT), *args, *overrides], cwd=tmp_path,
                          capture_output=True, text=True, timeout=600,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})  # fmt: skip


def _evals(run_dir) -> str:
    return (run_dir / "metrics" / "scalars" / "eval" / "reward.csv").read_text()


@pytest.mark.parametrize("algo", ["ddpg", "td3", "sac"])
def test_tiny_runs_train_on_cuda(tmp_path, algo):
    done = _train(tmp_path, f"algo={algo}")
    assert done.returncode == 0, done.stderr[-3000:]
    finished = json.loads((tmp_path / "run" / "finished.json").read_text())
    assert finished["frames"] == 400 and _evals(tmp_path / "run")


def test_checkpoint_and_resume_on_cuda(tmp_path):
    whole = _train(tmp_path, "collector.total_frames=600", run_dir="whole")
    assert whole.returncode == 0, whole.stderr[-3000:]
    first = _train(tmp_path, "checkpoint_every=200", run_dir="cut")
    assert first.returncode == 0, first.stderr[-3000:]
    resumed = _train(tmp_path, f"resume={tmp_path / 'cut'}", "collector.total_frames=600",
                     run_dir="cut-resumed")  # fmt: skip
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert json.loads((tmp_path / "cut" / "finished.json").read_text())["frames"] == 600
    exact = _evals(tmp_path / "cut") == _evals(tmp_path / "whole")
    # CUDA kernels are not all deterministic: report, don't require, byte-identical metrics
    print(f"resume on {DEVICE} byte-identical to an uninterrupted run: {exact}")


def test_compiled_update_trains_on_cuda(tmp_path):
    done = _train(tmp_path, "compile=true")
    assert done.returncode == 0, done.stderr[-3000:]
    assert json.loads((tmp_path / "run" / "finished.json").read_text())["frames"] == 400
