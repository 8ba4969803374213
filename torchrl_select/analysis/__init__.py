"""Sweep analysis: read a Hydra multirun, pool seeds per configuration, plot and tabulate.

``python -m torchrl_select.analysis <multirun dir> [--out DIR] [--threshold X]``; the modules:
:mod:`.runs` (reading and grouping), :mod:`.stats` (IQM, stratified bootstrap, probability of
improvement), :mod:`.plots` (figures), :mod:`.report` (:func:`analyse`: per-group numbers, the
files written), :mod:`.tables` (markdown/CSV and ``summary.md`` text), :mod:`.cli` (the CLI).
"""

from .report import Analysis, GroupSummary, NoUsableRunsError, analyse
from .runs import Group, Run, SkippedRun, find_run_dirs, group_runs, load_run, load_runs
from .stats import (
    align_curves,
    frames_to_threshold,
    iqm,
    normalised_auc,
    probability_of_improvement,
    probability_of_improvement_ci,
    stratified_bootstrap_ci,
)

__all__ = [
    "Analysis",
    "Group",
    "GroupSummary",
    "NoUsableRunsError",
    "Run",
    "SkippedRun",
    "align_curves",
    "analyse",
    "find_run_dirs",
    "frames_to_threshold",
    "group_runs",
    "iqm",
    "load_run",
    "load_runs",
    "normalised_auc",
    "probability_of_improvement",
    "probability_of_improvement_ci",
    "stratified_bootstrap_ci",
]
