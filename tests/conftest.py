"""Session-wide test hooks and the fixtures several test folders share."""

from __future__ import annotations

import shutil
from collections import Counter
from pathlib import Path

import pytest
from _tiny import SMALL, compose


def pytest_xdist_auto_num_workers(config) -> int | None:
    """``-n auto`` (pyproject's addopts) runs a single file or test in this process: workers pay
    for importing torch again, and one file runs on one worker anyway (``--dist loadfile``)."""
    named = [arg.split("::")[0] for arg in config.args]
    if named and all(arg.endswith(".py") for arg in named):
        return 0
    return None  # xdist's own count: one worker per CPU


def pytest_collection_modifyitems(items) -> None:
    """Everything under ``tests/slow/`` is ``slow``, marked or not: ``-m "not slow"`` skips it.
    Files with more slow tests run first: xdist hands out whole files (``--dist loadfile``) in
    this order, and the suite ends sooner when its longest files do not start last."""
    slow = Path(__file__).parent / "slow"
    for item in items:
        if slow in item.path.parents:
            item.add_marker(pytest.mark.slow)
    weight = Counter(item.path for item in items if item.get_closest_marker("slow"))
    items.sort(key=lambda item: -weight[item.path])  # stable: a file's tests keep their order


def pytest_sessionfinish(session) -> None:
    from _slurm import REPORT

    if hasattr(session.config, "workeroutput"):  # an xdist worker: hand its lines to the controller
        session.config.workeroutput["slurm_report"] = list(REPORT)


def pytest_testnodedown(node, error) -> None:
    from _slurm import REPORT

    REPORT.extend(getattr(node, "workeroutput", {}).get("slurm_report", []))


def pytest_terminal_summary(terminalreporter) -> None:
    """The Slurm test cluster's ``sinfo`` line and its jobs' states (tests/slow/test_slurm.py)."""
    from _slurm import REPORT

    if REPORT:
        terminalreporter.section("Slurm test cluster")
        for line in REPORT:
            terminalreporter.write_line(line)


@pytest.fixture(scope="session")
def checkpointed_run(tmp_path_factory) -> Path:
    """A finished 400-frame Pendulum run (``SMALL``) with checkpoints at 200 and 400 frames;
    its ``run.json`` records ``SMALL`` as the run's overrides. Read it; copy it to change it."""
    from torchrl_select.training.train import train

    run_dir = tmp_path_factory.mktemp("checkpointed")
    train(compose(SMALL), run_dir, overrides=SMALL)
    return run_dir


@pytest.fixture
def run_copy(checkpointed_run, tmp_path) -> Path:
    """A copy of :func:`checkpointed_run` for one test to change."""
    return Path(shutil.copytree(checkpointed_run, tmp_path / "run"))
