"""Reading the runs of a Hydra sweep and grouping them by configuration.

A *run directory* is any directory holding a ``.hydra/`` folder; a sweep
(``multirun/<date>/<time>/`` with ``0/``, ``1/``, … below it) or any tree of such directories
(e.g. ``docs/runs/``) is searched recursively. Each run directory follows this contract (written
by ``torchrl_select.training``):

- ``.hydra/config.yaml``, ``.hydra/hydra.yaml`` (``hydra.runtime.choices``, e.g. ``sampler: topk``),
  ``.hydra/overrides.yaml`` (a YAML list like ``- sampler=topk``, ``- sampler.T=2``, ``- seed=1``);
- ``metrics/scalars/eval/reward.csv``: ``step,value`` lines, no header; step = collected frames;
- ``batch_rewards.csv``: header ``frame,r0,...,r{N-1}``, then one row per recorded training batch
  (the |reward| of its N items); each evaluation records one batch, or one whole cycle of an
  interval sampler's pattern (several rows with the same frame);
- ``finished.json``: written last, only when the run completed.

A run is *usable* when ``finished.json`` parses and the eval curve has at least one finite point;
anything else becomes a :class:`SkippedRun` with its reason and is never averaged in. A missing or
broken ``batch_rewards.csv`` does not skip the run (its curve is still good); it is noted instead.

Runs are grouped by their *configuration key*: the config-group choices of ``hydra.runtime.choices``
merged with the job's overrides, minus ``seed`` and the keys that only change infrastructure
(:data:`DEFAULT_IGNORED_KEYS`). Seeds of one key are pooled.
"""

from __future__ import annotations

import csv
import fnmatch
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

__all__ = [
    "DEFAULT_IGNORED_KEYS",
    "BatchRewards",
    "Group",
    "Run",
    "RunSkipped",
    "SkippedRun",
    "config_key",
    "find_run_dirs",
    "group_runs",
    "load_run",
    "load_runs",
    "parse_overrides",
    "read_batch_rewards",
    "read_eval_curve",
    "uniform_reference",
    "without_sampler",
]

EVAL_REWARD_CSV = Path("metrics", "scalars", "eval", "reward.csv")
BATCH_REWARDS_CSV = Path("batch_rewards.csv")
FINISHED_JSON = Path("finished.json")
ATTEMPTS_JSONL = Path("attempts.jsonl")  # every start and resume (training/records.py)

#: ``fnmatch`` patterns of keys that do not change what is learned: the seed (pooled) and
#: infrastructure: Hydra itself and its launchers, the device, the logger, torch threads,
#: ``torch.compile``, denormal flushing, checkpointing and resuming, and where/how the replay
#: buffer stores and prefetches rows.
DEFAULT_IGNORED_KEYS: tuple[str, ...] = (
    "seed",
    "hydra",
    "hydra.*",
    "hydra/*",
    "device",
    "*.device",
    "logger",
    "logger.*",
    "threads",
    "compile",
    "flush_denormal",
    "checkpoint_every",
    "resume",
    "replay_buffer.storage",
    "replay_buffer.scratch_dir",
    "replay_buffer.prefetch",
)


class RunSkipped(Exception):
    """Raised by :func:`load_run` with the reason a run cannot be used."""


@dataclass
class BatchRewards:
    """The |reward| of the recorded training batches (``batch_rewards.csv``)."""

    frames: np.ndarray  # (n_batches,), an evaluation's frame count, repeated per batch it records
    values: np.ndarray  # (n_batches, batch_size)


@dataclass
class Run:
    """One usable run: its configuration and its metrics."""

    path: Path
    overrides: dict[str, str]
    choices: dict[str, str]
    config: dict[str, Any]
    finished: dict[str, Any]
    frames: np.ndarray  # eval frames, strictly increasing
    returns: np.ndarray  # eval return at ``frames``
    batch_rewards: BatchRewards | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def seed(self) -> str | None:
        """The ``seed`` override, else the config's ``seed``, else ``None``."""
        seed = self.overrides.get("seed", self.config.get("seed"))
        return None if seed is None else str(seed)


@dataclass
class SkippedRun:
    """A run directory that was not used, and why."""

    path: Path
    reason: str


@dataclass
class Group:
    """Runs sharing one configuration key (seeds pooled)."""

    key: tuple[tuple[str, str], ...]
    runs: list[Run]
    label: str = ""

    @property
    def sampler(self) -> str | None:
        """The ``sampler`` config-group choice (e.g. ``uniform``, ``topk``), if any."""
        return dict(self.key).get("sampler")

    @property
    def is_uniform(self) -> bool:
        """Whether this group samples uniformly (sampler choice ``uniform``)."""
        return self.sampler == "uniform"


def _natural_key(path: Path) -> list[Any]:
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", str(path))]


