"""Writing many matplotlib figures at once: forked worker processes, each drawing and saving
some of them (matplotlib's layout and rasterising are Python- and GIL-bound, so threads would
not help). The figures come as closures, which do not pickle: forked workers read them from
a module-wide list as it was at the fork, one running `render()` owning it at a time."""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

#: The figures ``cram run`` writes (`cram.plot.save_all()`), by file name: a run removes
#: the ones it did not write (``--no-plots``, a trial with no log), so that no figure of an
#: earlier run into the same folder sits beside the new results.
RUN_FIGURES = (
    "fig6_learning_curve.png",
    "fig7_task_space_first.png",
    "fig8_task_space_last.png",
    "fig9_cartesian_last.png",
    "fig10_errors_last.png",
    "torques_last.png",
    "weights.png",
    "learning_curve_joints.png",
    "joints_last.png",
    "joint_errors_first.png",
    "joint_errors_last.png",
    "torque_increments_last.png",
)

#: A figure to write: its file name and a function that draws it (None: nothing to draw).
Job = tuple[str, Callable[[], Any]]

#: The jobs of the running `render()`, for its forked workers.
_PENDING: list[Job] = []
#: One parallel `render()` at a time may own `_PENDING`.
_PENDING_LOCK = threading.Lock()


def _ignore_interrupts() -> None:
    """Worker initialiser: Ctrl-C is the parent's to handle (it stops the pool)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _save_pending(index: int, out: str, dpi: int) -> str | None:
    """In a worker: `_save_one()` of job ``index`` of `_PENDING`."""
    return _save_one(_PENDING[index], out, dpi)


def _save_one(job: Job, out: str, dpi: int) -> str | None:
    """Draw the figure of ``job`` and write it into ``out``; None if there was nothing to draw."""
    filename, make = job
    fig = make()
    if fig is None:
        return None
    import io

    from ._files import write_atomic

    path = Path(out) / filename
    data = io.BytesIO()  # then one atomic write: a killed or failed save leaves the old figure
    fig.savefig(data, dpi=dpi, format=path.suffix.lstrip(".") or "png")
    write_atomic(path, data.getvalue())
    return str(path)


def _default_processes() -> int:
    import os

    return os.cpu_count() or 1


def render(
    jobs: Sequence[Job], out: Path, dpi: int, processes: int | None = None, first: Sequence[str] = ()
) -> list[Path]:
    """Write the figures of ``jobs`` into ``out``; the paths written, in the order of ``jobs``.

    Up to ``processes`` (default: the number of CPUs) forked workers draw at once, the jobs
    whose file name contains one of ``first`` started first (the slow ones). Where ``fork`` is
    unavailable, or with ``processes=1``, they are drawn one after the other in this process;
    the files are the same either way."""
    import multiprocessing

    jobs = list(jobs)
    workers = min(processes or _default_processes(), len(jobs))
    if workers > 1 and "fork" in multiprocessing.get_all_start_methods():
        from concurrent.futures import ProcessPoolExecutor

        # A stable sort keeps the rest in order.
        order = sorted(range(len(jobs)), key=lambda i: not any(s in jobs[i][0] for s in first))
        context = multiprocessing.get_context("fork")
        with _PENDING_LOCK:
            _PENDING[:] = jobs
            try:
                with ProcessPoolExecutor(workers, mp_context=context, initializer=_ignore_interrupts) as pool:
                    futures = {i: pool.submit(_save_pending, i, str(out), dpi) for i in order}
                    try:
                        done = [futures[i].result() for i in range(len(jobs))]
                    except BaseException:
                        pool.shutdown(wait=True, cancel_futures=True)
                        raise
            finally:
                _PENDING.clear()
    else:
        done = [_save_one(job, str(out), dpi) for job in jobs]
    return [Path(p) for p in done if p is not None]
