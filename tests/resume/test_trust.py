"""Runs you can trust (issue 14): each test reproduces an attack or a fault on a checkpoint.

A checkpoint is data: a pickle planted in it, or a foreign ``_target_`` in its saved config,
never runs (the marker file the payload would write stays absent) and the resume fails saying
why. A damaged checkpoint is refused with one line naming the file, and nothing is moved. A resume
override that disagrees with the checkpoint is an error, even one equal to the default. An
export never copies what a symbolic link points to.
"""

from __future__ import annotations

import json
import os
import pickle
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from _tiny import ENV, SCRIPT, SMALL
from _tiny import compose as _compose
from _tiny import metrics as _metrics
from tensordict import TensorDict
from test_analysis import write_run
from torchrl.checkpoint import Checkpoint, CheckpointRotation
from torchrl.data import LazyMemmapStorage, LazyTensorStorage, TensorDictReplayBuffer

import torchrl_select.training.resume as checkpoint_module
import torchrl_select.training.train as training
from torchrl_select import IntervalSampler
from torchrl_select.analysis.export import export_runs
from torchrl_select.training.resume import (
    DATA_SUFFIXES,
    INTEGRITY_FILE,
    SealedRotation,
    checkpoint_dir,
    data_checkpoint,
    find_resume,
    resume_config,
    seal,
    verify,
)


class Payload:
    """Unpickling this writes ``marker``: what a crafted file in a checkpoint would do."""

    def __init__(self, marker: Path) -> None:
        self.marker = str(marker)

    def __reduce__(self):
        return (exec, (f"open({self.marker!r}, 'w').write('ran')",))


def checkpoints(run_dir: Path) -> list[Path]:
    return sorted(checkpoint_dir(run_dir).glob("checkpoint-*"))


def component(checkpoint: Path, name: str) -> Path:
    (path,) = (checkpoint / "components").glob(f"*-{name}")
    return path


def stored_tensor(checkpoint: Path, name: str, key: str) -> Path:
    """The memmap file of state-dict entry ``key`` (e.g. ``next.reward``) of a component."""
    folder = component(checkpoint, name)
    found = []

    def walk(node):  # TorchRL's schema: {"kind": ..., "items": [[key, value], ...]}
        if isinstance(node, dict):
            for pair in node.get("items", []):
                if isinstance(pair, list) and len(pair) == 2:
                    k, v = pair
                    if k.get("value") == key and v.get("kind") == "tensor":
                        found.append(v["key"])
                    walk(v)
                else:
                    walk(pair)

    walk(json.loads((folder / "state.json").read_text()))
    (tensor,) = found
    return folder / "state" / f"{tensor}.memmap"


def run_id(run_dir: Path) -> str | None:
    return json.loads((run_dir / "run.json").read_text()).get("id")


def edit_config(run_dir: Path, edit) -> None:
    """Rewrites the saved config of every checkpoint and re-seals it (a crafted run dir)."""
    for checkpoint in checkpoints(run_dir):
        path = component(checkpoint, "config") / "value.json"
        config = json.loads(path.read_text())
        edit(config)
        path.write_text(json.dumps(config))
        seal(checkpoint, run_id(run_dir))


# --------------------------------------------------------------------------- code in data


@pytest.fixture(scope="module")
def legacy_run(tmp_path_factory) -> Path:
    """A 400-frame run checkpointed the way main did before issue 14: TorchRL's default
    adapters (the buffer's ``dumps``, with ``prefetch.pkl``) and no integrity record."""
    run_dir = tmp_path_factory.mktemp("legacy")
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(checkpoint_module, "data_checkpoint", lambda **c: Checkpoint(**c))
        patch.setattr(
            checkpoint_module,
            "SealedRotation",
            lambda directory, keep_last, run_id=None: CheckpointRotation(
                directory, keep_last=keep_last
            ),
        )
        training.train(_compose(SMALL), run_dir)
    return run_dir


