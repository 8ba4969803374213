"""``python -m torchrl_select.analysis export SWEEP docs/runs/STUDY``: the finished runs' small
files (:data:`torchrl_select.rundir.EXPORTED`, never checkpoints) and ``multirun.yaml``;
regular files only (a symbolic link is skipped with a warning naming it)."""

import runpy
import sys
from pathlib import Path

from torchrl_select import rundir

from .runs import walk_runs


def export_runs(source: Path | str, target: Path | str) -> tuple[list[Path], list[Path]]:
    """Copies the finished runs below ``source`` new to ``target``: ``(copied, unfinished)``."""
    source, target = Path(source), Path(target)
    if not source.is_dir():
        raise FileNotFoundError(f"{source} is not a directory.")
    copied, unfinished = [], []
    for run in walk_runs(source)[0]:
        finished = run / rundir.FINISHED
        if not finished.is_file():
            unfinished.append(run)
            continue
        dest = target / run.relative_to(source)
        if (old := dest / rundir.FINISHED).is_file() and old.read_bytes() == finished.read_bytes():
            continue
        dest.mkdir(parents=True, exist_ok=True)
        for name in rundir.EXPORTED:
            rundir.copy_regular(run / name, dest / name)
        copied.append(dest)
    if (source / "multirun.yaml").exists():
        rundir.copy_regular(source / "multirun.yaml", target / "multirun.yaml")
    return copied, unfinished


if __name__ == "__main__":  # the old spelling: python -m torchrl_select.analysis.export SRC DST
    sys.argv.insert(1, "export")
    runpy.run_module("torchrl_select.analysis", run_name="__main__")
