"""Copy the finished runs of a sweep, small files only, to where results are kept.

    python -m torchrl_select.analysis.export multirun/seed_study/main docs/runs/seed_study

Every finished run (one with ``finished.json``) is copied with the sweep's layout: its
``.hydra/``, ``metrics/``, ``batch_rewards.csv``, ``finished.json``, ``attempts.jsonl`` and
``learning_curve.png``,
never ``checkpoints/`` (they hold the replay buffer). The sweep's ``multirun.yaml`` comes along.
Only regular files are copied: a symbolic link is skipped with a warning naming it.
Each copied run also gets ``environment.json``: the library versions, Python and CPU of the
machine running the export, so run the export where the sweep ran. Unfinished runs are listed
and left out; a run already copied is copied again only when its ``finished.json`` changed
(e.g. an extended run).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import sys
import warnings
from collections.abc import Sequence
from importlib import metadata
from pathlib import Path

from .runs import ATTEMPTS_JSONL, BATCH_REWARDS_CSV, FINISHED_JSON, find_run_dirs

__all__ = ["SMALL_FILES", "environment", "export_runs", "main"]

#: What a run directory contributes to the analysis (everything else stays behind).
SMALL_FILES = (
    ".hydra",
    "metrics",
    str(BATCH_REWARDS_CSV),
    str(FINISHED_JSON),
    str(ATTEMPTS_JSONL),
    "learning_curve.png",
)
PACKAGES = ("torch", "torchrl", "tensordict", "gymnasium", "mujoco", "hydra-core", "numpy")
ENVIRONMENT = "environment.json"


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def environment() -> dict[str, object]:
    """The versions and machine facts written to ``environment.json``.

    Examples:
        >>> env = environment()
        >>> sorted(env)
        ['cpu', 'cpu_count', 'packages', 'platform', 'python']
    """
    packages = {}
    for name in PACKAGES:
        try:
            packages[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            packages[name] = None
    return {
        "packages": packages,
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpu": _cpu_model(),
        "cpu_count": os.cpu_count(),
    }


def export_runs(source: Path | str, target: Path | str) -> tuple[list[Path], list[Path]]:
    """Copy the small files of every finished run below ``source`` to ``target``.

    Args:
        source: a Hydra sweep directory (or any tree of run directories).
        target: where the runs go, with their paths relative to ``source``.

    Returns:
        ``(copied, unfinished)``: the run directories copied now (under ``target``) and the
        unfinished ones left out (under ``source``).
    """
    source, target = Path(source), Path(target)
    if not source.is_dir():
        raise FileNotFoundError(f"{source} is not a directory.")
    copied, unfinished = [], []
    env = environment()
    for run in find_run_dirs(source):
        finished = run / FINISHED_JSON
        if not finished.is_file():
            unfinished.append(run)
            continue
        dest = target / run.relative_to(source)
        if (dest / FINISHED_JSON).is_file() and (
            dest / FINISHED_JSON
        ).read_bytes() == finished.read_bytes():
            continue
        dest.mkdir(parents=True, exist_ok=True)
        for name in SMALL_FILES:
            _copy_regular(run / name, dest / name)
        (dest / ENVIRONMENT).write_text(json.dumps(env, indent=1) + "\n")
        copied.append(dest)
    if (source / "multirun.yaml").exists():
        target.mkdir(parents=True, exist_ok=True)
        _copy_regular(source / "multirun.yaml", target / "multirun.yaml")
    return copied, unfinished


def _copy_regular(path: Path, dest: Path) -> None:
    """Copies ``path`` (a file, or a folder recursively) to ``dest``: regular files only.

    ``shutil.copytree`` and ``copy2`` copy what a symbolic link points to, so a link in a run
    (to ``/etc/passwd``, say) would land as a real file where results are published. Here a
    link, or anything that is neither a file nor a folder, is skipped with a warning naming it.
    """
    if path.is_symlink() or (path.exists() and not (path.is_dir() or path.is_file())):
        kind = "a symbolic link" if path.is_symlink() else "not a regular file"
        warnings.warn(f"export: {path} is {kind}; not copied.", stacklevel=2)
        return
    if path.is_file():
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(path, dest, follow_symlinks=False)
    elif path.is_dir():
        dest.mkdir(parents=True, exist_ok=True)
        for child in sorted(path.iterdir()):
            _copy_regular(child, dest / child.name)


def main(argv: Sequence[str] | None = None) -> int:
    """The command line; returns the exit status."""
    parser = argparse.ArgumentParser(
        prog="python -m torchrl_select.analysis.export", description=__doc__.splitlines()[0]
    )
    parser.add_argument("source", help="a Hydra sweep directory")
    parser.add_argument("target", help="where the small files go (e.g. docs/runs/<study>)")
    args = parser.parse_args(argv)
    try:
        copied, unfinished = export_runs(args.source, args.target)
    except FileNotFoundError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    print(f"copied {len(copied)} finished run(s) to {args.target}")
    for run in unfinished:
        print(f"  not finished, left out: {run}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