def test_a_pickle_in_an_old_checkpoints_prefetch_pkl_does_not_run(legacy_run, tmp_path):
    run = Path(shutil.copytree(legacy_run, tmp_path / "run"))
    (run / "finished.json").unlink()
    marker = tmp_path / "ran"
    for checkpoint in checkpoints(run):
        prefetch = component(checkpoint, "replay_buffer") / "prefetch.pkl"
        assert prefetch.is_file()  # the old format really holds one
        prefetch.write_bytes(pickle.dumps(Payload(marker)))
    # Control: TorchRL's own ReplayBuffer.loads runs it (what a resume did before).
    control = tmp_path / "control"
    (tmp_path / "control_rb").mkdir()
    shutil.copytree(component(checkpoints(run)[-1], "replay_buffer"), tmp_path / "control_rb/c")
    (tmp_path / "control_rb/c/prefetch.pkl").write_bytes(pickle.dumps(Payload(control)))
    TensorDictReplayBuffer(storage=LazyTensorStorage(2000)).loads(tmp_path / "control_rb/c")
    assert control.is_file()

    for _ in range(2):  # as found, then with integrity records forged for it
        with pytest.raises(ValueError, match="'torchrl.dump_load', which resume does not read"):
            training.train(_compose([*SMALL, f"resume={run}"]), run)
        assert not marker.exists()
        for checkpoint in checkpoints(run):
            seal(checkpoint)
    # resume=auto neither loads nor discards it
    with pytest.raises(ValueError, match="finish the run with the code that wrote it") as err:
        training.train(_compose([*SMALL, "resume=auto"]), run)
    print(err.value)
    assert not marker.exists() and len(checkpoints(run)) == 2 and "\n" not in str(err.value)


def test_a_pickle_planted_in_a_checkpoint_is_never_read_even_when_resealed(run_copy, tmp_path):
    marker = tmp_path / "ran"
    for checkpoint in checkpoints(run_copy):
        for name in ("replay_buffer", "learner.loss_module"):
            folder = component(checkpoint, name)
            (folder / "prefetch.pkl").write_bytes(pickle.dumps(Payload(marker)))
            torch.save(Payload(marker), folder / "state.pt")
        seal(checkpoint, run_id(run_copy))  # the attacker rewrote the integrity record too
    more = [*SMALL, "collector.total_frames=600", f"resume={run_copy}"]
    assert training.train(_compose(more), run_copy).frames == 600  # the data was loaded
    assert not marker.exists()


def test_a_foreign_target_in_the_saved_config_does_not_run(run_copy, tmp_path):
    marker, control = tmp_path / "ran", tmp_path / "control"
    weights = tmp_path / "weights.pt"
    torch.save(Payload(control), weights)
    torch.load(weights, weights_only=False)  # control: the target would run the payload
    assert control.is_file()
    torch.save(Payload(marker), weights)
    # The saved config names the loader outright, and (the case) through a resolver
    # that makes the _target_ only when the config is resolved.
    loader = {"_target_": "torch.load", "f": str(weights), "weights_only": False}
    crafted = [
        lambda config: config.update(sampler=loader),
        lambda config: config["sampler"].update(x="${oc.create:" + json.dumps(loader) + "}"),
    ]
    (run_copy / "finished.json").unlink()
    for craft in crafted:
        shutil.copytree(run_copy, tmp_path / "crafted", dirs_exist_ok=True)
        edit_config(tmp_path / "crafted", craft)
        run = tmp_path / "crafted"
        with pytest.raises(ValueError, match="different config") as err:  # the Hydra path
            resume_config(_compose([f"resume={run}"]), find_resume(run), [f"resume={run}"])
        print(err.value)
        assert "sampler." in str(err.value) and not marker.exists()
        with pytest.raises(ValueError, match="different config"):  # a config built in code
            training.train(_compose([*SMALL, f"resume={run}"]), run)
        assert not marker.exists()
        shutil.rmtree(run)


@pytest.mark.parametrize(
    "override",
    [
        "sampler._target_=torch.load",
        "+sampler.x=${oc.create:{_target_:torch.load}}",
        "seed=${oc.env:HOME}",
        "sampler=../../../tmp/evil",
        "sampler={_target_:torch.load}",
    ],
)
def test_a_recorded_override_that_could_name_code_is_refused(run_copy, override):
    record = json.loads((run_copy / "run.json").read_text())
    record["choices"]["overrides"].append(override)
    (run_copy / "run.json").write_text(json.dumps(record))
    with pytest.raises(ValueError, match="which a resume does not apply") as err:
        resume_config(_compose([f"resume={run_copy}"]), find_resume(run_copy), [])
    print(err.value)
    assert override in str(err.value) and "\n" not in str(err.value)


