"""The command line: ``python -m torchrl_select.analysis <runs dir> [--out DIR] ...``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from .report import DEFAULT_THRESHOLDS, NoUsableRunsError, analyse
from .runs import DEFAULT_IGNORED_KEYS


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface.

    Returns:
        The parser.

    Examples:
        >>> args = build_parser().parse_args(["multirun/2026-12-14/03-00", "--threshold", "-300"])
        >>> args.threshold, args.out, args.reps
        (-300.0, None, 10000)
    """
    parser = argparse.ArgumentParser(
        prog="python -m torchrl_select.analysis",
        description=(
            "Read every run of a Hydra sweep (or any tree of run directories), pool seeds of equal "
            "configuration, and write IQM learning curves with stratified-bootstrap bands, a "
            "table (final return, AUC, frames to a threshold, probability of improvement over "
            "uniform), the batch-|reward| histogram and summary.md. Runs without finished.json "
            "or with missing/empty metrics are listed as skipped."
        ),
        epilog=(
            "examples:\n"
            "  python -m torchrl_select.analysis multirun/2026-12-14/03-00-00\n"
            "  python -m torchrl_select.analysis docs/runs --out docs/figures --threshold 3000"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("runs_dir", help="a Hydra multirun directory, or any directory of runs")
    parser.add_argument("--out", default=None, help="output directory (default: RUNS_DIR/analysis)")
    parser.add_argument(
        "--threshold",
        type=float,
        default=None,
        help=(
            "return level for 'frames to threshold' (default: by environment, "
            f"{DEFAULT_THRESHOLDS}; none for other environments)"
        ),
    )
    parser.add_argument(
        "--reps", type=int, default=10_000, help="bootstrap replicates for the table (10000)"
    )
    parser.add_argument(
        "--curve-reps", type=int, default=2_000, help="bootstrap replicates for the bands (2000)"
    )
    parser.add_argument(
        "--confidence", type=float, default=0.95, help="confidence-interval size (0.95)"
    )
    parser.add_argument("--seed", type=int, default=0, help="bootstrap random seed (0)")
    parser.add_argument(
        "--ignore-key",
        action="append",
        default=[],
        metavar="PATTERN",
        help=(
            "an fnmatch pattern of override keys that do not define a group, added to the "
            f"defaults {list(DEFAULT_IGNORED_KEYS)}; repeatable"
        ),
    )
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI.

    Args:
        argv: arguments without the program name. Defaults to ``None`` (``sys.argv[1:]``).

    Returns:
        The exit status: 0 on success, 1 when there is nothing usable to analyse.
    """
    args = build_parser().parse_args(argv)
    try:
        analysis = analyse(
            args.runs_dir,
            args.out,
            threshold=args.threshold,
            reps=args.reps,
            curve_reps=args.curve_reps,
            confidence=args.confidence,
            seed=args.seed,
            ignored=DEFAULT_IGNORED_KEYS + tuple(args.ignore_key),
        )
    except (FileNotFoundError, NoUsableRunsError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    n_runs = sum(s.n_seeds for s in analysis.summaries)
    print(
        f"{n_runs} runs in {len(analysis.summaries)} group(s), {len(analysis.skipped)} skipped; "
        f"wrote {analysis.files['summary']}"
    )
    for skipped in analysis.skipped:
        print(f"  skipped {skipped.path}: {skipped.reason}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
