"""Sweep analysis end to end on run directories written in tmp_path in the exact run-dir contract.

The metrics in these runs are FABRICATED test fixtures with answers known by construction (linear
curves, offsets per seed); nothing here is a result, and no output of these tests is kept.
"""

import csv
import json
import math

import numpy as np
import pytest
import yaml

from torchrl_select.analysis import analyse, group_runs, load_runs
from torchrl_select.analysis.cli import build_parser, main
from torchrl_select.analysis.report import default_threshold
from torchrl_select.analysis.runs import (
    config_key,
    read_eval_curve,
    uniform_reference,
)

FRAMES = (0, 1000, 2000, 3000)


def write_run(
    run_dir,
    *,
    seed=0,
    sampler="uniform",
    T=None,
    algo="ddpg",
    frames=FRAMES,
    returns=None,
    batch=None,
    finished=True,
    extra_overrides=(),
    env_name="Pendulum-v1",
    env="pendulum",
):
    """Write one run directory exactly as the training code does (fabricated metrics)."""
    hydra_dir = run_dir / ".hydra"
    hydra_dir.mkdir(parents=True)
    overrides = [f"sampler={sampler}", *([f"sampler.T={T}"] if T else []), f"seed={seed}"]
    overrides += list(extra_overrides)
    (hydra_dir / "overrides.yaml").write_text(yaml.safe_dump(overrides))
    choices = {
        "experiment": None,
        "algo": algo,
        "network": "sota_mlp",
        "exploration": "ou",
        "sampler": sampler,
        "env": env,
        "hydra/launcher": "basic",
        "hydra/job_logging": "default",
    }
    hydra_cfg = {"hydra": {"runtime": {"choices": choices, "output_dir": str(run_dir)}}}
    (hydra_dir / "hydra.yaml").write_text(yaml.safe_dump(hydra_cfg))
    config = {"seed": seed, "env": {"name": env_name, "library": "gymnasium"}}
    config["sampler"] = {"_target_": "torchrl.data.RandomSampler"}
    (hydra_dir / "config.yaml").write_text(yaml.safe_dump(config))
    scalars = run_dir / "metrics" / "scalars" / "eval"
    scalars.mkdir(parents=True)
    if returns is None:
        returns = [-1000.0 + 200.0 * i + seed for i in range(len(frames))]
    (scalars / "reward.csv").write_text(
        "".join(f"{f},{r}\n" for f, r in zip(frames, returns, strict=True))
    )
    (run_dir / "metrics" / "scalars" / "train").mkdir()
    (run_dir / "metrics" / "scalars" / "train" / "episode_reward.csv").write_text("1000,-3.0\n")
    if batch is not None:
        rows = ["frame," + ",".join(f"r{i}" for i in range(batch.shape[1]))]
        pairs = zip(frames, batch, strict=True)
        rows += [f"{f}," + ",".join(f"{v:.6g}" for v in row) for f, row in pairs]
        (run_dir / "batch_rewards.csv").write_text("\n".join(rows) + "\n")
    start = {"time": "2026-01-01T00:00:00+00:00", "event": "start", "frame": 0, "host": "h"}
    lines = [start]
    if finished:
        lines.append({**start, "event": "finished", "frame": frames[-1]})
    (run_dir / "attempts.jsonl").write_text("".join(json.dumps(x) + "\n" for x in lines))
    if finished:
        payload = {"frames": frames[-1], "updates": frames[-1], "wall_time_s": 1.0}
        (run_dir / "finished.json").write_text(json.dumps(payload) + "\n")
    return run_dir


def make_sweep(root, seeds=5, with_batches=True):
    """uniform: returns -1000 + 200 i + seed; topk T=2: the same + 100 (a known, clear lead)."""
    (root / ".submitit" / "123").mkdir(parents=True)  # submitit's logs: no .hydra, not a run
    (root / ".submitit" / "123" / "123_0_log.out").write_text("")
    (root / "multirun.yaml").write_text("hydra: {}\n")
    rng = np.random.default_rng(0)
    job = 0
    for seed in range(seeds):
        for sampler, T, lead in (("uniform", None, 0.0), ("topk", 2, 100.0)):
            returns = [-1000.0 + 200.0 * i + seed + lead for i in range(len(FRAMES))]
            scale = 1.0 if sampler == "uniform" else 3.0
            batch = np.abs(rng.normal(0, scale, size=(len(FRAMES), 16))) if with_batches else None
            write_run(
                root / str(job), seed=seed, sampler=sampler, T=T, returns=returns, batch=batch
            )
            job += 1
    return root


def by_label(analysis):
    return {s.group.label: s for s in analysis.summaries}


