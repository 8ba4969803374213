"""Reading run directories (layout: :mod:`torchrl_select.rundir`) and grouping them. A run
without ``finished.json`` or a whole, finite eval curve is skipped with its reason."""

import csv
import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from torchrl_select import rundir

from .model import Group, Run, SkippedRun

#: Return thresholds of environments that Gymnasium registers without one.
THRESHOLDS: dict[str, float] = {"Pendulum-v1": -200.0}
DIGITS = re.compile(r"(\d+)")  # run directories sort as numbers: 2 before 10


class RunSkipped(Exception):
    """The reason a run cannot be used."""


def default_threshold(env_id: str) -> float | None:
    """Gymnasium's registered ``reward_threshold`` of ``env_id``, else :data:`THRESHOLDS`'s."""
    try:
        import gymnasium
    except ImportError:
        return THRESHOLDS.get(env_id)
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


def find_run_dirs(root: Path | str) -> list[Path]:
    """The directories at or below ``root`` holding ``run.json`` or ``.hydra/``, 2 before 10."""
    found = {p.parent for p in Path(root).rglob(rundir.HYDRA) if p.is_dir()}
    found |= {p.parent for p in Path(root).rglob(rundir.RUN_RECORD) if p.is_file()}
    return sorted(found, key=lambda p: [int(t) if t.isdigit() else t for t in DIGITS.split(str(p))])


def record_of(run_dir: Path) -> tuple[dict[str, Any], bool]:
    """``(record, from run.json)``; else built from the run's Hydra config as training would."""
    try:
        if (record := rundir.read_record(run_dir)) is not None:
            return record, True
        config = yaml.safe_load((run_dir / rundir.HYDRA_CONFIG).read_text()) or {}
        env, attempts = run_dir / rundir.ENVIRONMENT, run_dir / rundir.ATTEMPTS
        first = attempts.read_text().splitlines()[:1] if attempts.is_file() else []
        code = json.loads(first[0]).get("code") if first else None
        env = json.loads(env.read_text()) if env.is_file() else None
        return rundir.record_from_config(config, env, code), False
    except (OSError, ValueError, yaml.YAMLError) as err:
        names = f"{rundir.RUN_RECORD} or {rundir.HYDRA_CONFIG}"
        raise RunSkipped(f"no readable {names}: {err}") from None


def migrate(root: Path | str) -> list[Path]:
    """Writes :func:`record_of` as ``run.json`` where a run has none; returns the files."""
    written = []
    for run_dir in find_run_dirs(root):
        try:
            record, recorded = record_of(run_dir)
        except RunSkipped:
            continue
        if not recorded:
            written.append(rundir.write_record(run_dir, record))
    return written


def read_eval_curve(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """``(frames, returns)`` of a ``step,value`` CSV; a step logged twice keeps its last value."""
    name, points = rundir.EVAL_RETURN, {}
    if not path.is_file():
        raise RunSkipped(f"missing {name}")
    for lineno, line in enumerate(path.read_text().splitlines(), start=1):
        if not line.strip():
            continue
        try:
            step_text, value_text = line.split(",")
            step, value = int(float(step_text)), float(value_text)
        except ValueError:
            raise RunSkipped(f"malformed line {lineno} of {name}: {line!r}") from None
        if not math.isfinite(value):
            raise RunSkipped(f"non-finite eval return {value} at frame {step}")
        points[step] = value
    if not points:
        raise RunSkipped(f"empty {name}")
    frames = np.array(sorted(points))
    return frames, np.array([points[f] for f in frames])


def load_run(run_dir: Path | str) -> Run:
    """One run directory; :class:`RunSkipped` with the reason when it cannot be used."""
    run_dir, name = Path(run_dir), rundir.FINISHED
    if not (run_dir / name).is_file():
        raise RunSkipped(f"no {name} (unfinished or crashed)")
    try:
        finished = json.loads((run_dir / name).read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise RunSkipped(f"{name} unreadable: {err}") from None
    if not isinstance(finished, dict):
        raise RunSkipped(f"{name} is not an object: {finished!r}")
    record, recorded = record_of(run_dir)
    run = Run(run_dir, record, finished, *read_eval_curve(run_dir / rundir.EVAL_RETURN))
    if not recorded:
        run.notes.append(f"no {rundir.RUN_RECORD}: described from {rundir.HYDRA_CONFIG}")
    batches = run_dir / rundir.BATCH_REWARDS
    text = batches.read_text().splitlines() if batches.is_file() else []
    rows = [row for row in csv.reader(text) if row]
    try:  # a header, then rows of equal length: frame and the |reward| of one batch each
        assert len(rows) > 1
        key = rundir.batch_record_key(rows[0])
        values = np.array(rows[1:], dtype=float)[:, 1:]
    except (AssertionError, ValueError):
        problem = "malformed" if rows else "no"
        run.notes.append(f"{problem} {rundir.BATCH_REWARDS}: not in the batch-reward histogram")
        return run
    if key == rundir.REWARD:
        run.batch_rewards = values
    else:  # a sampler that selects on another key records that key
        note = f"{rundir.BATCH_REWARDS} records |{key}|, not the reward: not in the histogram"
        run.notes.append(note)
    return run


def load_runs(root: Path | str) -> tuple[list[Run], list[SkippedRun]]:
    """Every run directory below ``root``: ``(usable runs, skipped runs)``."""
    runs, skipped = [], []
    for run_dir in find_run_dirs(root):
        try:
            runs.append(load_run(run_dir))
        except RunSkipped as err:
            skipped.append(SkippedRun(run_dir, str(err)))
    return runs, skipped


def group_runs(runs: list[Run]) -> list[Group]:
    """The seeds of one ``(algorithm, env, arm)`` pooled, labelled ``DDPG · top-k T=2 [· env]``."""
    by_key: dict[tuple[str, str, str], list[Run]] = {}
    for run in runs:
        by_key.setdefault(run.key, []).append(run)
    several_envs = len({env for _, env, _ in by_key}) > 1
    groups = []
    for (algorithm, env, arm), members in by_key.items():
        label = f"{algorithm.upper()} · {arm_label(arm)}" + (f" · {env}" if several_envs else "")
        groups.append(Group((algorithm, env, arm), members, label))
    return sorted(groups, key=lambda g: (g.key[1], g.key[0], not g.is_uniform, g.key[2]))