@pytest.mark.slow
def test_a_run_with_your_own_sampler_resumes_where_its_target_is_restated(tmp_path):
    own = [*SMALL, "sampler._target_=_own_sampler.OwnUniformSampler"]
    training.train(_compose(own), tmp_path, overrides=own)
    resume = [f"resume={tmp_path}", "collector.total_frames=600"]
    with pytest.raises(ValueError, match="records the override 'sampler._target_="):
        training.train(_compose(resume), tmp_path, overrides=resume)
    typed = [*resume, "sampler._target_=_own_sampler.OwnUniformSampler"]  # the user's word
    assert training.train(_compose(typed), tmp_path, overrides=typed).frames == 600


def test_a_checkpoint_holds_only_json_and_memmaps(checkpointed_run):
    for checkpoint in checkpoints(checkpointed_run):
        files = [p for p in checkpoint.rglob("*") if p.is_file()]
        assert files and all(p.name.endswith(DATA_SUFFIXES) for p in files), files
        assert verify(checkpoint) == run_id(checkpointed_run)


@pytest.mark.parametrize("storage", ["tensor", "memmap"])
@pytest.mark.parametrize("prefetch", [0, 1, 3])
def test_the_replay_buffer_round_trips_as_data(tmp_path, storage, prefetch):
    # With prefetch >= 2, TorchRL runs that many worker threads on the buffer's one generator,
    # so which batch gets which draws varies from run to run, checkpoint or not: there, only
    # the saved queue itself is compared.
    def buffer(name):
        size = 300
        store = LazyTensorStorage(size) if storage == "tensor" else None
        store = store or LazyMemmapStorage(size, scratch_dir=tmp_path / name)
        sampler = IntervalSampler(T=2, selected_batches=2, uniform_batches=1)
        return TensorDictReplayBuffer(
            storage=store,
            sampler=sampler,
            batch_size=16,
            prefetch=prefetch or None,
            generator=torch.Generator().manual_seed(1),
        )

    rows = torch.arange(400.0)
    data = TensorDict(
        observation=rows[:, None].expand(400, 3).clone(),
        next=TensorDict(reward=torch.sin(rows)[:, None], batch_size=[400]),
        batch_size=[400],
    )
    source, target = buffer("a"), buffer("b")
    source.extend(data[:250])
    for _ in range(4):  # the sampler's phase, the generator and the prefetch queue move on
        source.sample()
    data_checkpoint(rb=source).save(tmp_path / "c")
    files = [p for p in (tmp_path / "c").rglob("*") if p.is_file()]
    assert all(p.name.endswith(DATA_SUFFIXES) for p in files), files  # no pickle written
    data_checkpoint(rb=target).load(tmp_path / "c")
    assert len(target) == 250 and target.sampler.batches_drawn == source.sampler.batches_drawn
    for rb in (source, target):
        rb.extend(data[250:])  # wraps around the capacity of 300
    for _ in range(6 if prefetch < 2 else prefetch):  # the queued batches first
        a, b = source.sample(), target.sample()
        assert torch.equal(a["observation"], b["observation"])
        assert torch.equal(a["next", "reward"], b["next", "reward"])
    if storage == "memmap":  # restored into its own scratch_dir, not into the checkpoint
        assert str(tmp_path / "b") in target.storage._storage["observation"].filename


# --------------------------------------------------------------------------- damage


def truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def zero_fill(path: Path) -> None:
    path.write_bytes(bytes(path.stat().st_size))


ACTOR_WEIGHT = "actor_network_params.module.0.module.0.weight"
FILES = {  # one file of each kind, in a checkpoint
    "weight": lambda c: stored_tensor(c, "learner.loss_module", ACTOR_WEIGHT),
    "reward memmap": lambda c: stored_tensor(c, "replay_buffer", "next.reward"),
    "state file": lambda c: component(c, "progress") / "state.json",
    "rng state": lambda c: stored_tensor(c, "rng", "torch_cpu"),
}


