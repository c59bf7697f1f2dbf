"""``cram reproduce`` (the paper's study) and ``cram run`` (the experiments of a config file)."""

from __future__ import annotations

import argparse
import sys
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .. import _cram
from ..experiment import PAPER_SCHEMES
from ._common import (
    EXIT_INTERRUPTED,
    KEEP,
    CliError,
    count_option,
    default_jobs,
    deferred_interrupts,
    write_outputs,
)

#: The schemes whose results are chaotic (a change in the last bit moves them by percent):
#: `cram reproduce` runs them as several realizations.
CHAOTIC_SCHEMES = ("D", "E", "F")
#: Realizations of each chaotic scheme in `cram reproduce`: 3 is the fewest with a median,
#: and keeps the default study (8 experiments) at 14 runs, under twice one run of each.
REPRODUCE_REALIZATIONS = 3
#: The schemes' labels, defined in the core.
SCHEMES: tuple[str, ...] = tuple(_cram.SCHEMES)


def _schemes(text: str) -> list[str]:
    labels = [s.strip().upper() for s in text.split(",") if s.strip()]
    bad = [s for s in labels if s not in SCHEMES]
    if bad or not labels:
        expected = ", ".join(SCHEMES)
        raise argparse.ArgumentTypeError(f"expected a comma-separated list of {expected}, got {text!r}")
    return list(dict.fromkeys(labels))


def _add_output_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--out",
        metavar="DIR",
        type=Path,
        default=Path("cram-results"),
        help="directory to write the figures, summary.csv, summary.md, results.npz and config.toml "
        "into; created if needed, files in it are overwritten (default: ./cram-results)",
    )
    count_option(
        p,
        "--jobs",
        "N",
        default_jobs(),
        "experiments run at the same time, each in its own thread "
        f"(default: the number of CPUs, here {default_jobs()})",
    )
    p.add_argument("--no-plots", action="store_true", help="write the tables and data but no figures")
    p.add_argument(
        "--quiet",
        action="store_true",
        help="no progress bars and no summary table on the terminal; the files written are still listed",
    )
    p.add_argument(
        "--progress",
        action="store_true",
        help="show the progress bars even when stderr is not a terminal (a log file, a pipe)",
    )


def add_parsers(sub: Any) -> None:
    """Add ``reproduce`` and ``run`` to the ``cram`` command's subparsers."""
    p = sub.add_parser(
        "reproduce",
        help="run the paper's study (schemes A–E, our F and the baselines) and write figures and tables",
        description="Run the paper's catching-task study: the neuroadaptive schemes A–E of Table II, "
        "our smooth-torque scheme F (labelled as not the paper's) and, "
        "unless --no-baselines, model-based backstepping and PD on the motors, each for --trials "
        "learning trials. Writes Figs. 6–10 (learning curve, task space at the first and last trial, "
        "Cartesian coordinates and errors in time), torques and weight norms as PNG, summary.csv "
        "(exact numbers), summary.md, results.npz (every metric and the logs of trials 1, 10 and the "
        "last) and config.toml, with which `cram run DIR/config.toml` repeats the run.",
    )
    count_option(
        p,
        "--trials",
        "N",
        100,
        "learning trials per experiment (default: 100, as in the paper)",
    )
    p.add_argument(
        "--schemes",
        metavar="LIST",
        type=_schemes,
        default=list(SCHEMES),
        help=f"comma-separated schemes to run: the paper's {','.join(PAPER_SCHEMES)}, then ours "
        f"(default: {','.join(SCHEMES)})",
    )
    p.add_argument(
        "--baselines",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="also run the baselines: model-based backstepping (a perfect model) and PD on the motor "
        "angles (default: on; --no-baselines to skip them)",
    )
    count_option(
        p,
        "--realizations",
        "K",
        REPRODUCE_REALIZATIONS,
        "realizations of each chaotic scheme (D, E, F): K runs whose initial states differ by "
        "1e-12, summarised as median and 10–90 %% band (the other experiments run once; default: "
        f"{REPRODUCE_REALIZATIONS}, which keeps the study within about twice a single run's time)",
    )
    _add_output_options(p)

    p = sub.add_parser(
        "run",
        help="run the experiments of a TOML config file and write figures and tables",
        description="Run the experiments of CONFIG (one experiment, or several as [[experiment]] tables; "
        "every field left out takes the paper's default: `cram config` prints a complete one) and "
        "write the same files as `cram reproduce`. A config error names the file, the line and the "
        "field, and exits with code 2.",
    )
    p.add_argument("config", metavar="CONFIG.toml", type=Path, help="the experiment config file")
    count_option(
        p,
        "--trials",
        "N",
        None,
        "run N trials of every experiment instead of the `trials` of the file",
    )
    count_option(
        p,
        "--realizations",
        "K",
        None,
        "run K realizations of every experiment (initial states perturbed by 1e-12, results "
        "as median and 10–90 %% band) instead of the `realizations` of the file",
    )
    _add_output_options(p)


def _run(configs: Sequence[Any], args: argparse.Namespace) -> int:
    from .. import experiment

    try:  # fail before the run, not after it
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise CliError(f"cannot create the output directory {args.out}: {e.strerror or e}") from None
    stop = threading.Event()
    progress = False if args.quiet else (True if args.progress else None)
    results = experiment.run_experiments(configs, jobs=args.jobs, progress=progress, keep=KEEP, stop=stop)
    interrupted = stop.is_set() or any(r.interrupted for r in results.values())
    if interrupted:
        print(
            "cram: interrupted: writing the trials that finished "
            f"({', '.join(f'{n} {r.trials}' for n, r in results.items()) or 'none'})",
            file=sys.stderr,
        )
    with deferred_interrupts() as late:
        write_outputs(results, configs, args.out, plots=not args.no_plots, quiet=args.quiet)
    if late:
        print("cram: interrupted while writing: every result was still written", file=sys.stderr)
        return EXIT_INTERRUPTED
    if interrupted:
        print("cram: interrupted: the results above are partial", file=sys.stderr)
        return EXIT_INTERRUPTED
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    from ..experiment import paper_configs

    configs = paper_configs(args.schemes, baselines=args.baselines, trials=args.trials)
    configs = [c.replace(realizations=args.realizations) if c.name in CHAOTIC_SCHEMES else c for c in configs]
    return _run(configs, args)


def cmd_run(args: argparse.Namespace) -> int:
    from ..errors import ConfigError
    from ..experiment import load_configs

    path: Path = args.config
    try:
        configs = load_configs(path)
    except OSError as e:
        raise CliError(f"cannot read {path}: {e.strerror or e}") from None
    # A ConfigError names the file, the line and the field already (the core builds it).
    if not configs:
        raise CliError(f"{path}: no experiment in the file")
    for field in ("trials", "realizations"):
        value = getattr(args, field)
        if value is not None:
            try:
                configs = [c.replace(**{field: value}) for c in configs]
            except ConfigError as e:
                raise CliError(f"{path}: {e}") from None
    return _run(configs, args)


COMMANDS = {"reproduce": cmd_reproduce, "run": cmd_run}
