"""Sweep analysis end to end on run directories written in tmp_path in the exact run-dir contract.

The metrics in these runs are FABRICATED test fixtures with answers known by construction (linear
curves, offsets per seed); nothing here is a result, and no output of these tests is kept.
"""

import json
import math
import re
import subprocess
import sys

import numpy as np
import pytest
import yaml

from torchrl_select import rundir
from torchrl_select.analysis import analyse, group_runs, load_runs, write_sweep
from torchrl_select.analysis.cli import build_parser, main
from torchrl_select.analysis.runs import default_threshold, read_eval_curve

FRAMES = (0, 1000, 2000, 3000)
SAMPLER_CLASSES = {
    "uniform": "torchrl.data.RandomSampler",
    "topk": "torchrl_select.TopKRewardSampler",
    "interval": "torchrl_select.IntervalSampler",
}


def sampler_config(preset, T=None):
    """The ``sampler`` node of a preset: ``uniform``, ``topk``, ``topk2``, ``interval3``..."""
    name, digits = re.fullmatch(r"([a-z]+?)(\d*)", preset).groups()
    node = {"_target_": SAMPLER_CLASSES[name]}
    if name != "uniform":
        node.update(T=int(T or digits or 2), reward_key=["next", "reward"], check_finite=True)
    return node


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
    env_name="Pendulum-v1",
    record=True,
):
    """Write one run directory as the training code does (fabricated metrics).

    ``record=False``: a run made before ``run.json`` existed (only Hydra's ``.hydra/``).
    """
    config = {
        "seed": seed,
        "env": {"name": env_name, "library": "gymnasium"},
        "collector": {"total_frames": frames[-1]},
        "logger": {"eval_episodes": 10},
        "sampler": sampler_config(sampler, T),
        "algo": {"_target_": f"torchrl_select.training.parts.{algo}", "_partial_": True},
    }
    (run_dir / rundir.HYDRA).mkdir(parents=True)
    (run_dir / rundir.HYDRA_CONFIG).write_text(yaml.safe_dump(config))
    if record:
        machine = {"cpu": "fake cpu", "cpu_count": 2, "platform": "p"}
        software = {"packages": {"torchrl": "0.15.0"}, "python": "3.11", "code": None}
        record = {"run": rundir.describe(config), "software": software, "machine": machine}
        rundir.write_record(run_dir, record)
    scalars = (run_dir / rundir.EVAL_RETURN).parent
    scalars.mkdir(parents=True)
    if returns is None:
        returns = [-1000.0 + 200.0 * i + seed for i in range(len(frames))]
    (run_dir / rundir.EVAL_RETURN).write_text(
        "".join(f"{f},{r}\n" for f, r in zip(frames, returns, strict=True))
    )
    (scalars.parent / "train").mkdir()
    (scalars.parent / "train" / "episode_reward.csv").write_text("1000,-3.0\n")
    if batch is not None:
        rows = ["frame," + ",".join(f"r{i}" for i in range(batch.shape[1]))]
        pairs = zip(frames, batch, strict=True)
        rows += [f"{f}," + ",".join(f"{v:.6g}" for v in row) for f, row in pairs]
        (run_dir / rundir.BATCH_REWARDS).write_text("\n".join(rows) + "\n")
    start = {"time": "2026-01-01T00:00:00+00:00", "event": "start", "frame": 0, "host": "h"}
    lines = [{**start, "code": "c0ffee"}]
    if finished:
        lines.append({**start, "event": "finished", "frame": frames[-1]})
    (run_dir / rundir.ATTEMPTS).write_text("".join(json.dumps(x) + "\n" for x in lines))
    if finished:
        payload = {"frames": frames[-1], "updates": frames[-1], "wall_time_s": 1.0}
        (run_dir / rundir.FINISHED).write_text(json.dumps(payload) + "\n")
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
    assert list(groups) == ["DDPG · uniform", "DDPG · top-k T=2"]
    uni, top = groups.values()
    assert uni.n_seeds == top.n_seeds == 5
    # finals -400 + seed (seeds 0..4): the IQM cuts one from each end -> mean(-399, -398, -397)
    assert uni.final[0] == pytest.approx(-398.0)
    assert top.final[0] == pytest.approx(-298.0)
    assert uni.final[1] <= -398.0 <= uni.final[2]
    assert uni.auc[0] == pytest.approx(-698.0)  # the mean of a linear curve: its midpoint
    assert uni.frames_to_threshold is None and uni.seeds_reached == 0
    assert top.frames_to_threshold == 3000 and top.seeds_reached == 5
    assert top.reference is uni and top.improvement.poi == (1.0, 1.0, 1.0)
    assert top.improvement.test.method == "exact, 252 splits"
    assert uni.improvement is None


