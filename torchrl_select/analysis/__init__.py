"""The analysis of runs: :mod:`.model` (the data), :mod:`.runs` (reading and grouping run
directories), :mod:`.stats` (statistics on scipy), :mod:`.sweep` (computing), :mod:`.report`
and :mod:`.plots` (a sweep's files), :mod:`.results` (``docs/RESULTS.md`` and the report's
claims), :mod:`.confirm` (the pre-registered study), :mod:`.export` (publishing
runs) and :mod:`.cli` (``python -m torchrl_select.analysis``).
"""

from .model import Analysis, Comparison, Group, GroupSummary, Run, Settings, SkippedRun
from .report import write_sweep
from .runs import find_run_dirs, group_runs, load_run, load_runs, migrate
from .stats import (
    bootstrap_ci,
    iqm,
    probability_of_improvement,
    probability_of_improvement_ci,
    probability_of_improvement_test,
)
from .sweep import NoUsableRunsError, analyse, compare

__all__ = [
    "Analysis", "Comparison", "Group", "GroupSummary", "NoUsableRunsError", "Run", "Settings",
    "SkippedRun", "analyse", "bootstrap_ci", "compare", "find_run_dirs", "group_runs", "iqm",
    "load_run", "load_runs", "migrate", "probability_of_improvement",
    "probability_of_improvement_ci", "probability_of_improvement_test", "write_sweep",
]  # fmt: skip
