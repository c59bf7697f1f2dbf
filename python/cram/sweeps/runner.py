"""Running a sweep: points out to an executor, results back into files as they finish.

The process that runs the sweep writes every file (workers only compute), so a cluster's
workers need no access to the sweep's folder and a point's file is whole or absent: it is
written atomically the moment its result arrives. A rerun reads the files back and runs only
the points that have none. Ctrl-C (or SIGTERM from a batch scheduler, in the command) stops
submitting, ends the points in flight and keeps every finished one.
"""

from __future__ import annotations

import collections
import concurrent.futures as cf
import sys
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import Executor
from pathlib import Path
from typing import Any, TextIO

from .._files import usable_stream, write_text
from ..progress import SweepProgress
from .executors import Backend, check_address, make_backend, require_extra, wrap_executor
from .spec import Axis, BaseLike, Point, Sweep
from .store import SweepResults, read_point_result, write_point_config, write_point_result
from .worker import run_point

#: Points queued per worker beyond the one it runs: enough to hide a round trip, few enough
#: that Ctrl-C or a rerun wastes little.
QUEUE_PER_WORKER = 1
#: How often the executor is asked how many workers it has, s.
CAPACITY_EVERY_S = 2.0
#: How many times a point whose worker died (or whose result was lost) is run again before
#: it is recorded as failed: a worker killed from outside (a preempted node, the OOM killer
#: after another process) costs a rerun; a point that kills its worker every time fails.
LOST_RETRIES = 1


class SweepWriteError(OSError):
    """A point's result (or the table) could not be written (a full disk, a lost mount):
    the sweep stopped submitting, finished the points in flight and kept every result in its
    table where it could; ``results`` holds them all."""

    def __init__(self, error: OSError, results: SweepResults | None = None):
        where = error.filename or ""
        super().__init__(error.errno, error.strerror or str(error), where)
        self.results = results


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during a sweep; ``results`` holds every point that finished (the rest are
    ``pending``) and they are on disk when the sweep has a folder."""

    def __init__(self, results: SweepResults):
        super().__init__("sweep interrupted")
        self.results = results


def prepare_folder(sweep: Sweep, out: Path) -> None:
    """Create ``out``, its ``base.toml`` and every point's ``points/KEY.toml``."""
    (out / "points").mkdir(parents=True, exist_ok=True)
    write_text(out / "base.toml", sweep.base_toml(), durable=False)
    for p in sweep.points:
        write_point_config(out, p)


def finished_records(sweep: Sweep, out: Path | None, retry_failed: bool = False) -> dict[str, dict[str, Any]]:
    """The records of points already done in ``out`` (failed ones too unless
    ``retry_failed``)."""
    if out is None:
        return {}
    records: dict[str, dict[str, Any]] = {}
    for p in sweep.points:
        r = read_point_result(out, p)
        if r is not None and not (retry_failed and r["status"] == "failed"):
            records[p.key] = r
    return records


def _lost(error: BaseException) -> dict[str, Any]:
    """A point whose worker died or whose result could not be brought back: shown as
    failed, but not written, so a rerun tries it again."""
    return {
        "status": "failed",
        "message": f"the executor lost the point: {type(error).__name__}: {error}",
        "metrics": {},
        "trial_status": [],
        "trial_messages": [],
        "transient": True,
    }