def find_run_dirs(root: Path | str) -> list[Path]:
    """All run directories (those holding ``.hydra/``) at or below ``root``, in natural order.

    Args:
        root: a sweep directory, a single run, or any tree of runs.

    Returns:
        The run directories (``0, 1, …, 10`` sort as numbers).

    Examples:
        >>> import tempfile
        >>> with tempfile.TemporaryDirectory() as tmp:
        ...     root = Path(tmp)
        ...     for name in ("10", "2", "a/0"):
        ...         (root / name / ".hydra").mkdir(parents=True)
        ...     [str(p.relative_to(root)) for p in find_run_dirs(root)]
        ['2', '10', 'a/0']
    """
    root = Path(root)
    return sorted({p.parent for p in root.rglob(".hydra") if p.is_dir()}, key=_natural_key)


def parse_overrides(lines: list[str]) -> dict[str, str]:
    """Hydra override strings to a ``{key: value}`` dict.

    ``+``/``++`` prefixes are dropped; a deletion ``~key`` maps to ``"<deleted>"``.

    Args:
        lines: the entries of ``.hydra/overrides.yaml``.

    Returns:
        The overrides, in order.

    Examples:
        >>> parse_overrides(["sampler=topk", "sampler.T=2", "+extra=a=b", "~foo", "seed=1"])
        {'sampler': 'topk', 'sampler.T': '2', 'extra': 'a=b', 'foo': '<deleted>', 'seed': '1'}
    """
    out: dict[str, str] = {}
    for line in lines:
        text = str(line).strip()
        if text.startswith("~"):
            out[text[1:].split("=", 1)[0]] = "<deleted>"
            continue
        key, sep, value = text.partition("=")
        if not sep:
            raise ValueError(f"override {text!r} is not of the form key=value.")
        out[key.lstrip("+")] = value
    return out


def config_key(
    choices: dict[str, str],
    overrides: dict[str, str],
    ignored: tuple[str, ...] = DEFAULT_IGNORED_KEYS,
) -> tuple[tuple[str, str], ...]:
    """The configuration key of a run: group choices merged with overrides, minus ignored keys.

    Choices make a defaulted ``sampler`` and an explicit ``sampler=uniform`` the same key; a
    ``null`` choice (an unselected optional group, e.g. ``experiment: null``) is left out.

    Args:
        choices: ``hydra.runtime.choices``.
        overrides: the job's parsed overrides.
        ignored: ``fnmatch`` patterns of keys to leave out. Defaults to
            :data:`DEFAULT_IGNORED_KEYS`.

    Returns:
        A sorted tuple of ``(key, value)`` pairs.

    Examples:
        >>> config_key({"sampler": "topk", "hydra/launcher": "joblib", "experiment": None},
        ...            {"sampler": "topk", "sampler.T": "3", "seed": "4", "device": "cpu"})
        (('sampler', 'topk'), ('sampler.T', '3'))
    """
    merged = {str(k): str(v) for k, v in choices.items() if v is not None}  # null: unselected
    merged.update(overrides)
    return tuple(
        sorted(
            (k, v)
            for k, v in merged.items()
            if not any(fnmatch.fnmatchcase(k, pattern) for pattern in ignored)
        )
    )


def _read_yaml(path: Path) -> Any:
    if not path.is_file():
        raise RunSkipped(f"missing {path.parent.name}/{path.name}")
    try:
        return yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise RunSkipped(f"unreadable {path.parent.name}/{path.name}: {err}") from None


def _read_finished(run_dir: Path) -> dict[str, Any]:
    path = run_dir / FINISHED_JSON
    if not path.is_file():
        raise RunSkipped("no finished.json (unfinished or crashed)")
    try:
        finished = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise RunSkipped(f"finished.json unreadable: {err}") from None
    if not isinstance(finished, dict):
        raise RunSkipped(f"finished.json is not an object: {finished!r}")
    return finished