def test_outputs_written_and_summary_embeds_them(tmp_path):
    sweep = make_sweep(tmp_path / "sweep")
    analysis = analyse(sweep, reps=500, curve_reps=200)
    out = tmp_path / "out"
    files = write_sweep(analysis, out)
    for name in ("learning_curves.png", "batch_reward_hist.png", "table.md", "summary.md"):
        assert files[name] == out / name and (out / name).stat().st_size > 0, name
    summary = files["summary.md"].read_text()
    assert "![learning curves](learning_curves.png)" in summary
    assert "![batch reward histogram](batch_reward_hist.png)" in summary
    assert (out / "table.md").read_text().strip() in summary
    assert "| DDPG · top-k T=2 | 5 | 3,000 | -298.0 [" in summary
    assert "not reached" in summary  # default Pendulum threshold -200 is never reached
    assert "(algorithm ddpg, env Pendulum-v1, arm topk2)" in summary


def test_a_second_analysis_does_not_read_its_own_output(tmp_path):
    sweep = make_sweep(tmp_path / "sweep", seeds=2)
    write_sweep(analyse(sweep, reps=100, curve_reps=50), sweep / "analysis")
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
    unreadable = write_run(sweep / "unreadable_record", seed=13, returns=huge)
    (unreadable / "run.json").write_text("[]")

    analysis = analyse(sweep, reps=500, curve_reps=200)
    reasons = {s.path.name: s.reason for s in analysis.skipped}
    assert reasons == {
        "crashed": "no finished.json (unfinished or crashed)",
        "nan": "non-finite eval return nan at frame 1000",
        "empty": "empty metrics/scalars/eval/reward.csv",
        "missing": "missing metrics/scalars/eval/reward.csv",
        "broken_finished": reasons["broken_finished"],
        "malformed": "malformed line 2 of metrics/scalars/eval/reward.csv: '2000;6.0'",
        "unreadable_record": reasons["unreadable_record"],
    }
    assert reasons["broken_finished"].startswith("finished.json unreadable")
    assert reasons["unreadable_record"] == "run.json has no 'run' object"
    uni = by_label(analysis)["DDPG · uniform"]
    assert uni.n_seeds == 3 and uni.final[0] == pytest.approx(-399.0)
    summary = write_sweep(analysis, tmp_path / "out")["summary.md"].read_text()
    for name, reason in reasons.items():
        assert f"- `{name}`: {reason}" in summary


def test_no_usable_runs_is_a_clear_error_and_nonzero_exit(tmp_path, capsys):
    write_run(tmp_path / "runs" / "0", finished=False)
    assert main([str(tmp_path / "runs")]) == 1
    err = capsys.readouterr().err
    assert "1 run directories, none usable" in err and "no finished.json" in err
    (tmp_path / "nothing").mkdir()
    assert main(["sweep", str(tmp_path / "nothing")]) == 1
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
    assert main(["sweep", str(sweep), "--reps", "50", "--curve-reps", "20"]) == 0
    assert (sweep / "analysis" / "summary.md").is_file()  # the default --out
    for argv, expected in ((["--help"], "export"), (["sweep", "--help"], "--threshold")):
        with pytest.raises(SystemExit) as exit_info:
            build_parser().parse_args(argv)
        assert exit_info.value.code == 0 and expected in capsys.readouterr().out


