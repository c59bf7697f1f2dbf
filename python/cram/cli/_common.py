"""What the commands of `cram` share: exit codes, the usage error, argument types, one-line
error messages, interrupts, and writing a run's files."""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import threading
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

#: Exit code of a run stopped by Ctrl-C (128 + SIGINT), as shells report it.
EXIT_INTERRUPTED = 130
#: Exit code of a usage or config error.
EXIT_USAGE = 2

#: Trials whose time series are kept (first, tenth and last): the figures and tables use them.
KEEP = (1, 10, -1)


class CliError(Exception):
    """A usage or config error: printed as ``cram: error: …``, exit code 2."""


# -- argument types --------------------------------------------------------------------------
def default_jobs() -> int:
    """The number of CPUs (at least 1)."""
    return max(1, os.cpu_count() or 1)


def positive_int(text: str) -> int:
    """An argument that is an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


def count_option(p: argparse.ArgumentParser, flag: str, metavar: str, default: Any, help: str) -> None:
    """Add the option ``flag METAVAR`` that takes an integer >= 1 (a number of trials, jobs…)."""
    p.add_argument(flag, metavar=metavar, type=positive_int, default=default, help=help)


def trial_number(text: str) -> int | str:
    """An argument that is a trial number (>= 1) or ``last``."""
    if text.strip().lower() == "last":
        return "last"
    try:
        return positive_int(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"expected a trial number or 'last', got {text!r}") from None


# -- errors ----------------------------------------------------------------------------------
def one_line(message: str) -> str:
    """An error message on one line: its non-empty lines joined (the core's config errors are
    one line already: file, line, field and reason)."""
    kept = [ln.strip() for ln in message.splitlines() if ln.strip()]
    return ": ".join(kept) if kept else message.strip()


def in_file(path: Path, message: str) -> str:
    """``message`` prefixed by ``path`` unless it names the file already."""
    return message if str(path) in message else f"{path}: {message}"


def error(text: str) -> None:
    """Print ``cram: error: text`` on stderr."""
    print(f"cram: error: {text}", file=sys.stderr)


def exit_code_of(e: BaseException) -> int:
    """Print the one-line message of an error that ended a command and return its exit code."""
    from ..errors import ConfigError

    if isinstance(e, (CliError, ConfigError)):
        error(one_line(str(e)))
        return EXIT_USAGE
    if isinstance(e, KeyboardInterrupt):
        print("cram: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    if isinstance(e, BrokenPipeError):  # `cram config | head`
        try:
            sys.stdout.close()
        except OSError:
            pass
        return 0
    if isinstance(e, OSError):
        where = f"{e.filename}: " if e.filename else ""
        error(f"{where}{e.strerror or e}")
        return EXIT_USAGE
    # every error is one line, whatever raised it
    error(f"{type(e).__name__}: {one_line(str(e)) or type(e).__name__}")
    return EXIT_USAGE


# -- interrupts ------------------------------------------------------------------------------
@contextlib.contextmanager
def deferred_interrupts() -> Iterator[list[int]]:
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


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """A batch scheduler ends a job with SIGTERM: stop as Ctrl-C does."""

    def handler(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


# -- output ----------------------------------------------------------------------------------
def say(quiet: bool, text: str = "") -> None:
    """Print ``text`` unless ``quiet``."""
    if not quiet:
        print(text)


def list_written(paths: Sequence[Path | str]) -> None:
    """The closing ``wrote:`` list of a command."""
    print("wrote:")
    for path in paths:
        print(f"  {path}")


def write_outputs(
    results: dict[str, Any], configs: Sequence[Any], out: Path, plots: bool, quiet: bool
) -> list[Path]:
    """Write a run's files into ``out`` (config, tables, data, figures), list them, and
    raise `CliError` naming the first that could not be written (the others are still
    written)."""
    from .. import report
    from ..experiment import save_configs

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
                from .. import plot

                try:
                    written.extend(plot.save_all(results, out))
                except OSError as e:
                    failed.append(f"figures in {out}: {e.strerror or e}")
        say(quiet, report.summary_markdown(results, trials=KEEP))
    _remove_stale_figures(out, written)
    list_written(written)
    if failed:
        more = f" (and {len(failed) - 1} more)" if len(failed) > 1 else ""
        raise CliError(f"cannot write {failed[0]}{more}")
    return written


def _remove_stale_figures(out: Path, written: Sequence[Path]) -> None:
    """Remove the figures of an earlier run in ``out`` that this run did not write."""
    from .._render import RUN_FIGURES

    kept = {p.name for p in written}
    for name in RUN_FIGURES:
        if name not in kept:
            with contextlib.suppress(FileNotFoundError):
                (out / name).unlink()