@pytest.mark.parametrize("damage", [truncate, zero_fill], ids=["truncated", "zero-filled"])
@pytest.mark.parametrize("kind", list(FILES))
def test_a_damaged_file_is_refused_in_one_line_naming_it(run_copy, kind, damage):
    newer = checkpoints(run_copy)[-1]
    damage(FILES[kind](newer))
    name = FILES[kind](newer).relative_to(newer).as_posix()
    with pytest.raises(ValueError, match="is damaged") as err:
        training.train(_compose([*SMALL, f"resume={run_copy}"]), run_copy)
    print(err.value)
    assert str(newer) in str(err.value) and repr(name) in str(err.value)
    assert "Nothing was loaded" in str(err.value) and "\n" not in str(err.value)


def _add_file(c: Path) -> None:
    (component(c, "noise") / "state" / "extra.memmap").write_bytes(b"\0" * 8)


def _remove_file(c: Path) -> None:
    next((component(c, "learner.optimizer") / "state").glob("*.memmap")).unlink()


def _unseal(c: Path) -> None:
    (c / INTEGRITY_FILE).unlink()


def _tear_record(c: Path) -> None:
    truncate(c / INTEGRITY_FILE)


@pytest.mark.parametrize(
    ("fault", "message"),
    [
        (_add_file, "holds 'components/"),
        (_remove_file, "lacks 'components/"),
        (_unseal, "has no readable integrity record"),
        (_tear_record, "has no readable integrity record"),
    ],
    ids=["added file", "removed file", "no record", "torn record"],
)
def test_an_unverifiable_newest_checkpoint_is_refused(run_copy, fault, message):
    fault(checkpoints(run_copy)[-1])
    with pytest.raises(ValueError, match=message):
        find_resume(run_copy)


def test_auto_resume_refuses_a_damaged_checkpoint_then_resumes_the_one_before_as_told(
    checkpointed_run, run_copy
):
    older, newer = checkpoints(run_copy)
    zero_fill(FILES["reward memmap"](newer))
    (run_copy / "finished.json").unlink()
    before = {p: p.stat().st_mtime_ns for p in run_copy.rglob("*")}
    with pytest.raises(ValueError, match="delete it to resume from the one before"):
        training.train(_compose([*SMALL, "resume=auto"]), run_copy)
    assert {p: p.stat().st_mtime_ns for p in run_copy.rglob("*")} == before  # nothing moved
    shutil.rmtree(newer)  # what the message says to do
    assert training.train(_compose([*SMALL, "resume=auto"]), run_copy).frames == 400
    attempts = [json.loads(line) for line in (run_copy / "attempts.jsonl").read_text().splitlines()]
    assert [(a["event"], a["frame"]) for a in attempts][-2:] == [("resume", 200), ("finished", 400)]
    assert _metrics(run_copy) == _metrics(checkpointed_run)  # frames 200-400 trained again
    verify(find_resume(run_copy).checkpoint)


def test_a_save_cut_off_before_its_seal_publishes_nothing(tmp_path, monkeypatch):
    rotation = SealedRotation(tmp_path, keep_last=2)
    first = rotation.save(data_checkpoint(n={"a": 1}), step=1)

    def killed(*args):  # the process dies between TorchRL's save and the seal
        raise SystemExit("killed")  # as a kill does, it skips the save's own clean-up

    monkeypatch.setattr(checkpoint_module, "seal", killed)
    with pytest.raises(SystemExit):
        rotation.save(data_checkpoint(n={"a": 2}), step=2)
    monkeypatch.undo()
    assert rotation.checkpoints() == (first,) and list(tmp_path.glob(".*stage*"))
    for step in (3, 4):
        rotation.save(data_checkpoint(n={"a": step}), step=step)
    assert [p.name[-1] for p in rotation.checkpoints()] == ["3", "4"]
    assert not list(tmp_path.glob(".*"))  # the next save cleared what the cut-off one left
    assert all(verify(p) is None for p in rotation.checkpoints())


# --------------------------------------------------------------------------- overrides