def run_sweep(
    sweep: Sweep,
    executor: Executor | Backend | str | None = None,
    *,
    out: str | Path | None = None,
    jobs: int | None = None,
    address: str | None = None,
    progress: bool | None = None,
    retry_failed: bool = False,
    stream: TextIO | None = None,
) -> SweepResults:
    """Run every point of ``sweep`` not yet finished in ``out`` and return the results of
    all of them (also written to ``out/sweep.csv`` and ``out/sweep.npz``).

    ``executor`` is ``"local"`` (processes, the default; ``jobs`` of them), ``"dask"`` or
    ``"ray"`` (at ``address``, or started locally with ``jobs`` workers), or any
    `concurrent.futures.Executor`, which is used as it is and left running. ``progress``: a
    bar (tqdm) on ``stream`` (stderr): `None` on a terminal or in a notebook only, `True`
    anywhere, `False` never. Ctrl-C raises `SweepInterrupted` carrying the results so far."""
    folder = Path(out) if out is not None else None
    records = finished_records(sweep, folder, retry_failed)
    todo: list[Point] = []
    seen: set[str] = set()
    for p in sweep.points:
        if p.key not in records and p.key not in seen:  # two axes values may give one config
            todo.append(p)
            seen.add(p.key)
    interrupted = False
    write_error: OSError | None = None
    backend: Backend | None = None
    board: SweepProgress | None = None
    try:
        # The executor first: a missing extra or a wrong address fails before any file is written.
        if todo:
            if progress is not False and executor in ("dask", "ray"):  # their start-up takes seconds
                require_extra(str(executor))
                check_address(str(executor), address)
                where = f"at {address}" if address else "on this machine"
                usable_stream(stream).write(f"starting the {executor} executor ({where})...\n")
            backend = _backend(executor, jobs, address)
        if folder is not None:
            prepare_folder(sweep, folder)
        if backend is not None:
            done = _done(sweep, records)
            board = SweepProgress(len(sweep.points), done=done, stream=stream, enabled=progress)
            write_error = _drive(sweep, backend, todo, records, folder, board)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if backend is not None and not isinstance(executor, Backend):
            backend.close(interrupted)
        if board is not None:
            board.close()
    if interrupted and folder is not None:
        # Ctrl-C may land between a point's file and its record: the files are the truth.
        for key, record in finished_records(sweep, folder, retry_failed=False).items():
            records.setdefault(key, record)
    results = SweepResults.from_records(sweep, records, interrupted=interrupted)
    results.folder = folder
    if folder is not None:
        try:
            results.write(folder)
        except OSError as e:
            write_error = write_error or e
    if interrupted:
        raise SweepInterrupted(results)
    if write_error is not None:
        raise SweepWriteError(write_error, results)
    return results


def _backend(executor: Executor | Backend | str | None, jobs: int | None, address: str | None) -> Backend:
    if isinstance(executor, Backend):
        return executor
    if executor is None or isinstance(executor, str):
        return make_backend(executor or "local", jobs=jobs, address=address)
    if isinstance(executor, Executor):
        return wrap_executor(executor, jobs)
    raise TypeError(
        "`executor` must be 'local', 'dask', 'ray' or a concurrent.futures.Executor, "
        f"got {type(executor).__name__}"
    )


def _done(sweep: Sweep, records: Mapping[str, Any]) -> int:
    return sum(1 for p in sweep.points if p.key in records)


def _drive(
    sweep: Sweep,
    backend: Backend,
    todo: Sequence[Point],
    records: dict[str, dict[str, Any]],
    folder: Path | None,
    board: SweepProgress,
) -> OSError | None:
    """Run ``todo`` on ``backend`` into ``records`` (and the point files). Whatever happens
    to one point — it raises, its worker dies, its result does not come back, the executor
    refuses it — becomes that point's record, and the others go on. The first error writing
    a point's file (a full disk) stops the submitting; the points in flight still finish into
    ``records``, and the error is returned."""
    queue = collections.deque(todo)
    in_flight: dict[cf.Future, Point] = {}
    lost: collections.Counter[str] = collections.Counter()
    write_error: OSError | None = None
    # Points per key (two axis values may give one config), to count points, not keys.
    share = collections.Counter(p.key for p in sweep.points)
    done = sum(share[k] for k in records)
    failed = sum(share[k] for k, r in records.items() if r["status"] == "failed")
    workers, asked = backend.workers, time.monotonic()

    def finish(p: Point, record: dict[str, Any]) -> None:
        nonlocal done, failed, write_error
        if folder is not None and not record.get("transient") and write_error is None:
            try:
                write_point_result(folder, p, record)
            except OSError as e:  # a full disk: keep the record, stop submitting
                write_error = e
        records[p.key] = record
        done += share[p.key]
        failed += share[p.key] if record["status"] == "failed" else 0

    try:
        while queue or in_flight:
            if write_error is not None:
                queue.clear()
            if time.monotonic() - asked > CAPACITY_EVERY_S:  # a cluster may have grown or shrunk
                workers, asked = backend.workers, time.monotonic()
            while queue and len(in_flight) < workers * (1 + QUEUE_PER_WORKER):
                p = queue.popleft()
                try:
                    in_flight[backend.executor.submit(run_point, p.config)] = p
                except Exception as e:  # the executor refuses work (broken, shut down)
                    finish(p, _lost(e))
            board.update(done, min(len(in_flight), workers), failed)
            finished, _ = cf.wait(list(in_flight), timeout=0.5, return_when=cf.FIRST_COMPLETED)
            for future in finished:
                p = in_flight.pop(future)
                try:
                    record = future.result()
                except Exception as e:  # the worker died, or the result did not come back
                    if lost[p.key] < LOST_RETRIES and write_error is None:
                        lost[p.key] += 1
                        queue.appendleft(p)
                        continue
                    record = _lost(e)
                if record["status"] == "interrupted":  # stopped from outside: not a result
                    queue.append(p)
                    continue
                finish(p, record)
            board.update(done, min(len(in_flight), workers), failed)
    except BaseException:
        for future in in_flight:
            future.cancel()
        raise
    return write_error