def test_groups_pool_seeds_and_known_numbers(tmp_path):
    analysis = analyse(make_sweep(tmp_path / "sweep"), threshold=-350.0, reps=2000, curve_reps=500)
    groups = by_label(analysis)
    assert list(groups) == ["sampler=uniform", "sampler=topk, sampler.T=2"]
    uni, top = groups.values()
    assert uni.n_seeds == top.n_seeds == 5
    # finals -400 + seed (seeds 0..4): the IQM cuts one from each end -> mean(-399, -398, -397)
    assert uni.final[0] == pytest.approx(-398.0)
    assert top.final[0] == pytest.approx(-298.0)
    assert uni.final[1] <= -398.0 <= uni.final[2]
    assert uni.auc[0] == pytest.approx(-698.0)  # the mean of a linear curve: its midpoint
    assert uni.frames_to_threshold is None and uni.seeds_reached == 0
    assert top.frames_to_threshold == 3000 and top.seeds_reached == 5
    assert top.reference is uni.group and top.poi == (1.0, 1.0, 1.0)
    assert uni.poi is None


def test_outputs_written_and_summary_embeds_them(tmp_path):
    sweep = make_sweep(tmp_path / "sweep")
    analysis = analyse(sweep, reps=500, curve_reps=200)
    out = sweep / "analysis"
    assert analysis.out == out
    for name in ("learning_curves.png", "batch_reward_hist.png", "table.md", "table.csv"):
        assert (out / name).stat().st_size > 0, name
    summary = (out / "summary.md").read_text()
    assert "![learning curves](learning_curves.png)" in summary
    assert "![batch reward histogram](batch_reward_hist.png)" in summary
    assert (out / "table.md").read_text().strip() in summary
    assert "| sampler=topk, sampler.T=2 | 5 | 3,000 | -298.0 [" in summary
    assert "not reached" in summary  # default Pendulum threshold -200 is never reached
    with (out / "table.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["group"] for r in rows] == list(by_label(analysis))
    assert float(rows[1]["final_iqm"]) == pytest.approx(-298.0)
    assert rows[1]["poi"] == "1.0" and rows[1]["reference"] == rows[0]["group"]
    curves = (out / "curves.csv").read_text().splitlines()
    assert len(curves) == 1 + 2 * len(FRAMES)


def test_a_second_analysis_does_not_read_its_own_output(tmp_path):
    sweep = make_sweep(tmp_path / "sweep", seeds=2)
    analyse(sweep, reps=100, curve_reps=50)
    again = analyse(sweep, reps=100, curve_reps=50)
    assert sum(s.n_seeds for s in again.summaries) == 4 and not again.skipped


def test_bad_runs_are_skipped_listed_and_never_averaged_in(tmp_path):
    sweep = make_sweep(tmp_path / "sweep", seeds=3)
    huge = [1e6] * len(FRAMES)  # would move every IQM if it were averaged in
    write_run(sweep / "crashed", seed=7, returns=huge[:2], frames=FRAMES[:2], finished=False)
    write_run(sweep / "nan", seed=8, returns=[0.0, math.nan, 1e6, 1e6])
    empty = write_run(sweep / "empty", seed=9, returns=huge)
    (empty / "metrics/scalars/eval/reward.csv").write_text("")
    missing = write_run(sweep / "missing", seed=10, returns=huge)
    (missing / "metrics/scalars/eval/reward.csv").unlink()
    broken = write_run(sweep / "broken_finished", seed=11, returns=huge)
    (broken / "finished.json").write_text('{"frames": 30')
    malformed = write_run(sweep / "malformed", seed=12, returns=huge)
    (malformed / "metrics/scalars/eval/reward.csv").write_text("1000,5.0\n2000;6.0\n")

    analysis = analyse(sweep, reps=500, curve_reps=200)
    reasons = {s.path.name: s.reason for s in analysis.skipped}
    assert reasons == {
        "crashed": "no finished.json (unfinished or crashed)",
        "nan": "non-finite eval return nan at frame 1000",
        "empty": "empty metrics/scalars/eval/reward.csv",
        "missing": "missing metrics/scalars/eval/reward.csv",
        "broken_finished": reasons["broken_finished"],
        "malformed": "malformed line 2 of metrics/scalars/eval/reward.csv: '2000;6.0'",
    }
    assert reasons["broken_finished"].startswith("finished.json unreadable")
    uni = by_label(analysis)["sampler=uniform"]
    assert uni.n_seeds == 3 and uni.final[0] == pytest.approx(-399.0)
    summary = (analysis.out / "summary.md").read_text()
    for name, reason in reasons.items():
        assert f"- `{name}`: {reason}" in summary


def test_no_usable_runs_is_a_clear_error_and_nonzero_exit(tmp_path, capsys):
    write_run(tmp_path / "runs" / "0", finished=False)
    assert main([str(tmp_path / "runs")]) == 1
    err = capsys.readouterr().err
    assert "1 run directories, none usable" in err and "no finished.json" in err
    (tmp_path / "nothing").mkdir()
    assert main([str(tmp_path / "nothing")]) == 1
    assert "no run directories" in capsys.readouterr().err
    assert main([str(tmp_path / "does-not-exist")]) == 1
    assert "is not a directory" in capsys.readouterr().err


def test_cli_writes_into_out_and_has_help(tmp_path, capsys):
    sweep = make_sweep(tmp_path / "sweep", seeds=2)
    write_run(sweep / "unfinished", seed=3, finished=False)
    out = tmp_path / "report"
    assert main([str(sweep), "--out", str(out), "--reps", "200", "--curve-reps", "100"]) == 0
    printed = capsys.readouterr().out
    assert "4 runs in 2 group(s), 1 skipped" in printed and "unfinished" in printed
    assert (out / "summary.md").is_file() and not (sweep / "analysis").exists()
    with pytest.raises(SystemExit) as exit_info:
        build_parser().parse_args(["--help"])
    assert exit_info.value.code == 0
    assert "--threshold" in capsys.readouterr().out


def test_directory_of_runs_found_recursively_with_jittered_eval_frames(tmp_path):
    # docs/runs-like tree; eval frames jitter between seeds; curves are linear in the frame so
    # interpolation onto the grid is exact: return = 0.1 * frame + seed.
    root = tmp_path / "docs" / "runs"
    for seed in range(4):
        frames = (0, 1000 + 7 * seed, 2000 - 3 * seed, 3000)
        returns = [0.1 * f + seed for f in frames]
        write_run(root / "study" / f"seed{seed}", seed=seed, frames=frames, returns=returns)
    (summary,) = analyse(root, reps=500, curve_reps=200).summaries
    assert summary.n_seeds == 4
    assert summary.frames.tolist() == [0, 1000, 1007, 1014, 1021, 1991, 1994, 1997, 2000, 3000]
    np.testing.assert_allclose(summary.matrix, 0.1 * summary.frames + np.arange(4)[:, None])
    assert summary.final[0] == pytest.approx(301.5)  # IQM of 300..303: mean of 301 and 302


def test_infrastructure_keys_do_not_split_groups_and_defaults_equal_explicit(tmp_path):
    root = tmp_path / "runs"
    write_run(root / "a", seed=0, extra_overrides=["hydra/launcher=joblib", "device=cpu"])
    write_run(root / "b", seed=1, extra_overrides=["threads=2", "logger.eval_episodes=3"])
    resumed = ["resume=auto", "checkpoint_every=50000", "flush_denormal=false"]
    write_run(root / "c", seed=2, extra_overrides=resumed)  # a relaunched sweep's job
    runs, skipped = load_runs(root)
    assert not skipped
    (group,) = group_runs(runs)
    assert len(group.runs) == 3 and group.label == "sampler=uniform" and group.is_uniform
    assert config_key({"sampler": "uniform"}, {}) == config_key(
        {"sampler": "uniform"}, {"sampler": "uniform"}
    )


def test_probability_of_improvement_compares_within_the_same_algorithm(tmp_path):
    root = tmp_path / "runs"
    job = 0
    for algo, base in (("ddpg", 0.0), ("td3", 500.0)):
        for sampler, lead in (("uniform", 0.0), ("topk", 10.0)):
            for seed in range(3):
                returns = [base + lead + seed] * len(FRAMES)
                extra = [f"algo={algo}"]
                write_run(
                    root / str(job),
                    seed=seed,
                    sampler=sampler,
                    T=2 if lead else None,
                    algo=algo,
                    returns=returns,
                    extra_overrides=extra,
                )
                job += 1
    analysis = analyse(root, reps=500, curve_reps=100)
    groups = [s.group for s in analysis.summaries]
    for s in analysis.summaries:
        if s.group.is_uniform:
            continue
        ref = uniform_reference(s.group, groups)
        assert dict(ref.key)["algo"] == dict(s.group.key)["algo"]
        # +10 over the same algorithm's uniform: P = P(seed + 10 > seed') = 1 for seeds 0..2
        assert s.poi[0] == 1.0


def test_runs_without_batch_rewards_are_noted_and_histogram_omitted(tmp_path):
    sweep = make_sweep(tmp_path / "sweep", seeds=2, with_batches=False)
    analysis = analyse(sweep, reps=100, curve_reps=50)
    summary = (analysis.out / "summary.md").read_text()
    assert "batch_reward_hist" not in analysis.files
    assert "no batch_rewards.csv: not in the batch-reward histogram" in summary


def test_resumed_run_duplicate_steps_keep_the_last_value(tmp_path):
    path = tmp_path / "reward.csv"
    path.write_text("0,1.0\n1000,2.0\n1000,2.5\n2000,3.0\n\n")
    frames, values = read_eval_curve(path)
    assert frames.tolist() == [0, 1000, 2000] and values.tolist() == [1.0, 2.5, 3.0]


def test_default_threshold_by_environment(tmp_path):
    cheetah = write_run(tmp_path / "c", env_name="HalfCheetah-v5")
    (run,) = load_runs(cheetah)[0]
    run.choices["env"] = "halfcheetah"
    assert default_threshold(run) == 4800.0
    run.choices["env"], run.config["env"] = "hopper", {"name": "Hopper-v5"}
    assert default_threshold(run) is None


def test_repeated_seeds_in_one_group_are_flagged(tmp_path):
    root = tmp_path / "runs"
    for sweep in ("first", "second"):
        write_run(root / sweep / "0", seed=0)
    analysis = analyse(root, reps=100, curve_reps=50)
    summary = (analysis.out / "summary.md").read_text()
    assert "pools runs with the same seed (0)" in summary


def test_environments_get_their_own_panel_and_threshold(tmp_path):
    root = tmp_path / "runs"
    for seed in range(2):
        write_run(root / f"p{seed}", seed=seed, extra_overrides=["env=pendulum"])
        write_run(
            root / f"c{seed}",
            seed=seed,
            env="halfcheetah",
            env_name="HalfCheetah-v5",
            returns=[0.0, 1000.0, 2000.0, 5000.0 + seed],
            extra_overrides=["env=halfcheetah"],
        )
    analysis = analyse(root, reps=100, curve_reps=50)
    thresholds = {dict(s.group.key)["env"]: s for s in analysis.summaries}
    assert thresholds["pendulum"].threshold == -200.0
    assert thresholds["halfcheetah"].threshold == 4800.0
    assert thresholds["halfcheetah"].frames_to_threshold == 3000
    assert (analysis.out / "learning_curves.png").stat().st_size > 0


def test_seeds_without_a_common_frame_range_are_skipped_not_crashing(tmp_path):
    root = tmp_path / "runs"
    write_run(root / "early", seed=0, frames=(0, 1000), returns=[0.0, 1.0])
    write_run(root / "late", seed=1, frames=(5000, 6000), returns=[0.0, 1.0])
    write_run(root / "topk", seed=0, sampler="topk", T=2)
    analysis = analyse(root, reps=100, curve_reps=50)
    assert [s.group.label for s in analysis.summaries] == ["sampler=topk, sampler.T=2"]
    assert {s.path.name for s in analysis.skipped} == {"early", "late"}
    assert "share no frame range" in analysis.skipped[0].reason


def test_bad_interval_settings_exit_nonzero(tmp_path, capsys):
    write_run(tmp_path / "runs" / "0")
    assert main([str(tmp_path / "runs"), "--confidence", "95"]) == 1
    assert "confidence must lie in (0, 1)" in capsys.readouterr().err


def test_arm_presets_of_a_seed_study_group_and_compare_to_uniform(tmp_path):
    # experiment=seed_study style: arms are sampler presets, the experiment is a shared override.
    root = tmp_path / "multirun"
    arms = {"uniform": 0.0, "topk2": 5.0, "topk3": -5.0, "interval2": 1.0}
    job = 0
    for arm, lead in arms.items():
        for seed in range(3):
            returns = [lead + seed] * len(FRAMES)
            write_run(root / str(job), seed=seed, sampler=arm, returns=returns,
                      extra_overrides=["experiment=seed_study"])  # fmt: skip
            job += 1
    analysis = analyse(root, reps=200, curve_reps=50)
    summaries = by_label(analysis)
    assert list(summaries) == [
        "sampler=uniform", "sampler=interval2", "sampler=topk2", "sampler=topk3"
    ]  # fmt: skip
    assert [summaries[f"sampler={a}"].poi[0] for a in ("topk2", "topk3")] == [1.0, 0.0]
    # interval2 leads by 1 over seeds 0..2: pairs (x, y) with x = s + 1 > y = s' unless s' >= s + 1
    assert summaries["sampler=interval2"].poi[0] == pytest.approx((6 + 0.5 * 2) / 9)
