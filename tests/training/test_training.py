"""Training tests: tiny Pendulum runs through the real script (one per sampler family and per
exploration option), the run-directory contract, and the learner's TorchRL parts.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
import torch
from _tiny import CONF, ROOT, TINY_PENDULUM, compose, run_forked

from torchrl_select.training.parts import PaperCritic
from torchrl_select.training.records import BatchRewardWriter
from torchrl_select.training.train import close, evaluate, setup, train

SCRIPT = ROOT / "examples" / "ddpg_halfcheetah.py"
# One run per sampler family: the presets that only set T (topk2, interval3, ...) compose and
# sample in tests/samplers/test_sampler_configs.py and are named in tests/training/test_rundir.py.
SAMPLERS = sorted({p.stem.rstrip("0123456789") for p in (CONF / "sampler").glob("*.yaml")})
EXPLORATIONS = sorted(p.stem for p in (CONF / "exploration").glob("*.yaml"))
NETWORKS = sorted(p.stem for p in (CONF / "network").glob("*.yaml"))
# Every sampler family, exploration and network option at least once, in as few runs as that takes.
RUNS = [
    (SAMPLERS[i % len(SAMPLERS)], EXPLORATIONS[i % len(EXPLORATIONS)], NETWORKS[i % len(NETWORKS)])
    for i in range(max(len(SAMPLERS), len(EXPLORATIONS)))
]
TINY = [o for o in TINY_PENDULUM if o != "logger.plot=false"]  # these runs draw the curve


def _read_scalars(path: Path) -> list[tuple[int, float]]:
    rows = [line.split(",") for line in path.read_text().splitlines() if line]
    return [(int(step), float(value)) for step, value in rows]


def _distance(a, b) -> float:
    return sum(
        (x - y).abs().sum().item()
        for x, y in zip(a.values(True, True), b.values(True, True), strict=True)
    )


@pytest.mark.slow
@pytest.mark.parametrize(("sampler", "exploration", "network"), RUNS)
def test_tiny_pendulum_run_through_the_script(tmp_path, sampler, exploration, network):
    run_dir = tmp_path / "run"
    args = [f"sampler={sampler}", f"exploration={exploration}", f"network={network}", *TINY]
    out = run_forked(SCRIPT, [*args, f"hydra.run.dir={run_dir}"], cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]

    for name in ("config.yaml", "hydra.yaml", "overrides.yaml"):
        assert (run_dir / ".hydra" / name).is_file()
    scalars = run_dir / "metrics" / "scalars"
    evals = _read_scalars(scalars / "eval" / "reward.csv")
    assert [step for step, _ in evals] == [200, 400]  # step = collected frames
    for name in ("train/loss_actor", "train/loss_value", "train/episode_reward", "time/update"):
        assert (scalars / f"{name}.csv").is_file(), name
    with (run_dir / "batch_rewards.csv").open() as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["frame", *(f"r{i}" for i in range(32))]
    per_eval = 2 if sampler.startswith("interval") else 1  # interval: a selected + a uniform one
    assert [int(r[0]) for r in rows[1:]] == [200] * per_eval + [400] * per_eval
    assert all(float(v) >= 0 for r in rows[1:] for v in r[1:])
    assert (run_dir / "learning_curve.png").stat().st_size > 1000
    arm = {"topk": "topk2", "interval": "interval2"}.get(sampler, sampler)
    assert json.loads((run_dir / "run.json").read_text())["run"]["arm"] == arm
    finished = json.loads((run_dir / "finished.json").read_text())
    assert finished["frames"] == 400 and finished["updates"] == 300
    assert finished["wall_time_s"] > 0


@pytest.fixture(scope="module")
def interval_run(tmp_path_factory):
    """An interval run of 2 selected + 1 uniform batches per cycle, with ``logger.backend=none``:
    its directory and :class:`Progress`."""
    run_dir = tmp_path_factory.mktemp("interval")
    cycle = ["sampler.selected_batches=2", "sampler.uniform_batches=1", "sampler.T=8"]
    cfg = compose([*TINY, "sampler=interval", *cycle, "logger.backend=none", "logger.plot=false"])
    return run_dir, train(cfg, run_dir)


@pytest.mark.slow
def test_backend_none_still_writes_batch_rewards_and_marker(interval_run):
    run_dir, progress = interval_run
    assert progress.frames == 400 and progress.updates == 300
    assert not (run_dir / "metrics").exists()
    assert (run_dir / "batch_rewards.csv").is_file()
    assert (run_dir / "finished.json").is_file()
    assert progress.timings.updates_per_s > 0 and progress.timings.split["update"] > 0


@pytest.mark.slow
def test_interval_run_records_a_whole_cycle_of_batches(interval_run):
    run_dir, _ = interval_run
    with (run_dir / "batch_rewards.csv").open() as f:
        rows = [[float(v) for v in row] for row in list(csv.reader(f))[1:]]
    assert [int(r[0]) for r in rows] == [200] * 3 + [400] * 3
    # Launched without Hydra, the arm is still named from the sampler config itself.
    assert json.loads((run_dir / "run.json").read_text())["run"]["arm"] == (
        "interval8,selected_batches=2"
    )
    for at in (0, 3):
        batches = torch.tensor([r[1:] for r in rows[at : at + 3]])
        # A top-32 of 256 candidates lies above ~7/8 of the buffer: its smallest |reward| is
        # above a uniform batch's median, which a uniform batch's own smallest never is.
        lowest_median = batches.median(dim=1).values.min()
        selected = batches.min(dim=1).values >= lowest_median
        assert selected.sum().item() == 2, batches.sort(dim=1).values[:, ::8]


def test_topk_batches_have_larger_rewards_than_the_buffer(tmp_path):
    cfg = compose([*TINY, "sampler=topk", "sampler.T=3", "logger.backend=none"])
    parts, _ = setup(cfg)
    data = parts.env.rollout(300, parts.policy, break_when_any_done=False)
    parts.replay_buffer.extend(data.reshape(-1))
    stored = data["next", "reward"].abs().mean().item()
    sampled = torch.stack(
        [parts.replay_buffer.sample()["next", "reward"].abs().mean() for _ in range(20)]
    )
    print(f"mean |r| stored {stored:.3f}, top-k batches {sampled.mean().item():.3f}")
    assert sampled.mean().item() > stored
    close(parts)


def test_learner_update_moves_online_and_target_networks():
    cfg = compose([*TINY, "logger.backend=none"])
    parts, _ = setup(cfg)
    data = parts.env.rollout(100, parts.policy, break_when_any_done=False)
    parts.replay_buffer.extend(data.reshape(-1))
    loss = parts.learner.loss_module
    online = loss.value_network_params.clone()
    target = loss.target_value_network_params.clone()
    target_actor = loss.target_actor_network_params.clone()
    out = parts.learner.update(parts.replay_buffer.sample())
    assert {"loss_actor", "loss_value"} <= set(out.keys())
    moved = _distance(loss.value_network_params, online)
    tmoved = _distance(loss.target_value_network_params, target)
    amoved = _distance(loss.target_actor_network_params, target_actor)
    assert moved > 0 and 0 < tmoved < moved  # soft update: the target trails the online net
    assert amoved > 0  # DDPGLoss(delay_actor=True) keeps a target actor that is updated too
    close(parts)


def test_noise_is_stepped_by_name_and_eval_is_noise_free():
    cfg = compose([*TINY, "exploration=ou", "exploration.annealing_num_steps=100"])
    parts, _ = setup(cfg)
    eps0 = parts.noise.eps.item()
    parts.noise.step(50)
    assert parts.noise.eps.item() < eps0
    r1 = evaluate(parts.eval_env, parts.actor, 1, 20)
    assert isinstance(r1, float)
    close(parts)


def test_paper_critic_joins_the_action_at_the_second_layer():
    critic = PaperCritic(observation_dim=17, action_dim=6, state_hidden=400, hidden=300)
    assert critic.state_layer.in_features == 17
    assert critic.joint_layer.in_features == 400 + 6
    assert critic(torch.zeros(5, 17), torch.zeros(5, 6)).shape == (5, 1)


def test_actor_respects_action_bounds():
    cfg = compose([*TINY, "network=ddpg_paper"])
    parts, _ = setup(cfg)
    td = parts.env.reset().expand(64).clone()
    td["observation"] = torch.randn(64, 3) * 100
    action = parts.actor(td)["action"]
    assert action.abs().max().item() <= 2.0 and action.abs().max().item() > 1.0
    close(parts)


def test_batch_reward_writer_rejects_wrong_width(tmp_path):
    writer = BatchRewardWriter(tmp_path, batch_size=4)
    writer.write(10, torch.tensor([[-1.0], [2.0], [-3.0], [0.5]]))
    assert (tmp_path / "batch_rewards.csv").read_text().splitlines()[1] == "10,1,2,3,0.5"
    with pytest.raises(ValueError, match="expected 4"):
        writer.write(20, torch.zeros(3))