def sweep(
    base: BaseLike,
    axes: Mapping[str, Any] | Sequence[Axis],
    executor: Executor | str | None = None,
    *,
    combine: str = "product",
    trials: int | None = None,
    out: str | Path | None = None,
    jobs: int | None = None,
    address: str | None = None,
    progress: bool | None = False,
    retry_failed: bool = False,
    name: str | None = None,
) -> SweepResults:
    """Run a parameter sweep: ``base`` (an [`ExperimentConfig`][cram.ExperimentConfig], a config dict
    or an experiment file) with each dotted-path field of ``axes`` taking its listed values,
    combined as a ``"product"`` or ``"zip"``:

    ```python
    res = cram.sweep(cram.ExperimentConfig.paper("E"),
                     {"controller.epsilon": [0.001, 0.01, 0.1],
                      "controller.networks.*.layers": [5, 25]},
                     trials=20, out="eps-layers")
    res.metric("rms_tip_error", trial="last")      # one value per point
    ```

    ``executor`` is any `concurrent.futures.Executor` (a
    `ProcessPoolExecutor`, a Dask client's ``get_executor()``,
    [`cram.sweeps.RayExecutor`][cram.sweeps.RayExecutor]), or ``"local"`` (the default), ``"dask"`` or
    ``"ray"``. With ``out`` every finished point is written there at once and a rerun skips
    it. Every path and value is checked before anything runs.

    Args:
        base: The experiment every point starts from.
        axes: Dotted config paths (`*` for every item of a list) → the values to take.
        executor: Where the points run (local processes by default).
        combine: `"product"` (every combination) or `"zip"` (the i-th values together).
        trials: Trials of every point (the base's by default).
        out: A folder to write every point into, and to resume from.
        jobs: Local worker processes (the CPUs by default).
        address: A Dask scheduler or Ray cluster to connect to.
        progress: Show a progress bar (tqdm) on stderr: `True` anywhere, `None` on a
            terminal or in a notebook only.
        retry_failed: Run again the points a previous run recorded as failed.
        name: The sweep's label (the base's name by default).

    Returns:
        The results, one entry per point in the sweep's order.

    Raises:
        ConfigError: A path that is no field, or a value the core refuses, naming the axis.
        ExecutorError: An executor that cannot be started or reached.
        SweepInterrupted: Ctrl-C; its `results` hold the finished points.
        SystemExit: Local processes started from a script's top level without an
            `if __name__ == "__main__":` guard (one line, before any process starts).
    """
    spec = Sweep(base, axes, combine=combine, trials=trials, name=name)
    return run_sweep(
        spec,
        executor,
        out=out,
        jobs=jobs,
        address=address,
        progress=progress,
        retry_failed=retry_failed,
        stream=sys.stderr,
    )


__all__ = ["sweep", "run_sweep", "SweepInterrupted", "SweepWriteError", "prepare_folder", "finished_records"]
