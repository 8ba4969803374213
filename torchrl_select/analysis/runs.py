"""Reading run directories (layout: :mod:`torchrl_select.rundir`) and grouping them. A run that
cannot be used is skipped with a one-line reason naming its file (:class:`SkippedRun`)."""

import json
import math
import os
import re
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from torchrl_select import rundir

THRESHOLDS = {"Pendulum-v1": -200.0}  # return thresholds Gymnasium does not register


@dataclass
class Run:
    """One usable run: its record (``run.json``), its eval curve, its batch |reward|."""

    path: Path
    record: dict[str, Any]
    finished: dict[str, Any]
    frames: np.ndarray  # eval frames, increasing
    returns: np.ndarray
    batch_rewards: np.ndarray | None = None  # (n_batches, batch_size)
    notes: list[str] = field(default_factory=list)

    @property
    def info(self) -> dict[str, Any]:  # algorithm, env, arm, sampler, seed, total_frames, ...
        return self.record["run"]

    @property
    def seed(self) -> int | None:
        return self.info.get("seed")

    @property
    def key(self) -> tuple[str, str, str]:  # the runs of one key are seeds of one configuration
        return str(self.info["algorithm"]), str(self.info["env"]), str(self.info["arm"])


@dataclass
class Group:
    """The seeds of one ``(algorithm, env, arm)``, labelled in words: ``DDPG · top-k T=2``."""

    key: tuple[str, str, str]
    runs: list[Run]
    label: str

    @property
    def is_uniform(self) -> bool:
        return self.key[2] == "uniform"


class SkippedRun(Exception):
    """Why the run at ``path`` is not used (naming the file); the skip count groups by ``kind``."""

    def __init__(self, reason: str, kind: str = "unreadable", path: Path | None = None) -> None:
        super().__init__(reason)
        self.reason, self.kind, self.path = reason, kind, path


def count_skipped(skipped: list[SkippedRun]) -> str:
    """How many runs were skipped, and why.

    Examples:
        >>> count_skipped([SkippedRun("no finished.json", "unfinished", Path("a"))] * 2)
        '2 skipped (2 unfinished)'
    """
    kinds = ", ".join(f"{n} {k}" for k, n in Counter(s.kind for s in skipped).items())
    return f"{len(skipped)} skipped" + (f" ({kinds})" if kinds else "")


class NoAliasLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses aliases (``*name``): no alias bomb can expand."""

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            mark = self.peek_event().start_mark
            raise yaml.composer.ComposerError(None, None, "aliases are refused", mark)
        return super().compose_node(parent, index)


def load_yaml(path: Path) -> Any:
    """A YAML file (``multirun.yaml``, ``design.yaml``), aliases refused; ``{}`` when empty."""
    return yaml.load(path.read_text(), Loader=NoAliasLoader) or {}


def read_text(path: Path, name: str) -> str:
    """``path`` as UTF-8 text; :class:`SkippedRun` naming ``name`` when it cannot be read."""
    try:
        return path.read_bytes().decode()
    except UnicodeDecodeError as err:
        byte = err.object[err.start]
        raise SkippedRun(f"{name} is not UTF-8 (byte {byte:#04x} at offset {err.start})") from None
    except OSError as err:
        raise SkippedRun(f"{name} unreadable: {err.strerror or err}") from None


def read_lines(path: Path, name: str, notes: list[str]) -> list[str]:
    """The non-blank lines of ``path``; a last line cut off (no newline) is dropped, noted."""
    lines = read_text(path, name).splitlines(keepends=True)
    if lines and not lines[-1].endswith(("\n", "\r")):
        notes.append(f"last line of {name} cut off (no newline), dropped: {lines.pop()[:40]!r}")
    return [line for line in lines if line.strip()]


def _parse(run_dir: Path, name: str) -> Any:
    """The run's JSON file ``name``; :class:`SkippedRun` naming it for any failure."""
    try:
        return json.loads(read_text(run_dir / name, name))
    except RecursionError:
        raise SkippedRun(f"{name} unreadable: nested too deeply") from None
    except ValueError as err:
        raise SkippedRun(f"{name} unreadable: {str(err).splitlines()[0]}") from None


def default_threshold(env_id: str) -> float | None:
    """Gymnasium's registered ``reward_threshold`` of ``env_id``, else :data:`THRESHOLDS`'s."""
    import gymnasium  # the analysis's extra, [examples], installs it

    try:
        threshold = gymnasium.spec(env_id).reward_threshold
    except gymnasium.error.Error:  # not registered
        threshold = None
    return float(threshold) if threshold is not None else THRESHOLDS.get(env_id)


def arm_label(arm: str) -> str:
    """An arm in words.

    Examples:
        >>> arm_label("topk2"), arm_label("uniform"), arm_label("interval3,uniform_batches=2")
        ('top-k T=2', 'uniform', 'interval T=3 (uniform_batches=2)')
    """
    base, _, extra = arm.partition(",")
    if found := re.fullmatch(r"(topk|interval)(\d+)", base):
        base = f"{'top-k' if found[1] == 'topk' else 'interval'} T={found[2]}"
    return f"{base} ({extra.replace(',', ', ')})" if extra else base


