"""Session-wide test hooks."""

from __future__ import annotations


def pytest_terminal_summary(terminalreporter) -> None:
    """The Slurm test cluster's ``sinfo`` line and its jobs' states (tests/test_slurm.py)."""
    from _slurm import REPORT

    if REPORT:
        terminalreporter.section("Slurm test cluster")
        for line in REPORT:
            terminalreporter.write_line(line)
