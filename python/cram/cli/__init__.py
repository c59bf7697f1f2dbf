"""The ``cram`` command: reproduce the paper's study, run experiments from config files, print
preset configs and facts about the arm, run and plot parameter sweeps.

    cram reproduce --trials 100 --out cram-results
    cram run cram-results/config.toml      # the same run again, from the file it wrote
    cram config C > my-experiment.toml     # a preset to start a config file from
    cram info
    cram sweep eps-layers.toml --executor dask   # a parameter sweep, resumable
    cram plot-sweep eps-layers-results --x controller.epsilon --by controller.networks.*.layers

One module per group of commands (`runs`, `info`, `sweep`), each with ``add_parsers`` and
``COMMANDS``; what they share (exit codes, argument types, error lines, writing a run's
files) is in `cram.cli._common`.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from . import info, runs, sweep
from ._common import EXIT_INTERRUPTED, EXIT_USAGE, KEEP, CliError, exit_code_of

#: Command name → the function running it (it returns the exit code).
COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {
    **runs.COMMANDS,
    **info.COMMANDS,
    **sweep.COMMANDS,
}


def build_parser() -> argparse.ArgumentParser:
    """The parser of the ``cram`` command and its subcommands."""
    from .. import __version__

    parser = argparse.ArgumentParser(
        prog="cram",
        description="Neuroadaptive control of elastic-joint robots with the CMAC-RBF Associative Memory "
        "(CRAM): reproduce the paper's learning experiments, run your own from TOML config files.",
        epilog="Run `cram COMMAND --help` for the options of a command. Ctrl-C stops a run after the "
        "trial in progress of each experiment; what has finished is still written (exit code 130).",
    )
    parser.add_argument("--version", action="version", version=f"cram {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for group in (runs, info, sweep):
        group.add_parsers(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """The ``cram`` command; returns the exit code."""
    from .._files import repair_streams

    repair_streams()  # a closed stderr or an ASCII-only terminal never stops a command
    parser = build_parser()
    try:
        args = parser.parse_args(None if argv is None else list(argv))
    except SystemExit as e:  # --help, --version and usage errors
        return e.code if isinstance(e.code, int) else (0 if e.code is None else EXIT_USAGE)
    if args.command is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    try:
        return COMMANDS[args.command](args)
    except (Exception, KeyboardInterrupt) as e:
        return exit_code_of(e)


__all__ = ["main", "build_parser", "COMMANDS", "CliError", "EXIT_INTERRUPTED", "EXIT_USAGE", "KEEP"]