def read_eval_curve(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Read a TorchRL ``CSVLogger`` scalar file (``step,value`` lines, no header).

    The logger appends, so a resumed run may log a step twice: the last value of a step wins.

    Args:
        path: the csv file.

    Returns:
        ``(frames, values)``, sorted by frame.

    Raises:
        RunSkipped: if the file is missing, empty, malformed or holds a non-finite value.
    """
    if not path.is_file():
        raise RunSkipped(f"missing {EVAL_REWARD_CSV}")
    points: dict[int, float] = {}
    for lineno, line in enumerate(path.read_text().splitlines(), start=1):
        if not line.strip():
            continue
        try:
            step_text, value_text = line.split(",")
            step, value = int(float(step_text)), float(value_text)
        except ValueError:
            raise RunSkipped(f"malformed line {lineno} of {EVAL_REWARD_CSV}: {line!r}") from None
        if not math.isfinite(value):
            raise RunSkipped(f"non-finite eval return {value} at frame {step}")
        points[step] = value
    if not points:
        raise RunSkipped(f"empty {EVAL_REWARD_CSV}")
    frames = np.array(sorted(points))
    return frames, np.array([points[f] for f in frames])


def read_batch_rewards(path: Path) -> BatchRewards:
    """Read ``batch_rewards.csv`` (header ``frame,r0,...``; one row per recorded batch).

    Args:
        path: the csv file.

    Returns:
        The frames and the ``(n_batches, batch_size)`` |reward| values.

    Raises:
        ValueError: if the file is missing, empty or malformed.
    """
    if not path.is_file():
        raise ValueError(f"no {BATCH_REWARDS_CSV}")
    with path.open(newline="") as fh:
        rows = [row for row in csv.reader(fh) if row]
    if len(rows) < 2 or rows[0][0].strip() != "frame":
        raise ValueError(f"{BATCH_REWARDS_CSV} has no header and data rows")
    width = len(rows[0])
    if any(len(row) != width for row in rows[1:]):
        raise ValueError(f"{BATCH_REWARDS_CSV} has rows of unequal length")
    try:
        data = np.array(rows[1:], dtype=float)
    except ValueError as err:
        raise ValueError(f"{BATCH_REWARDS_CSV} is malformed: {err}") from None
    return BatchRewards(frames=data[:, 0].astype(int), values=data[:, 1:])


def load_run(run_dir: Path | str) -> Run:
    """Load one run directory.

    Args:
        run_dir: a directory following the run-directory contract (module docstring).

    Returns:
        The run.

    Raises:
        RunSkipped: with the reason, if the run is not usable.
    """
    run_dir = Path(run_dir)
    finished = _read_finished(run_dir)
    overrides_list = _read_yaml(run_dir / ".hydra" / "overrides.yaml") or []
    hydra_cfg = _read_yaml(run_dir / ".hydra" / "hydra.yaml") or {}
    config = _read_yaml(run_dir / ".hydra" / "config.yaml") or {}
    try:
        overrides = parse_overrides(list(overrides_list))
        choices = dict(hydra_cfg["hydra"]["runtime"]["choices"] or {})
    except (KeyError, TypeError, ValueError) as err:
        raise RunSkipped(f"unexpected .hydra contents: {err!r}") from None
    frames, returns = read_eval_curve(run_dir / EVAL_REWARD_CSV)
    run = Run(run_dir, overrides, choices, config, finished, frames, returns)
    try:
        run.batch_rewards = read_batch_rewards(run_dir / BATCH_REWARDS_CSV)
    except ValueError as err:
        run.notes.append(f"{err}: not in the batch-reward histogram")
    return run


def load_runs(root: Path | str) -> tuple[list[Run], list[SkippedRun]]:
    """Load every run directory below ``root``.

    Args:
        root: a sweep directory or any tree of run directories.

    Returns:
        ``(runs, skipped)``.
    """
    runs, skipped = [], []
    for run_dir in find_run_dirs(root):
        try:
            runs.append(load_run(run_dir))
        except RunSkipped as err:
            skipped.append(SkippedRun(run_dir, str(err)))
    return runs, skipped


def group_runs(runs: list[Run], ignored: tuple[str, ...] = DEFAULT_IGNORED_KEYS) -> list[Group]:
    """Pool runs of equal configuration key; label each group by the keys that differ.

    Groups come uniform first, then in order of their labels. A label lists the keys whose value
    differs between groups, leaving out those a group does not set (``sampler.T`` for uniform).

    Args:
        runs: usable runs.
        ignored: ``fnmatch`` patterns of keys left out of the key. Defaults to
            :data:`DEFAULT_IGNORED_KEYS`.

    Returns:
        The groups.
    """
    by_key: dict[tuple[tuple[str, str], ...], list[Run]] = {}
    for run in runs:
        by_key.setdefault(config_key(run.choices, run.overrides, ignored), []).append(run)
    groups = [Group(key, members) for key, members in by_key.items()]
    all_keys = sorted({k for g in groups for k, _ in g.key})
    varying = [k for k in all_keys if len({dict(g.key).get(k) for g in groups}) > 1]
    for group in groups:
        values = dict(group.key)
        shown = [f"{k}={values[k]}" for k in varying if k in values]
        if not shown and "sampler" in values:  # one group: still say how it samples
            shown = [f"sampler={values['sampler']}"]
        group.label = ", ".join(shown) or "all runs"
    groups.sort(key=lambda g: (not g.is_uniform, g.label))
    return groups


def without_sampler(key: tuple[tuple[str, str], ...]) -> tuple[tuple[str, str], ...]:
    """A group key minus its sampler keys: what two arms of one comparison share."""
    return tuple((k, v) for k, v in key if k != "sampler" and not k.startswith("sampler."))


def uniform_reference(group: Group, groups: list[Group]) -> Group | None:
    """The uniform group that differs from ``group`` only in its sampler keys, if exactly one.

    With a sweep over algorithms too, a top-k DDPG group is compared with uniform DDPG, not
    uniform SAC.

    Args:
        group: the candidate.
        groups: all groups.

    Returns:
        The reference group, or ``None`` if there is none (or several).
    """
    rest = without_sampler(group.key)
    matches = [g for g in groups if g.is_uniform and without_sampler(g.key) == rest]
    return matches[0] if len(matches) == 1 else None