@pytest.mark.slow
def test_old_module_invocations_still_work(tmp_path):
    sweep = make_sweep(tmp_path / "sweep", seeds=1, with_batches=False)
    target = tmp_path / "docs" / "runs" / "s"
    export = [sys.executable, "-m", "torchrl_select.analysis.export", str(sweep), str(target)]
    done = subprocess.run(export, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0 and "copied 2 finished run(s)" in done.stdout, done.stderr
    results = [sys.executable, "-m", "torchrl_select.analysis.results", "--help"]
    done = subprocess.run(results, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0 and "--runs" in done.stdout, done.stderr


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


def test_a_preset_and_its_explicit_arguments_are_one_group(tmp_path):
    root = tmp_path / "runs"
    write_run(root / "a", seed=0, sampler="topk2")
    write_run(root / "b", seed=1, sampler="topk", T=2)  # sampler=topk sampler.T=2
    write_run(root / "c", seed=2, sampler="topk", T=3)
    runs, skipped = load_runs(root)
    assert not skipped
    groups = group_runs(runs)
    assert [(g.label, len(g.runs)) for g in groups] == [
        ("DDPG · top-k T=2", 2),
        ("DDPG · top-k T=3", 1),
    ]  # noqa: E501


def test_runs_made_before_run_json_are_skipped_naming_it(tmp_path):
    sweep = make_sweep(tmp_path / "sweep", seeds=2)
    write_run(sweep / "old", seed=7, record=False)  # only .hydra/, as before run.json existed
    analysis = analyse(sweep, reps=100, curve_reps=20)
    assert sum(s.n_seeds for s in analysis.summaries) == 4
    ((path, reason, kind),) = [(s.path, s.reason, s.kind) for s in analysis.skipped]
    assert (path.name, reason, kind) == ("old", "no run.json", "no run.json")


def test_probability_of_improvement_compares_within_the_same_algorithm(tmp_path):
    root = tmp_path / "runs"
    job = 0
    for algo, base in (("ddpg", 0.0), ("td3", 500.0)):
        for sampler, lead in (("uniform", 0.0), ("topk2", 10.0)):
            for seed in range(3):
                returns = [base + lead + seed] * len(FRAMES)
                write_run(root / str(job), seed=seed, sampler=sampler, algo=algo, returns=returns)
                job += 1
    analysis = analyse(root, reps=500, curve_reps=100)
    assert [s.group.label for s in analysis.summaries] == [
        "DDPG · uniform", "DDPG · top-k T=2", "TD3 · uniform", "TD3 · top-k T=2"
    ]  # fmt: skip
    for s in analysis.summaries[1::2]:
        assert s.reference.group.key[0] == s.group.key[0]
        # +10 over the same algorithm's uniform: P = P(seed + 10 > seed') = 1 for seeds 0..2
        assert s.improvement.poi[0] == 1.0


def test_runs_without_batch_rewards_are_noted_and_histogram_omitted(tmp_path):
    sweep = make_sweep(tmp_path / "sweep", seeds=2, with_batches=False)
    files = write_sweep(analyse(sweep, reps=100, curve_reps=50), tmp_path / "out")
    assert "batch_reward_hist.png" not in files
    summary = files["summary.md"].read_text()
    assert "no batch_rewards.csv: not in the batch-reward histogram" in summary


def test_resumed_run_duplicate_steps_keep_the_last_value(tmp_path):
    path = tmp_path / "reward.csv"
    path.write_text("0,1.0\n1000,2.0\n1000,2.5\n2000,3.0\n\n")
    frames, values = read_eval_curve(path)
    assert frames.tolist() == [0, 1000, 2000] and values.tolist() == [1.0, 2.5, 3.0]


def test_default_threshold_by_environment(tmp_path):
    assert default_threshold("HalfCheetah-v5") == 4800.0  # Gymnasium's registry
    assert default_threshold("Pendulum-v1") == -200.0  # registered without one: the table
    assert default_threshold("NoSuchEnv-v0") is None
    root = tmp_path / "runs"
    write_run(root / "0", env_name="NoSuchEnv-v0")
    (summary,) = analyse(root, reps=50, curve_reps=10).summaries
    assert summary.threshold is None
    assert (
        "none (pass --threshold)"
        in write_sweep(analyse(root), tmp_path / "o")["summary.md"].read_text()
    )  # noqa: E501
    assert analyse(root, threshold=-500.0, reps=50, curve_reps=10).summaries[0].threshold == -500.0


def test_repeated_seeds_and_differing_budgets_in_one_group_are_flagged(tmp_path):
    root = tmp_path / "runs"
    write_run(root / "first" / "0", seed=0)
    write_run(root / "second" / "0", seed=0, frames=(0, 1000, 2000))
    summary = write_sweep(analyse(root, reps=100, curve_reps=50), tmp_path / "o")["summary.md"]
    text = summary.read_text()
    assert "pools runs with the same seed (0)" in text
    assert "pools runs of different total_frames (2000, 3000)" in text


def test_environments_get_their_own_panel_and_threshold(tmp_path):
    root = tmp_path / "runs"
    for seed in range(2):
        write_run(root / f"p{seed}", seed=seed)
        write_run(root / f"c{seed}", seed=seed, env_name="HalfCheetah-v5",
                  returns=[0.0, 1000.0, 2000.0, 5000.0 + seed])  # fmt: skip
    analysis = analyse(root, reps=100, curve_reps=50)
    by_env = {s.group.key[1]: s for s in analysis.summaries}
    assert by_env["Pendulum-v1"].threshold == -200.0
    assert by_env["HalfCheetah-v5"].threshold == 4800.0
    assert by_env["HalfCheetah-v5"].frames_to_threshold == 3000
    assert by_env["HalfCheetah-v5"].group.label == "DDPG · uniform · HalfCheetah-v5"
    assert write_sweep(analysis, tmp_path / "o")["learning_curves.png"].stat().st_size > 0


def test_seeds_without_a_common_frame_range_are_skipped_not_crashing(tmp_path):
    root = tmp_path / "runs"
    write_run(root / "early", seed=0, frames=(0, 1000), returns=[0.0, 1.0])
    write_run(root / "late", seed=1, frames=(5000, 6000), returns=[0.0, 1.0])
    write_run(root / "topk", seed=0, sampler="topk", T=2)
    analysis = analyse(root, reps=100, curve_reps=50)
    assert [s.group.label for s in analysis.summaries] == ["DDPG · top-k T=2"]
    assert {s.path.name for s in analysis.skipped} == {"early", "late"}
    assert "share no frame range" in analysis.skipped[0].reason


def test_bad_interval_settings_exit_nonzero(tmp_path, capsys):
    write_run(tmp_path / "runs" / "0")
    assert main([str(tmp_path / "runs"), "--confidence", "95"]) == 1
    assert "confidence must lie in (0, 1)" in capsys.readouterr().err


def test_arm_presets_of_a_seed_study_group_and_compare_to_uniform(tmp_path):
    root = tmp_path / "multirun"
    arms = {"uniform": 0.0, "topk2": 5.0, "topk3": -5.0, "interval2": 1.0}
    job = 0
    for arm, lead in arms.items():
        for seed in range(3):
            write_run(root / str(job), seed=seed, sampler=arm, returns=[lead + seed] * len(FRAMES))
            job += 1
    summaries = by_label(analyse(root, reps=200, curve_reps=50))
    assert list(summaries) == [
        "DDPG · uniform", "DDPG · interval T=2", "DDPG · top-k T=2", "DDPG · top-k T=3"
    ]  # fmt: skip
    poi = {label: s.improvement.poi[0] for label, s in summaries.items() if s.improvement}
    assert (poi["DDPG · top-k T=2"], poi["DDPG · top-k T=3"]) == (1.0, 0.0)
    # interval2 leads by 1 over seeds 0..2: pairs (x, y) with x = s + 1 > y = s' unless s' >= s + 1
    assert poi["DDPG · interval T=2"] == pytest.approx((6 + 0.5 * 2) / 9)
