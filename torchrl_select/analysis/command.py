"""What every command line of the analysis shares. It imports no command, so a command module
runs by itself (``python -m torchrl_select.analysis.export``) with no circle through :mod:`.cli`."""

import argparse
import sys
from collections.abc import Callable, Sequence

from .sweep import NoUsableRunsError

Command = Callable[[argparse.Namespace], list[str]]  # the lines to print


def run(parser: argparse.ArgumentParser, command: Command, argv: Sequence[str]) -> int:
    """Prints what ``command`` returns for ``argv``; 1 with one line on a clear error."""
    try:
        print("\n".join(command(parser.parse_args(argv))))
    except (FileNotFoundError, NoUsableRunsError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    return 0


def main_of(prog: str, add_arguments: Callable, command: Command) -> int:
    """The exit status of one command run as its own module, called ``prog``."""
    add_arguments(parser := argparse.ArgumentParser(prog=prog))
    return run(parser, command, sys.argv[1:])
