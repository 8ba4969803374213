"""Analysis of runs: :mod:`.runs` (reading), :mod:`.stats`, :mod:`.sweep` (computing),
:mod:`.report` (a sweep's files), :mod:`.results` (RESULTS.md), :mod:`.confirm` and
:mod:`.stratified` (pre-registered studies), :mod:`.cli` (the command line)."""

from .report import write_sweep
from .runs import Group, Run, group_runs, load_runs
from .sweep import Analysis, Comparison, GroupSummary, NoUsableRunsError, Settings, analyse, compare

__all__ = ["Analysis", "Comparison", "Group", "GroupSummary", "NoUsableRunsError", "Run",
           "Settings", "analyse", "compare", "group_runs", "load_runs", "write_sweep"]  # fmt: skip
