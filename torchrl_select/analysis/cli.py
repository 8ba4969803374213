"""``python -m torchrl_select.analysis {sweep,export,results}`` (``... DIR`` is ``sweep DIR``).
The old ``python -m torchrl_select.analysis.export`` and ``.results`` hand over to it."""

import argparse
import os
import sys
from collections.abc import Sequence

from .export import export_runs
from .report import write_sweep
from .results import write_results
from .runs import count_skipped
from .sweep import NoUsableRunsError, analyse

CONSOLE_SCRIPT = "torchrl-select-analysis"  # pyproject.toml's [project.scripts]


def _run(args: argparse.Namespace) -> list[str]:
    """The lines that ``args.command`` prints."""
    if args.command == "export":
        copied, unfinished = export_runs(args.source, args.target)
        left_out = (f"  not finished, left out: {run}" for run in unfinished)
        return [f"copied {len(copied)} finished run(s) to {args.target}", *left_out]
    if args.command == "results":
        return [f"wrote {write_results(args.runs, args.out, reps=args.reps, seed=args.seed)}"]
    keys = ("threshold", "reps", "curve_reps", "confidence", "seed")
    analysis = analyse(args.runs_dir, **{k: getattr(args, k) for k in keys})
    summary = write_sweep(analysis, args.out or analysis.root / "analysis")["summary.md"]
    n_runs, skipped = sum(s.n_seeds for s in analysis.summaries), analysis.skipped
    done = f"{n_runs} runs in {len(analysis.summaries)} group(s), {count_skipped(skipped)}"
    return [f"{done}; wrote {summary}", *(f"  skipped {s.path}: {s.reason}" for s in skipped)]


REPS = "--reps", dict(type=int, default=10_000, help="bootstrap replicates")
SEED = "--seed", dict(type=int, default=0, help="bootstrap seed (0)")
#: Each command: ``(help, its arguments)``; :func:`_run` runs it.
COMMANDS = {
    "sweep": ("analyse a Hydra sweep, or any tree of runs", [
        ("runs_dir", dict(help="a Hydra multirun directory, or any directory of runs")),
        ("--out", dict(help="output directory (default: RUNS_DIR/analysis)")),
        ("--threshold", dict(type=float, help="return to reach (default: the env's)")),
        ("--curve-reps", dict(type=int, default=2_000, help="replicates of the bands")),
        ("--confidence", dict(type=float, default=0.95, help="interval size (0.95)")), REPS, SEED,
    ]),
    "export": ("copy the small files of finished runs", [
        ("source", dict(help="a Hydra sweep directory")),
        ("target", dict(help="where the small files go (e.g. docs/runs/<study>)")),
    ]),
    "results": ("docs/runs/<study>/ -> docs/RESULTS.md", [
        ("--runs", dict(default="docs/runs", help="one directory per study")),
        ("--out", dict(default="docs", help="where RESULTS.md and results/ go")), REPS, SEED,
    ]),
}  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    """The parser of every subcommand, named as the user called us (console script or ``-m``)."""
    script = os.path.basename(sys.argv[0])
    prog = script if script == CONSOLE_SCRIPT else "python -m torchrl_select.analysis"
    commands = (parser := argparse.ArgumentParser(prog=prog)).add_subparsers(
        dest="command", required=True)  # fmt: skip
    for name, (text, arguments) in COMMANDS.items():
        sub = commands.add_parser(name, help=text)
        for flag, options in arguments:
            sub.add_argument(flag, **options)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the command line; returns the exit status, 1 with one line on a clear error."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and not argv[0].startswith("-") and argv[0] not in COMMANDS:
        argv.insert(0, "sweep")  # the old spelling: python -m torchrl_select.analysis DIR
    args = build_parser().parse_args(argv)
    try:
        print("\n".join(_run(args)))
    except (FileNotFoundError, NoUsableRunsError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    return 0
