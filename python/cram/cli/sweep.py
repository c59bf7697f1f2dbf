"""``cram sweep`` (a parameter sweep, resumable, on local processes, Dask or Ray) and
``cram plot-sweep`` (its figures)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from .._files import printable
from ..errors import ConfigError
from ..sweeps.executors import EXECUTORS, ExecutorError
from ._common import (
    EXIT_INTERRUPTED,
    CliError,
    count_option,
    in_file,
    list_written,
    positive_int,
    sigterm_as_interrupt,
    trial_number,
)

#: Exit code of a sweep where some point failed (an error, not a divergence).
EXIT_POINTS_FAILED = 1
#: Statuses listed after a sweep, and how many of those points at most.
BAD = ("failed", "diverged")
SHOWN_BAD = 10


def add_parsers(sub: Any) -> None:
    """Add ``sweep`` and ``plot-sweep`` to the ``cram`` command's subparsers."""
    p = sub.add_parser(
        "sweep",
        help="run a parameter sweep (axes over any config field) on local processes, Dask or Ray",
        description="Run every point of the sweep file SWEEP: a base experiment (`base = "
        '"experiment.toml"`, a [base] table, or `preset = "E"`) and [axes] over any of its fields by '
        'dotted path ("controller.epsilon" = [0.001, 0.01], "controller.networks.*.layers" = [5, 25]), '
        "combined as a product or zipped (`combine`). Each finished point is written at once to "
        "DIR/points/; rerunning the same command skips them, so an interrupted sweep (Ctrl-C, a "
        "killed job) resumes. DIR/sweep.csv has one row per point (axis values, status, every "
        "metric at trials 1, 10 and the last) and DIR/sweep.npz every trial of every point. Exit "
        "codes: 0 done, 1 some point failed, 2 a usage or sweep-file error (nothing run), 130 "
        "interrupted.",
    )
    p.add_argument("sweep_file", metavar="SWEEP.toml", type=Path, help="the sweep file")
    p.add_argument(
        "--out",
        metavar="DIR",
        type=Path,
        default=None,
        help="folder of the results (default: SWEEP-results beside the current directory's files, "
        "named after the sweep file)",
    )
    p.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="local",
        help="where points run: local processes (default), a Dask cluster or a Ray cluster",
    )
    count_option(
        p,
        "--jobs",
        "N",
        None,
        "worker processes of a local executor, local Dask cluster or local Ray (default: the number of CPUs)",
    )
    p.add_argument(
        "--address",
        metavar="ADDR",
        default=None,
        help="a running Dask scheduler (tcp://host:8786, or a scheduler file's address) or Ray "
        "cluster (auto, ray://host:10001); without it, one is started on this machine",
    )
    count_option(
        p,
        "--trials",
        "N",
        None,
        "trials per point instead of the file's",
    )
    p.add_argument("--dry-run", action="store_true", help="check the sweep and list its points; run nothing")
    p.add_argument(
        "--retry-failed", action="store_true", help="run again the points recorded as failed (not diverged)"
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar and no summary")
    p.add_argument(
        "--progress",
        action="store_true",
        help="show the progress bar even when stderr is not a terminal (a log file, a pipe)",
    )

    p = sub.add_parser(
        "plot-sweep",
        help="plot a sweep's results: a metric against an axis, or a heatmap over two axes",
        description="Plot the results of `cram sweep` in DIR. With --y METRIC: that metric against the "
        "axis --x, one line per value of --by, mean and band (min to max) over every other axis "
        "(e.g. seeds). With --y AXIS: a heatmap of --metric over the axes --x and --y. Diverged and "
        "failed points are marked with a red cross.",
    )
    p.add_argument("folder", metavar="DIR", type=Path, help="the folder of a sweep (holding sweep.npz)")
    p.add_argument("--x", required=True, metavar="AXIS", help="the axis along x (its dotted path)")
    p.add_argument(
        "--y",
        metavar="METRIC|AXIS",
        default="rms_tip_error",
        help="a metric (a line plot; default rms_tip_error) or a second axis (a heatmap of --metric)",
    )
    p.add_argument("--by", metavar="AXIS", default=None, help="one line per value of this axis")
    p.add_argument(
        "--metric", default="rms_tip_error", help="the metric of a heatmap (default: rms_tip_error)"
    )
    p.add_argument(
        "--trial", type=trial_number, default="last", help="the trial shown: a number or last (default)"
    )
    p.add_argument("--band", choices=("range", "std"), default="range", help="the band over repeats")
    p.add_argument("--log", choices=("auto", "x", "y", "xy", "none"), default="auto", help="log scales")
    p.add_argument("--out", metavar="FILE", type=Path, default=None, help="the image (default: in DIR)")
    p.add_argument("--dpi", type=positive_int, default=120, help="resolution of a PNG (default: 120)")


def _load(args: argparse.Namespace) -> Any:
    from ..sweeps.spec import Sweep

    path: Path = args.sweep_file
    if not path.is_file():
        raise CliError(f"{path}: no such sweep file")
    try:
        return Sweep.from_toml(path, trials=args.trials)
    except OSError as e:
        raise CliError(f"cannot read {path}: {e.strerror or e}") from None
    except ConfigError as e:
        raise CliError(in_file(path, str(e))) from None


def _print_points(sweep: Any, done: dict[str, Any] | None) -> None:
    """List the points; with `done` (the output folder exists) each point's status too."""
    from ..sweeps.spec import value_text

    header = ["point", "key", *(a.path for a in sweep.axes)] + (["status"] if done is not None else [])
    rows = []
    for p in sweep.points:
        row = [str(p.index), p.key, *(value_text(v) for v in p.values)]
        if done is not None:
            row.append(done[p.key]["status"] if p.key in done else "to run")
        rows.append(row)
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    print("  ".join(h.ljust(w) for h, w in zip(header, widths)).rstrip())
    for r in rows:
        print("  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip())


def cmd_sweep(args: argparse.Namespace) -> int:
    from ..sweeps.runner import SweepInterrupted, SweepWriteError, finished_records, run_sweep

    sweep = _load(args)
    out: Path = args.out or Path(f"{args.sweep_file.stem}-results")
    if args.address and args.executor == "local":
        raise CliError("--address is for --executor dask or ray; the local executor runs on this machine")
    if args.dry_run:
        done = finished_records(sweep, out) if (out / "points").is_dir() else None
        axes = ", ".join(f"{a.path} ({len(a.values)})" for a in sweep.axes)
        print(
            f"sweep {printable(sweep.name)}: {len(sweep)} points, the {sweep.combine} of {axes}; "
            f"{sweep.trials} trials each"
        )
        if done is not None:
            print(f"{out}: {sum(1 for p in sweep.points if p.key in done)} of them finished")
        _print_points(sweep, done)
        return 0
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise CliError(f"cannot create the output folder {out}: {e.strerror or e}") from None
    interrupted = False
    write_error: SweepWriteError | None = None
    try:
        with sigterm_as_interrupt():
            results = run_sweep(
                sweep,
                args.executor,
                out=out,
                jobs=args.jobs,
                address=args.address,
                progress=False if args.quiet else (True if args.progress else None),
                retry_failed=args.retry_failed,
            )
    except SweepInterrupted as e:
        results = e.results
        interrupted = True
    except SweepWriteError as e:
        if e.results is None:
            raise
        results, write_error = e.results, e
    except ExecutorError as e:
        raise CliError(str(e)) from None
    counts = results.counts
    summary = ", ".join(f"{n} {s}" for s, n in counts.items())
    if not args.quiet:
        print(f"sweep {printable(sweep.name)}: {len(results)} points: {summary}")
        bad = [(i, s, m) for i, (s, m) in enumerate(zip(results.status, results.messages)) if s in BAD]
        for i, s, m in bad[:SHOWN_BAD]:
            print(f"  point {i} {s}: {m}")
        if len(bad) > SHOWN_BAD:
            print(f"  … and {len(bad) - SHOWN_BAD} more (see sweep.csv)")
    if write_error is not None:
        raise CliError(
            f"{write_error.filename}: {write_error.strerror}; the sweep stopped "
            f"({counts.get('pending', 0)} points not run, the finished ones kept where they could be written)"
        )
    list_written([out / "sweep.csv", out / "sweep.npz", f"{out / 'points'}/"])
    if interrupted:
        print(
            f"cram: interrupted: {counts.get('pending', 0)} points not run; the same command resumes",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    if counts.get("failed"):
        print(f"cram: {counts['failed']} points failed (see sweep.csv)", file=sys.stderr)
        return EXIT_POINTS_FAILED
    return 0


def cmd_plot_sweep(args: argparse.Namespace) -> int:
    from ..results import METRICS
    from ..sweeps.store import read_sweep

    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise CliError("plots need matplotlib: pip install 'cram-control[plot]'") from None
    from ..sweeps import plot

    try:
        results = read_sweep(args.folder)
    except (OSError, ValueError) as e:
        raise CliError(str(e)) from None
    axes = results.axes
    for option, name in (("--x", args.x), ("--by", args.by)):
        if name is not None and name not in axes:
            raise CliError(f"{option} {name!r}: not an axis of this sweep (its axes: {', '.join(axes)})")
    heat = args.y in axes
    if not heat and args.y not in METRICS:
        raise CliError(
            f"--y {args.y!r}: neither a metric ({', '.join(METRICS)}) nor an axis ({', '.join(axes)})"
        )
    if args.metric not in METRICS:
        raise CliError(f"--metric {args.metric!r}: expected one of {', '.join(METRICS)}")
    logs = {
        "auto": (None, None),
        "x": (True, False),
        "y": (False, True),
        "xy": (True, True),
        "none": (False, False),
    }
    logx, logy = logs[args.log]
    if heat and args.y == args.x:
        raise CliError("--x and --y name the same axis")
    if heat and args.by is not None:
        raise CliError("--by is for line plots; a heatmap's --y is already the second axis")
    try:  # a trial that no point ran is a ValueError of the results (nothing to draw)
        if heat:
            fig = plot.heatmap(results, args.x, args.y, args.metric, trial=args.trial, log=logy)
            name = plot.default_name(args.metric, args.x, y=args.y, trial=args.trial)
        else:
            fig = plot.metric_vs_axis(
                results, args.x, args.y, lines=args.by, trial=args.trial, band=args.band, logx=logx, logy=logy
            )
            name = plot.default_name(args.y, args.x, by=args.by, trial=args.trial)
    except ValueError as e:
        raise CliError(str(e)) from None
    path = args.out or (args.folder / name)
    try:
        path = plot.save(fig, path, dpi=args.dpi)
    except (OSError, ValueError) as e:
        raise CliError(f"cannot write {path}: {e}") from None
    print(f"wrote: {path}")
    return 0


COMMANDS = {"sweep": cmd_sweep, "plot-sweep": cmd_plot_sweep}
