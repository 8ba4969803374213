"""``python -m torchrl_select.analysis {sweep,export,results,migrate}``; the old spellings
(``... DIR``, ``python -m torchrl_select.analysis.export`` and ``.results``) still work. Command
modules import :mod:`.command`, never this one: imports run one way."""

import argparse
import os
import sys
from collections.abc import Sequence

from . import export, results
from .command import run
from .model import count_skipped
from .report import write_sweep
from .runs import migrate
from .sweep import analyse

CONSOLE_SCRIPT = "torchrl-select-analysis"  # pyproject.toml's [project.scripts]


def _sweep_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("runs_dir", help="a Hydra multirun directory, or any directory of runs")
    parser.add_argument("--out", help="output directory (default: RUNS_DIR/analysis)")
    parser.add_argument("--threshold", type=float, help="return to reach (default: the env's)")
    parser.add_argument("--curve-reps", type=int, default=2_000, help="replicates of the bands")
    parser.add_argument("--confidence", type=float, default=0.95, help="interval size (0.95)")
    parser.add_argument("--reps", type=int, default=10_000, help="bootstrap replicates")
    parser.add_argument("--seed", type=int, default=0, help="bootstrap seed (0)")


def _sweep(args: argparse.Namespace) -> list[str]:
    keys = ("threshold", "reps", "curve_reps", "confidence", "seed")
    analysis = analyse(args.runs_dir, **{k: getattr(args, k) for k in keys})
    summary = write_sweep(analysis, args.out or analysis.root / "analysis")["summary.md"]
    n_runs, skipped = sum(s.n_seeds for s in analysis.summaries), analysis.skipped
    done = f"{n_runs} runs in {len(analysis.summaries)} group(s), {count_skipped(skipped)}"
    return [f"{done}; wrote {summary}", *(f"  skipped {s.path}: {s.reason}" for s in skipped)]


def _migrate(args: argparse.Namespace) -> list[str]:
    written = migrate(args.runs_dir)
    return [f"wrote {len(written)} run.json file(s)", *(f"  {path}" for path in written)]


#: Each command: ``(help, add its arguments, run it)``.
COMMANDS = {
    "sweep": ("analyse a Hydra sweep, or any tree of runs", _sweep_arguments, _sweep),
    "export": (export.HELP, export.add_arguments, export.command),
    "results": (results.HELP, results.add_arguments, results.command),
    "migrate": (
        "write run.json where a run has none",
        lambda p: p.add_argument("runs_dir", help="a directory of runs, e.g. docs"),
        _migrate,
    ),  # fmt: skip
}


def _program_name() -> str:
    """How the user called us: the console script, or ``python -m`` (argv[0] is then a path)."""
    script = os.path.basename(sys.argv[0])
    return script if script == CONSOLE_SCRIPT else "python -m torchrl_select.analysis"


def build_parser() -> argparse.ArgumentParser:
    """The parser of every subcommand (``sweep DIR`` is also ``DIR``: see :func:`main`)."""
    parser = argparse.ArgumentParser(prog=_program_name())
    commands = parser.add_subparsers(dest="command", required=True)
    for name, (text, add_arguments, _) in COMMANDS.items():
        add_arguments(commands.add_parser(name, help=text))
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the command line; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and not argv[0].startswith("-") and argv[0] not in COMMANDS:
        argv.insert(0, "sweep")  # the old spelling: python -m torchrl_select.analysis DIR
    return run(build_parser(), lambda args: COMMANDS[args.command][2](args), argv)
