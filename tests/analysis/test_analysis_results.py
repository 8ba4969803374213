"""docs/RESULTS.md generation and the export of finished runs, on FABRICATED run directories.

The metrics are test fixtures with answers known by construction (arm leads per seed); nothing
here is a result.
"""

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from test_analysis import FRAMES, write_run

from torchrl_select import rundir
from torchrl_select.analysis import analyse
from torchrl_select.analysis.cli import main
from torchrl_select.analysis.export import export_runs
from torchrl_select.analysis.results import Claim, evaluate_claims, write_results

TEMPLATE = Path(__file__).resolve().parents[2] / "docs" / "results" / "template.md"


def results_main(argv):
    return main(["results", *argv])


def export_main(argv):
    return main(["export", *argv])


def docs_dir(out):
    """A docs/ folder with the page's template, as the repository's."""
    (out / "results").mkdir(parents=True, exist_ok=True)
    shutil.copy(TEMPLATE, out / "results" / "template.md")
    return out


# arm -> lead over uniform in every seed's return; interval3 equals interval2 exactly
LEADS = {"uniform": 0.0, "topk2": 500.0, "topk3": 200.0, "interval2": -300.0, "interval3": -300.0}


def make_study(root, seeds=5, leads=LEADS):
    """A seed_study-shaped sweep: one job per (seed, arm), batch |reward| scaled by the lead."""
    root.mkdir(parents=True)
    task = "    - experiment=seed_study\n    - hydra/launcher=local_parallel\n"
    (root / "multirun.yaml").write_text(f"hydra:\n  overrides:\n    task:\n{task}")
    rng = np.random.default_rng(0)
    job = 0
    for seed in range(seeds):
        for arm, lead in leads.items():
            returns = [100.0 * i + 10.0 * seed + lead * i for i in range(len(FRAMES))]
            scale = 1.0 if arm == "uniform" else 2.0
            batch = np.abs(rng.normal(0, scale, size=(len(FRAMES), 32)))
            write_run(root / str(job), seed=seed, sampler=arm, returns=returns, batch=batch,
                      env_name="HalfCheetah-v5")  # fmt: skip
            job += 1
    return root


def verdicts(tests):
    return {(t.claim.higher, t.claim.lower, t.claim.metric): t.verdict for t in tests}


def test_claims_verdicts_follow_the_fabricated_leads(tmp_path):
    analysis = analyse(make_study(tmp_path / "seed_study"), reps=500, curve_reps=50)
    found = verdicts(evaluate_claims(analysis))
    assert found[("topk2", "uniform", "auc")] == "holds"
    assert found[("topk2", "uniform", "final")] == "holds"
    assert found[("topk2", "topk3", "auc")] == "holds"
    assert found[("interval2", "uniform", "auc")] == "reversed"
    assert found[("interval2", "interval3", "auc")] == "no difference detected"
    assert found[("topk2", "uniform", "batch_median")] == "holds"  # scale 2 against 1
    assert found[("interval2", "uniform", "batch_median")] == "holds"


def test_overlapping_arms_are_undecided_and_one_seed_is_too_few(tmp_path):
    leads = {"uniform": 0.0, "topk2": 0.5}  # seeds 10 apart, final lead 1.5: they overlap
    analysis = analyse(make_study(tmp_path / "a", leads=leads), reps=500, curve_reps=50)
    claim = Claim("t", "topk2", "uniform", "final")
    (test,) = evaluate_claims(analysis, [claim])
    assert test.verdict == "undecided" and test.comparison.poi[1] < 0.5 < test.comparison.poi[2]
    assert test.comparison.same_seed_wins == (5, 5)  # seed by seed, topk2 is always ahead
    single = analyse(make_study(tmp_path / "b", seeds=1, leads=leads), reps=50, curve_reps=10)
    (test,) = evaluate_claims(single, [claim])
    assert (test.comparison.n, test.verdict) == ((1, 1), "too few seeds")


@pytest.mark.parametrize(("seeds", "verdict"), [(2, "too few seeds"), (3, "holds"), (4, "holds")])
def test_a_complete_separation_needs_enough_seeds_to_hold(tmp_path, seeds, verdict):
    # topk2 beats uniform on every seed, so every bootstrap replicate gives P = 1; only the
    # rank test sees that 2 seeds a side cannot rule out chance (p = 1/6; 3 a side: 1/20).
    leads = {"uniform": 0.0, "topk2": 500.0}
    analysis = analyse(
        make_study(tmp_path / "s", seeds=seeds, leads=leads), reps=200, curve_reps=20
    )
    claim = Claim("t", "topk2", "uniform", "auc")
    (test,) = evaluate_claims(analysis, [claim])
    assert test.comparison.poi == (1.0, 1.0, 1.0)
    assert test.p_value == pytest.approx(1 / math.comb(2 * seeds, seeds))
    assert test.comparison.test.method == f"exact, {math.comb(2 * seeds, seeds)} splits"
    assert test.verdict == verdict


def test_claims_are_tested_within_each_algorithm(tmp_path):
    root = tmp_path / "algo_study"
    root.mkdir()
    (root / "multirun.yaml").write_text("hydra: {}\n")
    job = 0
    for algo, lead in (("td3", 100.0), ("sac", -100.0)):
        for seed in range(3):
            for arm in ("uniform", "topk2"):
                returns = [seed + (lead if arm == "topk2" else 0.0) * i for i in range(4)]
                write_run(root / str(job), seed=seed, sampler=arm, algo=algo, returns=returns)
                job += 1
    tests = evaluate_claims(analyse(root, reps=200, curve_reps=20))
    by_algo = {(t.context, t.claim.metric): t.verdict for t in tests}
    assert by_algo[("TD3, Pendulum-v1", "final")] == "holds"
    assert by_algo[("SAC, Pendulum-v1", "final")] == "reversed"


