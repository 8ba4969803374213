"""``python -m torchrl_select.analysis {sweep,export,results,migrate}``; the old spellings
(``... DIR``, ``python -m torchrl_select.analysis.export`` and ``.results``) still work."""

import argparse
import os
import sys
from collections.abc import Sequence

from .export import export_runs
from .report import write_sweep
from .results import write_results
from .runs import migrate
from .sweep import NoUsableRunsError, analyse

COMMANDS = ("sweep", "export", "results", "migrate")
CONSOLE_SCRIPT = "torchrl-select-analysis"  # pyproject.toml's [project.scripts]


def _program_name() -> str:
    """How the user called us: the console script, or ``python -m`` (argv[0] is then a path)."""
    script = os.path.basename(sys.argv[0])
    return script if script == CONSOLE_SCRIPT else "python -m torchrl_select.analysis"


def build_parser() -> argparse.ArgumentParser:
    """The parser of every subcommand (``sweep DIR`` is also ``DIR``: see :func:`main`)."""
    parser = argparse.ArgumentParser(prog=_program_name())
    commands = parser.add_subparsers(dest="command", required=True)
    sweep = commands.add_parser("sweep", help="analyse a Hydra sweep, or any tree of runs")
    sweep.add_argument("runs_dir", help="a Hydra multirun directory, or any directory of runs")
    sweep.add_argument("--out", help="output directory (default: RUNS_DIR/analysis)")
    sweep.add_argument("--threshold", type=float, help="return to reach (default: the env's)")
    sweep.add_argument("--curve-reps", type=int, default=2_000, help="replicates of the bands")
    sweep.add_argument("--confidence", type=float, default=0.95, help="interval size (0.95)")
    export = commands.add_parser("export", help="copy the small files of finished runs")
    export.add_argument("source", help="a Hydra sweep directory")
    export.add_argument("target", help="where the small files go (e.g. docs/runs/<study>)")
    results = commands.add_parser("results", help="docs/runs/<study>/ -> docs/RESULTS.md")
    results.add_argument("--runs", default="docs/runs", help="one directory per study")
    results.add_argument("--out", default="docs", help="where RESULTS.md and results/ go")
    for command in (sweep, results):
        command.add_argument("--reps", type=int, default=10_000, help="bootstrap replicates")
        command.add_argument("--seed", type=int, default=0, help="bootstrap seed (0)")
    migrate_ = commands.add_parser("migrate", help="write run.json where a run has none")
    migrate_.add_argument("runs_dir", help="a directory of runs, e.g. docs")
    return parser


def _run(args: argparse.Namespace) -> list[str]:
    if args.command == "sweep":
        keys = ("threshold", "reps", "curve_reps", "confidence", "seed")
        analysis = analyse(args.runs_dir, **{k: getattr(args, k) for k in keys})
        summary = write_sweep(analysis, args.out or analysis.root / "analysis")["summary.md"]
        n_runs, skipped = sum(s.n_seeds for s in analysis.summaries), analysis.skipped
        done = f"{n_runs} runs in {len(analysis.summaries)} group(s), {len(skipped)} skipped"
        return [f"{done}; wrote {summary}", *(f"  skipped {s.path}: {s.reason}" for s in skipped)]
    if args.command == "export":
        copied, unfinished = export_runs(args.source, args.target)
        left_out = (f"  not finished, left out: {run}" for run in unfinished)
        return [f"copied {len(copied)} finished run(s) to {args.target}", *left_out]
    if args.command == "results":
        return [f"wrote {write_results(args.runs, args.out, reps=args.reps, seed=args.seed)}"]
    written = migrate(args.runs_dir)
    return [f"wrote {len(written)} run.json file(s)", *(f"  {path}" for path in written)]


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the command line; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and not argv[0].startswith("-") and argv[0] not in COMMANDS:
        argv.insert(0, "sweep")  # the old spelling: python -m torchrl_select.analysis DIR
    try:
        print("\n".join(_run(build_parser().parse_args(argv))))
    except (FileNotFoundError, NoUsableRunsError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    return 0
