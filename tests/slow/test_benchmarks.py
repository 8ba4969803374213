"""The benchmark scripts still run: each once, on sizes of seconds, and prints its whole table.

Their figures are measured on a quiet machine (docs/BENCHMARKS.md); here only that a script
runs end to end and prints a row for everything it measures, so that a change elsewhere in the
library cannot leave a benchmark broken until the next time someone needs it.
"""

from __future__ import annotations

import os

import pytest
from _tiny import ROOT, run_forked


def _bench(script: str, *args: str) -> str:
    out = run_forked(ROOT / "benchmarks" / script, list(args), cwd=ROOT, env=dict(os.environ))
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout


def _rows(table: str) -> list[list[str]]:
    """The body rows of the markdown tables in ``table`` (headers and separators left out)."""
    lines = table.splitlines()
    headers = {i - 1 for i, line in enumerate(lines) if line.startswith("|---")}
    return [
        [cell.strip() for cell in line.strip("|").split("|")]
        for i, line in enumerate(lines)
        if line.startswith("| ") and i not in headers
    ]


def test_bench_samplers_prints_every_sampler_with_random_as_the_unit():
    sizes = ["--size", "3000", "--filled", "2000", "--rounds", "2", "--calls", "3"]
    out = _bench("bench_samplers.py", *sizes, "--anatomy")
    rows = _rows(out)
    names = {row[2] for row in rows}
    expected = {"RandomSampler", "TopK T=1", "TopK T=2", "TopK T=3", "Interval T=2"}
    anatomy = {"Replayed indices", "7 no-op ops", "storage.get(idx)", "storage[idx] direct"}
    assert expected | anatomy <= names
    assert "2,000 of 3,000 transitions stored" in out
    assert {(row[0], row[1]) for row in rows} == {
        (storage, n) for storage in ("tensor", "memmap") for n in ("64", "256")
    }
    for row in rows:
        assert float(row[3]) > 0, row
        if row[2] == "RandomSampler":
            assert row[4] == "1.000", row


@pytest.mark.parametrize(
    ("script", "args", "row_names"),
    [
        (
            "bench_collection.py",
            ["--rounds", "1", "--frames", "20", "--updates", "2", "env=pendulum",
             "replay_buffer.size=1000", "optim.batch_size=8"],
            ["raw gymnasium", "GymEnv", "+ transforms", "Collector, random",
             "Collector, policy", "during learning"],
        ),
        (
            "bench_collection.py",
            ["--rounds", "1", "--frames", "20", "--num-envs", "2", "env=pendulum",
             "replay_buffer.size=1000", "optim.batch_size=8"],
            ["GymEnv (1 env)", "GymEnv(num_envs=2) (async)", "GymWrapper(SyncVectorEnv x2)",
             "SerialEnv(2)", "ParallelEnv(2)", "Collector, policy, num_envs=2"],
        ),
        ("bench_checkpoint_hash.py", ["--size", "2000", "--rounds", "1"], None),
    ],
)  # fmt: skip
def test_benchmark_scripts_run_on_tiny_sizes(script, args, row_names):
    out = _bench(script, *args)
    if row_names is not None:
        assert [row[0] for row in _rows(out)] == row_names
        assert all(float(row[1]) > 0 for row in _rows(out))
    else:
        assert "lazy_tensor" in out and "lazy_memmap" in out


@pytest.mark.slow
def test_bench_training_prints_the_updates_per_second_of_each_variant():
    out = _bench("bench_training.py", "--init-frames", "1000", "--learn-frames", "0")  # 1 iteration
    (row,) = [line.split() for line in out.splitlines() if line.startswith("  ours threads=1 ")]
    assert float(row[2]) > 0 and "bare" in row[3], row


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ([], "give --cleanrl, and no --sota"),
        (["--cleanrl", "x.py", "--variants", "threads=2"], "use 1-thread variants only"),
    ],
)
def test_bench_training_paired_refuses_what_it_cannot_pair(args, message):
    script = ROOT / "benchmarks" / "bench_training.py"
    out = run_forked(script, ["--paired", *args], cwd=ROOT, env=dict(os.environ))
    assert out.returncode != 0 and message in out.stderr, out.stderr[-2000:]


@pytest.mark.slow
def test_bench_num_envs_learning_prints_a_curve_per_k():
    tiny = ["collector.total_frames=400", "collector.init_random_frames=200",
            "logger.eval_iter=200", "logger.eval_episodes=2", "optim.batch_size=16"]  # fmt: skip
    out = _bench("bench_num_envs_learning.py", *tiny, "--num-envs", "1", "2", "--seeds", "0")
    rows = _rows(out)
    assert [row[0] for row in rows] == ["200", "400", "1", "2"], out  # frames, then K
    assert all(float(cell) < 0 for row in rows[:2] for cell in row[1:]), out  # Pendulum returns