def test_the_group_table_and_the_claims_print_one_number(tmp_path):
    leads = {"uniform": 0.0, "topk2": 0.5, "topk3": 0.2}  # overlapping: intervals are wide
    analysis = analyse(make_study(tmp_path / "s", leads=leads), reps=300, curve_reps=20)
    claim = Claim("t", "topk2", "uniform", "final")
    (test,) = evaluate_claims(analysis, [claim])
    topk2 = next(s for s in analysis.summaries if s.group.key[2] == "topk2")
    assert test.comparison == topk2.improvement  # the same interval, whatever came first
    (alone,) = evaluate_claims(analysis, [claim])
    assert alone.comparison == test.comparison


def test_results_md_is_regenerated_identically_with_the_discussion(tmp_path):
    runs, out = tmp_path / "runs", docs_dir(tmp_path / "docs")
    make_study(runs / "seed_study")
    (runs / "notes").mkdir()  # no multirun.yaml: not a study
    (out / "results" / "discussion.md").write_text("## Discussion\n\nHand-written words.\n")
    assert results_main(["--runs", str(runs), "--out", str(out), "--reps", "300"]) == 0
    text = (out / "RESULTS.md").read_text()
    assert "### seed_study" in text and "| holds |" in text and "| reversed |" in text
    assert "| 0.004 (exact, 252 splits) |" in text  # the test that ran, named
    assert "python examples/ddpg_halfcheetah.py -m experiment=seed_study" in text
    assert text.rstrip().endswith("Hand-written words.")
    for name in ("learning_curves.png", "batch_reward_hist.png", "table.md", "summary.md"):
        assert (out / "results" / "seed_study" / name).is_file()
    assert "## A trained cheetah" not in text  # no rendered frames yet
    write_results(runs, out, reps=300)
    assert (out / "RESULTS.md").read_text() == text
    (out / "results" / "stages.png").write_bytes(b"")  # the renders are linked when present
    text = write_results(runs, out, reps=300).read_text()
    assert "![the policy during training](results/stages.png)" in text
    assert "results/strip.png" not in text


def test_results_without_any_finished_run_is_a_clear_error(tmp_path, capsys):
    study = tmp_path / "runs" / "s"
    write_run(study / "0", finished=False)
    (study / "multirun.yaml").write_text("hydra: {}\n")
    out = docs_dir(tmp_path / "o")
    assert results_main(["--runs", str(tmp_path / "runs"), "--out", str(out)]) == 1
    assert "no study below" in capsys.readouterr().err


def test_export_copies_small_files_of_finished_runs_only(tmp_path, capsys):
    sweep = make_study(tmp_path / "multirun", seeds=1, leads={"uniform": 0.0, "topk2": 1.0})
    (sweep / "0" / "checkpoints" / "checkpoint-1").mkdir(parents=True)
    (sweep / "0" / "checkpoints" / "checkpoint-1" / "buffer.bin").write_bytes(b"x" * 1000)
    (sweep / "1" / "finished.json").unlink()  # still running
    target = tmp_path / "docs" / "runs" / "seed_study"
    assert export_main([str(sweep), str(target)]) == 0
    assert "not finished, left out" in capsys.readouterr().out
    assert sorted(p.name for p in target.iterdir()) == ["0", "multirun.yaml"]
    copied = sorted(p.name for p in (target / "0").iterdir())
    assert copied == sorted(set(rundir.EXPORTED) - {"learning_curve.png"})
    assert export_runs(sweep, target) == ([], [sweep / "1"])  # nothing new to copy
    (sweep / "0" / "finished.json").write_text('{"frames": 6000, "updates": 1}\n')  # extended
    assert export_runs(sweep, target)[0] == [target / "0"]


def test_export_of_a_missing_directory_fails_clearly(tmp_path, capsys):
    assert export_main([str(tmp_path / "nope"), str(tmp_path / "t")]) == 1
    assert "is not a directory" in capsys.readouterr().err
    with pytest.raises(FileNotFoundError):
        export_runs(tmp_path / "nope", tmp_path / "t")


def test_results_md_names_each_machine_with_its_number_of_runs(tmp_path):
    runs, out = tmp_path / "runs", docs_dir(tmp_path / "docs")
    study = make_study(runs / "seed_study", seeds=2, leads={"uniform": 0.0, "topk2": 1.0})
    for job in range(4):
        record = rundir.read_record(study / str(job))
        record["machine"]["cpu"] = "cpu A" if job < 3 else "cpu B"
        record["software"]["code"] = f"commit {job}"  # the code does not split a machine
        rundir.write_record(study / str(job), record)
    text = write_results(runs, out, reps=100).read_text()
    assert "Machine of 3 runs: cpu A (2 cores)" in text and "(seed_study 3)." in text
    assert "Machine of 1 run: cpu B (2 cores)" in text and "(seed_study 1)." in text
    # each group's host CPUs: uniform is jobs 0 and 2, top-k jobs 1 and 3
    assert "| DDPG · uniform | 0, 1 | 3,000 | 0 min | cpu A (2) |" in text
    assert "| DDPG · top-k T=2 | 0, 1 | 3,000 | 0 min | cpu A (1), cpu B (1) |" in text
