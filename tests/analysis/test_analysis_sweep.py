"""A real (tiny) Hydra sweep through examples/ddpg_halfcheetah.py, then the analysis over it.

Pendulum, 2 samplers x 2 seeds, 600 frames each: real numbers, only tiny (about 40 s on 2 cores).
"""

import subprocess
import sys
from pathlib import Path

import pytest

from torchrl_select.analysis import analyse
from torchrl_select.analysis.cli import main

ROOT = Path(__file__).resolve().parents[2]
TINY = [
    "env=pendulum",
    "collector.total_frames=600",
    "collector.init_random_frames=200",
    "collector.frames_per_batch=200",
    "replay_buffer.size=1000",
    "optim.batch_size=32",
    "optim.utd_ratio=0.5",
    "logger.eval_iter=200",
    "logger.eval_episodes=1",
    "logger.progress_bar=false",
    "logger.plot=false",
]


@pytest.mark.slow
def test_tiny_pendulum_sweep_then_analysis(tmp_path, capsys):
    sweep = tmp_path / "multirun"
    cmd = [sys.executable, str(ROOT / "examples" / "ddpg_halfcheetah.py"), "-m"]
    cmd += ["seed=0,1", "sampler=uniform,topk", *TINY, f"hydra.sweep.dir={sweep}"]
    # generous: 75 s alone, and 240 s was too little under load; only a hang should hit it
    proc = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert sorted(p.name for p in sweep.iterdir() if p.is_dir()) == ["0", "1", "2", "3"]

    assert main([str(sweep), "--reps", "1000", "--curve-reps", "300"]) == 0
    assert "4 runs in 2 group(s), 0 skipped" in capsys.readouterr().out
    out = sweep / "analysis"
    groups = {s.group.key[2]: s for s in analyse(sweep, reps=200, curve_reps=50).summaries}
    assert set(groups) == {"uniform", "topk2"}  # sampler=topk: T defaults to 2
    for s in groups.values():
        assert [r.seed for r in s.group.runs] == [0, 1] and s.frames[-1] == 600
        assert -2000.0 < s.final[0] < 0.0  # Pendulum returns are negative
        assert s.threshold == -200.0  # the Pendulum default
    assert groups["uniform"].improvement is None
    assert 0.0 <= groups["topk2"].improvement.poi[0] <= 1.0
    summary = (out / "summary.md").read_text()
    assert "![batch reward histogram](batch_reward_hist.png)" in summary
    assert (out / "learning_curves.png").stat().st_size > 0