def walk_runs(root: Path | str) -> tuple[list[Path], list[SkippedRun]]:
    """``(run directories at or below root, 2 before 10; directories that cannot be used)``: a
    run holds ``run.json`` or ``.hydra/``. Symbolic links are not followed."""
    found, skipped = [], []
    shown = lambda p: Path(os.fsencode(p).decode(errors="backslashreplace"))  # noqa: E731 (\xff)

    def unreadable(err: OSError) -> None:
        why = f"directory unreadable: {err.strerror or err} (runs below it are not counted)"
        skipped.append(SkippedRun(why, "unreadable directory", shown(err.filename)))

    for top, dirs, files in os.walk(root, onerror=unreadable):
        if rundir.HYDRA in dirs or rundir.RUN_RECORD in files:
            dirs[:] = [d for d in dirs if d not in (rundir.HYDRA, rundir.METRICS, "checkpoints")]
            if shown(top) == Path(top):
                found.append(Path(top))
            else:
                why = "directory name is not UTF-8"
                skipped.append(SkippedRun(why, "name not UTF-8", shown(top)))
    natural = lambda p: [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", str(p))]  # noqa: E731
    return sorted(found, key=natural), sorted(skipped, key=lambda s: natural(s.path))


def read_eval_curve(path: Path, notes: list[str] | None = None) -> tuple[np.ndarray, ...]:
    """``(frames, returns)`` of a ``step,value`` CSV; a step logged twice keeps its last value."""
    name, points, bad = rundir.EVAL_RETURN, {}, "bad eval curve"  # bad: the skip's kind
    if not path.is_file():
        raise SkippedRun(f"missing {name}", bad)
    for lineno, line in enumerate(read_lines(path, name, [] if notes is None else notes), 1):
        try:
            step_text, value_text = line.split(",")
            step, value = int(float(step_text)), float(value_text)
        except (ValueError, OverflowError):  # OverflowError: a step of inf
            raise SkippedRun(f"malformed line {lineno} of {name}: {line.strip()!r}", bad) from None
        if not math.isfinite(value):
            raise SkippedRun(f"non-finite eval return {value} at frame {step}", bad)
        points[step] = value
    if not points:
        raise SkippedRun(f"empty {name}", bad)
    frames = np.array(sorted(points))
    return frames, np.array([points[f] for f in frames])


def load_run(run_dir: Path | str) -> Run:
    """One run directory (its batch |reward| where readable); :class:`SkippedRun` if unusable."""
    run_dir, batches = Path(run_dir), rundir.BATCH_REWARDS
    if not (run_dir / rundir.FINISHED).is_file():
        raise SkippedRun(f"no {rundir.FINISHED} (unfinished or crashed)", "unfinished")
    if not isinstance(finished := _parse(run_dir, rundir.FINISHED), dict):
        raise SkippedRun(f"{rundir.FINISHED} is not an object: {finished!r:.40}")
    if not (run_dir / rundir.RUN_RECORD).is_file():  # made by code older than run.json
        raise SkippedRun(f"no {rundir.RUN_RECORD}", "no run.json")
    record = _parse(run_dir, rundir.RUN_RECORD)
    if not isinstance(record, dict) or not isinstance(record.get("run"), dict):
        raise SkippedRun(f"{rundir.RUN_RECORD} has no 'run' object")
    curve = read_eval_curve(run_dir / rundir.EVAL_RETURN, notes := [])
    run = Run(run_dir, record, finished, *curve, notes=notes)
    if not (run_dir / batches).is_file():
        return notes.append(f"no {batches}: not in the batch-reward histogram") or run
    try:  # a header, then rows of equal length: frame, one |value| each
        header, *rows = read_lines(run_dir / batches, batches, notes)
        key = rundir.batch_record_key(header.strip().split(","))
        values = np.array([row.split(",") for row in rows], dtype=float)[:, 1:]
    except SkippedRun as err:
        notes.append(f"{err}: not in the batch-reward histogram")
    except (IndexError, ValueError):
        notes.append(f"malformed {batches}: not in the batch-reward histogram")
    else:
        if key == rundir.REWARD:
            run.batch_rewards = values
        else:  # a sampler that selects on another key records that key
            notes.append(f"{batches} records |{key}|, not the reward: not in the histogram")
    return run


def load_runs(root: Path | str) -> tuple[list[Run], list[SkippedRun]]:
    """Every run directory below ``root``: ``(usable runs, skipped runs)``."""
    found, skipped = walk_runs(root)
    runs = []
    for run_dir in found:
        try:
            runs.append(load_run(run_dir))
        except SkippedRun as err:
            err.path = run_dir
            skipped.append(err)
    return runs, skipped


def group_runs(runs: list[Run]) -> list[Group]:
    """The seeds of one ``(algorithm, env, arm)`` pooled, labelled ``DDPG · top-k T=2 [· env]``."""
    by_key: dict[tuple[str, str, str], list[Run]] = {}
    for run in runs:
        by_key.setdefault(run.key, []).append(run)
    several_envs = len({env for _, env, _ in by_key}) > 1
    groups = [Group((algorithm, env, arm), members, f"{algorithm.upper()} · {arm_label(arm)}"
                    + (f" · {env}" if several_envs else ""))
              for (algorithm, env, arm), members in by_key.items()]  # fmt: skip
    return sorted(groups, key=lambda g: (g.key[1], g.key[0], not g.is_uniform, g.key[2]))
