"""Analysis of runs: :mod:`.model` (data), :mod:`.runs` (reading), :mod:`.stats`, :mod:`.sweep`
(computing), :mod:`.report` (a sweep's files), :mod:`.results` (RESULTS.md), :mod:`.confirm`
(a pre-registered study) and :mod:`.stopping` (what its stop at an interim look can tell)."""

from .model import Analysis, Comparison, Group, GroupSummary, Run, Settings
from .report import write_sweep
from .runs import group_runs, load_runs, migrate
from .sweep import NoUsableRunsError, analyse, compare

__all__ = ["Analysis", "Comparison", "Group", "GroupSummary", "NoUsableRunsError", "Run",
           "Settings", "analyse", "compare", "group_runs", "load_runs", "migrate",
           "write_sweep"]  # fmt: skip