def test_a_resume_override_equal_to_the_default_is_refused(run_copy):
    # The case: saved with batch 32 and seed 3; asked for 256 and 0, both defaults.
    edit_config(run_copy, lambda config: config.update(seed=3))
    typed = ["optim.batch_size=256", "seed=0", f"resume={run_copy}"]
    with pytest.raises(ValueError, match="different config") as err:
        resume_config(_compose(typed), find_resume(run_copy), overrides=typed)
    print(err.value)
    assert "optim.batch_size: 32 in the checkpoint, 256 asked" in str(err.value)
    assert "seed: 3 in the checkpoint, 0 asked" in str(err.value)
    for group in ("env=halfcheetah", "algo=ddpg", "sampler=uniform"):  # the default options
        typed = [group, "algo=td3" if group == "algo=ddpg" else "seed=3", f"resume={run_copy}"]
        if group == "env=halfcheetah":
            with pytest.raises(ValueError, match="env.name: 'Pendulum-v1' in the checkpoint"):
                resume_config(_compose(typed), find_resume(run_copy), overrides=typed)
        elif group == "algo=ddpg":
            with pytest.raises(ValueError, match="algo._target_: "):
                resume_config(_compose(typed), find_resume(run_copy), overrides=typed)
        else:  # sampler=uniform agrees with this run, and so does seed=3
            assert resume_config(_compose(typed), find_resume(run_copy), overrides=typed).seed == 3
    agreeing = [*SMALL, "seed=3", "env=pendulum", "algo=ddpg", f"resume={run_copy}"]
    assert (
        resume_config(
            _compose(agreeing), find_resume(run_copy), overrides=agreeing
        ).optim.batch_size
        == 32
    )


def test_a_resume_preset_counts_every_key_it_pulls_in_even_the_root_defaults(run_copy):
    # pendulum_study pulls in env=pendulum through its defaults list; env.library is
    # "gymnasium" there and in the root default env, so only the preset's file says it.
    edit_config(run_copy, lambda config: config["env"].update(library="gym"))
    typed = ["experiment=pendulum_study", *SMALL[1:], f"resume={run_copy}"]  # no env=pendulum
    with pytest.raises(ValueError, match="env.library: 'gym' in the checkpoint, 'gymnasium' asked"):
        resume_config(_compose(typed), find_resume(run_copy), overrides=typed)
    edit_config(run_copy, lambda config: config["env"].update(library="gymnasium"))
    assert (
        resume_config(_compose(typed), find_resume(run_copy), overrides=typed).env.library
        == "gymnasium"
    )


@pytest.mark.slow
def test_the_script_refuses_a_default_valued_resume_override(checkpointed_run, tmp_path):
    args = [f"resume={checkpointed_run}", "optim.batch_size=256", "seed=0"]
    out = subprocess.run(
        [sys.executable, str(SCRIPT), *args, f"hydra.run.dir={tmp_path / 'h'}"],
        capture_output=True,
        text=True,
        env=ENV,
        cwd=tmp_path,
    )
    assert out.returncode == 2, out.stderr[-2000:]  # one line, like a config error
    assert "optim.batch_size: 32 in the checkpoint, 256 asked" in out.stderr, out.stderr[-2000:]
    assert "seed:" not in out.stderr  # seed=0 agrees with this run


# --------------------------------------------------------------------------- export


def test_export_copies_regular_files_and_skips_symlinks(tmp_path):
    run = tmp_path / "multirun" / "0"
    write_run(run)
    secret = tmp_path / "secret.txt"
    secret.write_text("root:x:0:0\n")
    os.symlink(secret, run / "metrics" / "scalars" / "passwd.csv")
    os.symlink(secret, run / "batch_rewards.csv")
    os.symlink(tmp_path, run / "metrics" / "elsewhere")  # a link to a folder
    with pytest.warns(UserWarning) as caught:
        copied, _ = export_runs(tmp_path / "multirun", tmp_path / "docs")
    messages = [str(w.message) for w in caught]
    print(messages)
    assert copied == [tmp_path / "docs" / "0"]
    assert any("passwd.csv is a symbolic link; not copied" in m for m in messages)
    assert any("batch_rewards.csv is a symbolic link; not copied" in m for m in messages)
    assert any("elsewhere is a symbolic link; not copied" in m for m in messages)
    out = tmp_path / "docs" / "0"
    assert not (out / "metrics" / "scalars" / "passwd.csv").exists()
    assert not (out / "batch_rewards.csv").exists() and not (out / "metrics" / "elsewhere").exists()
    assert (out / "metrics" / "scalars" / "eval" / "reward.csv").is_file()
    assert not any(p.is_symlink() for p in out.rglob("*"))
