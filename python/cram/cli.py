"""The ``cram`` command: reproduce the paper's study, run experiments from config files, print
preset configs and facts about the arm.

    cram reproduce --trials 100 --out cram-results
    cram run cram-results/config.toml      # the same run again, from the file it wrote
    cram config C > my-experiment.toml     # a preset to start a config file from
    cram info
    cram sweep eps-layers.toml --executor dask   # a parameter sweep, resumable
    cram plot-sweep eps-layers-results --x controller.epsilon --by controller.networks.*.layers
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import signal
import sys
import threading
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from . import _cram
from .experiment import PAPER_SCHEMES

#: Exit code of a run stopped by Ctrl-C (128 + SIGINT), as shells report it.
EXIT_INTERRUPTED = 130
#: Exit code of a usage or config error.
EXIT_USAGE = 2

#: Trials whose time series are kept (first, tenth and last): the figures and tables use them.
KEEP = (1, 10, -1)
#: The schemes whose results are chaotic (a change in the last bit moves them by percent):
#: `cram reproduce` runs them as several realizations.
CHAOTIC_SCHEMES = ("D", "E", "F")
#: Realizations of each chaotic scheme in `cram reproduce`: 3 is the fewest with a median,
#: and keeps the default study (8 experiments) at 14 runs, under twice one run of each.
REPRODUCE_REALIZATIONS = 3
#: Preset names (`cram config NAME`) and the schemes' labels, both defined in the core.
PRESETS: tuple[str, ...] = tuple(_cram.PRESETS)
SCHEMES: tuple[str, ...] = tuple(_cram.SCHEMES)
OUTPUT_FILES = (
    "config.toml",
    "summary.csv",
    "summary.md",
    "results.npz",
    "fig6_learning_curve.png",
    "fig7_task_space_first.png",
    "fig8_task_space_last.png",
    "fig9_cartesian_last.png",
    "fig10_errors_last.png",
    "torques_last.png",
    "weights.png",
)


class CliError(Exception):
    """A usage or config error: printed as ``cram: error: …``, exit code 2."""


def _default_jobs() -> int:
    return max(1, os.cpu_count() or 1)


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


def _schemes(text: str) -> list[str]:
    labels = [s.strip().upper() for s in text.split(",") if s.strip()]
    bad = [s for s in labels if s not in SCHEMES]
    if bad or not labels:
        expected = ", ".join(SCHEMES)
        raise argparse.ArgumentTypeError(f"expected a comma-separated list of {expected}, got {text!r}")
    return list(dict.fromkeys(labels))


def _preset(text: str) -> str:
    upper = text.strip().upper()
    if upper in SCHEMES:
        return upper
    lower = text.strip().lower().replace("-", "_")
    if lower in PRESETS:
        return lower
    raise argparse.ArgumentTypeError(f"unknown preset {text!r}: expected one of {', '.join(PRESETS)}")


# -- the parser ------------------------------------------------------------------------------
def _add_output_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--out",
        metavar="DIR",
        type=Path,
        default=Path("cram-results"),
        help="directory to write the figures, summary.csv, summary.md, results.npz and config.toml "
        "into; created if needed, files in it are overwritten (default: ./cram-results)",
    )
    p.add_argument(
        "--jobs",
        metavar="N",
        type=_positive_int,
        default=_default_jobs(),
        help="experiments run at the same time, each in its own thread "
        f"(default: the number of CPUs, here {_default_jobs()})",
    )
    p.add_argument("--no-plots", action="store_true", help="write the tables and data but no figures")
    p.add_argument(
        "--quiet",
        action="store_true",
        help="no progress line and no summary table on the terminal; the files written are still listed",
    )


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    parser = argparse.ArgumentParser(
        prog="cram",
        description="Neuroadaptive control of elastic-joint robots with the CMAC-RBF Associative Memory "
        "(CRAM): reproduce the paper's learning experiments, run your own from TOML config files.",
        epilog="Run `cram COMMAND --help` for the options of a command. Ctrl-C stops a run after the "
        "trial in progress of each experiment; what has finished is still written (exit code 130).",
    )
    parser.add_argument("--version", action="version", version=f"cram {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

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
    p.add_argument(
        "--trials",
        metavar="N",
        type=_positive_int,
        default=100,
        help="learning trials per experiment (default: 100, as in the paper)",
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
    p.add_argument(
        "--realizations",
        metavar="K",
        type=_positive_int,
        default=REPRODUCE_REALIZATIONS,
        help="realizations of each chaotic scheme (D, E, F): K runs whose initial states differ by "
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
    p.add_argument(
        "--trials",
        metavar="N",
        type=_positive_int,
        default=None,
        help="run N trials of every experiment instead of the `trials` of the file",
    )
    p.add_argument(
        "--realizations",
        metavar="K",
        type=_positive_int,
        default=None,
        help="run K realizations of every experiment (initial states perturbed by 1e-12, results "
        "as median and 10–90 %% band) instead of the `realizations` of the file",
    )
    _add_output_options(p)

    p = sub.add_parser(
        "config",
        help="print the TOML config of a preset experiment, to start a config file from",
        description="Print the complete TOML config of a preset experiment (every field filled in): "
        "`cram config C > mine.toml`, edit it, then `cram run mine.toml`.",
    )
    p.add_argument(
        "preset",
        metavar="PRESET",
        nargs="?",
        type=_preset,
        default="E",
        help="A, B, C, D or E (the paper's schemes on the elastic arm), F (ours: smooth torques), "
        "model_based, pd (baselines), "
        "rigid (the neuroadaptive controller of Section 2 on the rigid arm) or rigid_pd (default: E)",
    )
    p.add_argument(
        "--trials",
        metavar="N",
        type=_positive_int,
        default=None,
        help="number of trials to put in the config (default: the preset's, 100)",
    )

    sub.add_parser(
        "info",
        help="print the version, the arm's elastic modes and where the documentation is",
        description="Print cram's version, the elastic modes of the paper's arm (Table I) linearised at "
        "θ = 0, and where the documentation is.",
    )
    from .sweeps import cli as sweep_cli

    sweep_cli.add_parsers(sub)
    return parser


# -- running and writing ---------------------------------------------------------------------
def _say(quiet: bool, text: str = "") -> None:
    if not quiet:
        print(text)


def _write_outputs(
    results: dict[str, Any], configs: Sequence[Any], out: Path, plots: bool, quiet: bool
) -> list[Path]:
    from . import report
    from .experiment import save_configs

    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    failed: list[str] = []

    def attempt(name: str, write: Any) -> None:
        # Each file is written atomically on its own: one that fails (a full disk) leaves the
        # old file, and the others are still written.
        try:
            written.append(write())
        except OSError as e:
            failed.append(f"{out / name}: {e.strerror or e}")

    def write_config() -> Path:
        save_configs(configs, out / "config.toml")
        return out / "config.toml"

    attempt("config.toml", write_config)
    if results:
        attempt("summary.csv", lambda: report.write_summary_csv(results, out / "summary.csv", trials=KEEP))
        attempt("summary.md", lambda: report.write_summary_md(results, out / "summary.md", trials=KEEP))
        attempt("results.npz", lambda: report.write_results_npz(results, out / "results.npz"))
        if any(r.realizations for r in results.values()):
            attempt(
                "summary_bands.csv",
                lambda: report.write_band_csv(results, out / "summary_bands.csv", trials=KEEP),
            )
        if plots and not failed:
            try:
                import matplotlib  # noqa: F401
            except ImportError:
                print(
                    "cram: matplotlib is not installed, no figures written "
                    "(pip install 'cram-control[plot]')",
                    file=sys.stderr,
                )
            else:
                from . import plot

                try:
                    written.extend(plot.save_all(results, out))
                except OSError as e:
                    failed.append(f"figures in {out}: {e.strerror or e}")
        _say(quiet, report.summary_markdown(results, trials=KEEP))
    _remove_stale_figures(out, written)
    print("wrote:")
    for path in written:
        print(f"  {path}")
    if failed:
        more = f" (and {len(failed) - 1} more)" if len(failed) > 1 else ""
        raise CliError(f"cannot write {failed[0]}{more}")
    return written


def _remove_stale_figures(out: Path, written: Sequence[Path]) -> None:
    """Remove the figures of an earlier run in ``out`` that this run did not write."""
    from ._render import RUN_FIGURES

    kept = {p.name for p in written}
    for name in RUN_FIGURES:
        if name not in kept:
            with contextlib.suppress(FileNotFoundError):
                (out / name).unlink()


@contextlib.contextmanager
def _deferred_interrupts() -> Iterator[list[int]]:
    """While writing results, Ctrl-C is noted (in the yielded list), not raised: the finished
    results are written whatever the interrupt."""
    noted: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield noted
        return
    previous = signal.signal(signal.SIGINT, lambda signum, frame: noted.append(signum))
    try:
        yield noted
    finally:
        signal.signal(signal.SIGINT, previous)


def _one_line(message: str) -> str:
    """An error message on one line: TOML's source excerpts (`  |`, `67 | beta = …`) dropped,
    the rest joined."""
    lines = [ln.strip() for ln in message.splitlines()]
    kept = [ln for ln in lines if ln and not re.match(r"^\d*\s*\|", ln) and not re.match(r"^\^+$", ln)]
    return ": ".join(kept) if kept else message.strip()


def _run(configs: Sequence[Any], args: argparse.Namespace) -> int:
    from .experiment import run_experiments

    try:  # fail before the run, not after it
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise CliError(f"cannot create the output directory {args.out}: {e.strerror or e}") from None
    stop = threading.Event()
    results = run_experiments(configs, jobs=args.jobs, progress=not args.quiet, keep=KEEP, stop=stop)
    interrupted = stop.is_set() or any(r.interrupted for r in results.values())
    if interrupted:
        print(
            "cram: interrupted: writing the trials that finished "
            f"({', '.join(f'{n} {r.trials}' for n, r in results.items()) or 'none'})",
            file=sys.stderr,
        )
    with _deferred_interrupts() as late:
        _write_outputs(results, configs, args.out, plots=not args.no_plots, quiet=args.quiet)
    if late:
        print("cram: interrupted while writing: every result was still written", file=sys.stderr)
        return EXIT_INTERRUPTED
    if interrupted:
        print("cram: interrupted: the results above are partial", file=sys.stderr)
        return EXIT_INTERRUPTED
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .experiment import paper_configs

    configs = paper_configs(args.schemes, baselines=args.baselines, trials=args.trials)
    configs = [c.replace(realizations=args.realizations) if c.name in CHAOTIC_SCHEMES else c for c in configs]
    return _run(configs, args)


def _cmd_run(args: argparse.Namespace) -> int:
    from .errors import ConfigError
    from .experiment import load_configs

    path: Path = args.config
    try:
        configs = load_configs(path)
    except OSError as e:
        raise CliError(f"cannot read {path}: {e.strerror or e}") from None
    except ConfigError as e:
        message = str(e)
        if str(path) not in message:
            message = f"{path}: {message}"
        raise CliError(message) from None
    if not configs:
        raise CliError(f"{path}: no experiment in the file")
    if args.trials is not None:
        try:
            configs = [c.replace(trials=args.trials) for c in configs]
        except ConfigError as e:
            raise CliError(f"{path}: {e}") from None
    if args.realizations is not None:
        try:
            configs = [c.replace(realizations=args.realizations) for c in configs]
        except ConfigError as e:
            raise CliError(f"{path}: {e}") from None
    return _run(configs, args)


def _cmd_config(args: argparse.Namespace) -> int:
    from .config_file import commented_toml
    from .experiment import ExperimentConfig

    overrides = {} if args.trials is None else {"trials": args.trials}
    sys.stdout.write(commented_toml(ExperimentConfig.paper(args.preset, **overrides).to_dict()))
    return 0


def _cmd_info(args: argparse.Namespace) -> int:
    import cram

    print(f"cram {cram.__version__}")
    print(f"package: {Path(cram.__file__).resolve().parent}")
    freqs, zetas = cram.ElasticArm.paper().modes([0.0, 0.0])
    print("elastic modes of the paper's arm (Table I) linearised at θ = (0, 0):")
    for i, (f, z) in enumerate(zip(freqs, zetas), start=1):
        print(f"  mode {i}: {float(f):.4f} Hz, damping ratio {float(z):.4g}")
    print("documentation:")
    print("  python: help(cram), help(cram.Learner), help(cram.ExperimentConfig)")
    print("  command line: cram --help, cram COMMAND --help")
    root = Path(cram.__file__).resolve().parents[2]
    for name in ("README.md", "docs"):
        if (root / name).exists():
            print(f"  {root / name}")
    print("  in the source repository: README.md, docs/ and the paper reproduced (Macnab & D'Eleuterio)")
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from .sweeps.cli import cmd_sweep

    return cmd_sweep(args)


def _cmd_plot_sweep(args: argparse.Namespace) -> int:
    from .sweeps.cli import cmd_plot_sweep

    return cmd_plot_sweep(args)


COMMANDS = {
    "reproduce": _cmd_reproduce,
    "run": _cmd_run,
    "config": _cmd_config,
    "info": _cmd_info,
    "sweep": _cmd_sweep,
    "plot-sweep": _cmd_plot_sweep,
}


def main(argv: Sequence[str] | None = None) -> int:
    """The ``cram`` command; returns the exit code."""
    from ._files import repair_streams

    repair_streams()  # a closed stderr or an ASCII-only terminal never stops a command
    parser = build_parser()
    try:
        args = parser.parse_args(None if argv is None else list(argv))
    except SystemExit as e:  # --help, --version and usage errors
        return e.code if isinstance(e.code, int) else (0 if e.code is None else EXIT_USAGE)
    if args.command is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    from .errors import ConfigError

    try:
        return COMMANDS[args.command](args)
    except (CliError, ConfigError) as e:
        print(f"cram: error: {_one_line(str(e))}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("cram: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # `cram config | head`
        try:
            sys.stdout.close()
        except OSError:
            pass
        return 0
    except OSError as e:
        where = f"{e.filename}: " if e.filename else ""
        print(f"cram: error: {where}{e.strerror or e}", file=sys.stderr)
        return EXIT_USAGE
    except Exception as e:  # every error is one line, whatever raised it
        text = _one_line(str(e)) or type(e).__name__
        print(f"cram: error: {type(e).__name__}: {text}", file=sys.stderr)
        return EXIT_USAGE


__all__ = ["main", "build_parser"]
