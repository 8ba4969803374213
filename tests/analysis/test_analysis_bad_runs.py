"""One bad run in a sweep (issue 29): skipped with a one-line reason naming its file, counted by
why, never averaged in, and never aborting or hanging the analysis. FABRICATED fixtures."""

import os
from pathlib import Path

import pytest
import yaml
from test_analysis import FRAMES, by_label, make_sweep, write_run

from torchrl_select import rundir
from torchrl_select.analysis import analyse, write_sweep
from torchrl_select.analysis.cli import main
from torchrl_select.analysis.report import plot_learning_curves
from torchrl_select.analysis.runs import load_yaml

HUGE = [1e6] * len(FRAMES)  # would move every IQM if it were averaged in


def skipped_by_name(sweep):
    analysis = analyse(sweep, reps=100, curve_reps=50)
    uni = by_label(analysis)["DDPG · uniform"]
    assert uni.n_seeds == 2 and uni.final[0] == pytest.approx(-399.5)  # the good seeds only
    return {s.path.name: (s.reason, s.kind) for s in analysis.skipped}


def unreadable(monkeypatch, bad: Path, method: str) -> None:
    """``bad`` raises PermissionError (we run as root here, where chmod 000 reads anyway)."""
    original = getattr(Path, method) if method != "scandir" else os.scandir

    def refuse(path, *args, **kwargs):
        if Path(path) == bad:
            raise PermissionError(13, "Permission denied", str(path))
        return original(path, *args, **kwargs)

    if method == "scandir":
        monkeypatch.setattr(os, "scandir", refuse)
    else:
        monkeypatch.setattr(Path, method, refuse)


@pytest.fixture
def sweep(tmp_path):
    return make_sweep(tmp_path / "sweep", seeds=2, with_batches=False)


def test_step_of_inf_skips_the_run(sweep):
    bad = write_run(sweep / "inf", seed=9, returns=HUGE)
    (bad / rundir.EVAL_RETURN).write_text("1000,5.0\ninf,6.0\n")
    reason = "malformed line 2 of metrics/scalars/eval/reward.csv: 'inf,6.0'"
    assert skipped_by_name(sweep) == {"inf": (reason, "bad eval curve")}


def test_non_utf8_byte_in_a_csv_names_the_file(sweep):
    bad = write_run(sweep / "latin1", seed=9, returns=HUGE)
    (bad / rundir.EVAL_RETURN).write_bytes(b"1000,5.0\n2000,\xff6.0\n")
    reason = "metrics/scalars/eval/reward.csv is not UTF-8 (byte 0xff at offset 14)"
    assert skipped_by_name(sweep) == {"latin1": (reason, "unreadable")}


def test_deeply_nested_run_json_is_skipped_not_a_recursion_error(sweep):
    bad = write_run(sweep / "nested", seed=9, returns=HUGE)
    (bad / rundir.RUN_RECORD).write_text("[" * 100_000 + "]" * 100_000)
    reason = "run.json unreadable: nested too deeply"
    assert skipped_by_name(sweep) == {"nested": (reason, "unreadable")}


def test_unreadable_finished_json_is_skipped(sweep, monkeypatch):
    bad = write_run(sweep / "locked", seed=9, returns=HUGE)
    unreadable(monkeypatch, bad / rundir.FINISHED, "read_bytes")
    reason = "finished.json unreadable: Permission denied"
    assert skipped_by_name(sweep) == {"locked": (reason, "unreadable")}


def test_non_utf8_directory_name_is_skipped_before_any_computing(sweep, tmp_path, capsys):
    write_run(Path(os.fsdecode(bytes(sweep) + b"/caf\xe9")), seed=9, returns=HUGE)
    reason = ("directory name is not UTF-8", "name not UTF-8")
    assert skipped_by_name(sweep) == {"caf\\xe9": reason}
    assert main([str(sweep), "--out", str(tmp_path / "out"), "--reps", "50"]) == 0
    printed = capsys.readouterr().out
    assert "4 runs in 2 group(s), 1 skipped (1 name not UTF-8)" in printed
    assert "caf\\xe9: directory name is not UTF-8" in printed
    assert "`caf\\xe9`: directory name is not UTF-8" in (tmp_path / "out/summary.md").read_text()


def test_a_last_row_cut_off_mid_line_is_dropped_and_reported(sweep):
    cut = write_run(sweep / "cut", seed=2, returns=[-1000.0, -800.0, -600.0, -400.0])
    with (cut / rundir.EVAL_RETURN).open("a") as f:
        f.write("4000,-9")  # a write cut off: no newline
    analysis = analyse(sweep, reps=100, curve_reps=50)
    (run,) = [r for s in analysis.summaries for r in s.group.runs if r.path.name == "cut"]
    assert run.frames.tolist() == list(FRAMES) and run.returns[-1] == -400.0  # -9 left out
    note = "last line of metrics/scalars/eval/reward.csv cut off (no newline), dropped: '4000,-9'"
    assert run.notes[0] == note
    assert f"- `cut`: {note}" in write_sweep(analysis, sweep / "out")["summary.md"].read_text()


def test_an_unreadable_run_directory_is_counted(sweep, monkeypatch, capsys):
    write_run(sweep / "locked", seed=9, returns=HUGE)
    unreadable(monkeypatch, sweep / "locked", "scandir")
    assert main([str(sweep), "--out", str(sweep / "out"), "--reps", "50"]) == 0
    printed = capsys.readouterr().out
    assert "4 runs in 2 group(s), 1 skipped (1 unreadable directory)" in printed
    why = "directory unreadable: Permission denied (runs below it are not counted)"
    assert f"skipped {sweep / 'locked'}: {why}" in printed


BOMB = ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]'] + [
    f"{c}: &{c} [{','.join(['*' + p] * 9)}]" for p, c in zip("abcdefgh", "bcdefghi", strict=True)
]  # 9**9 strings if expanded


def test_yaml_alias_bomb_is_refused_at_once(sweep):
    bad = write_run(sweep / "bomb", seed=9, returns=HUGE, record=False)
    (bad / rundir.HYDRA_CONFIG).write_text("\n".join(BOMB) + "\n")  # a run's: never parsed
    assert skipped_by_name(sweep) == {"bomb": ("no run.json", "no run.json")}
    (sweep / "multirun.yaml").write_text("\n".join(BOMB) + "\n")  # a study's: refused
    with pytest.raises(yaml.composer.ComposerError, match="aliases are refused"):
        load_yaml(sweep / "multirun.yaml")


def test_summary_flags_arms_with_fewer_than_5_seeds(sweep):
    summary = write_sweep(analyse(sweep, reps=100, curve_reps=50), sweep / "out")
    text = summary["summary.md"].read_text()
    few = "has only 2 seed(s), fewer than 5: its intervals are not reliable."
    assert f"Warning: group **DDPG · uniform** {few}" in text
    assert f"Warning: group **DDPG · top-k T=2** {few}" in text


def test_plot_titles_name_the_algorithm(tmp_path, monkeypatch):
    root = tmp_path / "runs"
    for job, algo in enumerate(("sac", "sac", "td3")):
        write_run(root / str(job), seed=job, algo=algo)
    titles = []
    monkeypatch.setattr("matplotlib.axes.Axes.set", lambda ax, **kw: titles.append(kw["title"]))
    plot_learning_curves(analyse(root, reps=50, curve_reps=20).summaries, tmp_path / "c.png")
    assert titles == ["SAC, TD3 on Pendulum-v1: IQM, 95% bootstrap CI"]
