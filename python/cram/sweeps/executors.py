"""Where sweep points run: local processes, a Dask cluster or a Ray cluster.

Every backend is used through `concurrent.futures.Executor` (``submit`` returning a
`concurrent.futures.Future`), so [`cram.sweep()`][cram.sweep] takes any executor a user brings:
a `ProcessPoolExecutor`, a Dask client's ``get_executor()``, or
[`RayExecutor`][cram.sweeps.RayExecutor] here. Dask and Ray are imported only when asked for (``pip install
'cram-control[dask]'`` or ``'cram-control[ray]'``).
"""

from __future__ import annotations

import logging
import os
import threading
from collections.abc import Callable
from concurrent.futures import Executor, Future
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import CramError
from .processes import LocalPool, WorkerDied, check_main_guard
from .worker import init_local_worker

#: The executors ``cram sweep --executor`` knows.
EXECUTORS = ("local", "dask", "ray")


class ExecutorError(CramError):
    """An executor could not be started or reached (a missing extra, a bad address)."""


def _require(module: str, extra: str) -> Any:
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise ExecutorError(
            f"the {extra} executor needs {module!r}, which is not installed: "
            f"pip install 'cram-control[{extra}]'"
        ) from None


#: How long an executor's address may take to answer a connection, s.
CONNECT_TIMEOUT_S = 10.0


def _probe(address: str, what: str) -> None:
    """Raise `ExecutorError` at once unless something accepts a TCP connection at
    ``address`` (``host:port``, ``ray://host:port``, ``tcp://host:port``); names that are
    not a host and port (``auto``, a scheduler file) are left to the executor."""
    import socket
    from urllib.parse import urlsplit

    target = address if "://" in address else f"tcp://{address}"
    try:
        parts = urlsplit(target)
        host, port = parts.hostname, parts.port
    except ValueError:
        return
    if not host or port is None:
        return
    try:
        with socket.create_connection((host, port), timeout=CONNECT_TIMEOUT_S):
            pass
    except OSError as e:
        reason = e.strerror or type(e).__name__
        raise ExecutorError(
            f"cannot reach the {what} at {address}: {reason} (is it running, is the port right?)"
        ) from None


def check_address(kind: str, address: str | None) -> None:
    """Raise `ExecutorError` at once if ``address`` of a ``"dask"`` or ``"ray"``
    executor is a host and port where nothing listens (before any slow start-up)."""
    if address and kind in ("dask", "ray") and not address.endswith(".json"):
        _probe(address, "Ray cluster" if kind == "ray" else "Dask scheduler")


def _signal_handlers() -> dict[int, Any]:
    import signal

    if threading.current_thread() is not threading.main_thread():
        return {}
    return {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}


def _restore_signal_handlers(handlers: dict[int, Any]) -> None:
    import signal

    for signum, handler in handlers.items():
        if handler is not None and signal.getsignal(signum) is not handler:
            signal.signal(signum, handler)


def require_extra(kind: str) -> None:
    """Raise `ExecutorError` unless the package of executor ``kind`` is installed."""
    if kind == "dask":
        _require("distributed", "dask")
    elif kind == "ray":
        _require("ray", "ray")


class RayExecutor(Executor):
    """A `concurrent.futures.Executor` whose calls run as Ray tasks (one CPU each).

    Connects to the cluster at ``address`` (``"auto"``, ``"ray://host:10001"`` …), or starts
    a local Ray with ``num_cpus`` CPUs (all of them by default); a Ray already initialised
    in this process is used as it is. `shutdown()` stops only a Ray this object
    started."""

    def __init__(self, address: str | None = None, *, num_cpus: int | None = None, **init_kwargs: Any):
        ray = _require("ray", "ray")
        self._ray = ray
        self._started = False
        self._lock = threading.Lock()
        self._pending: dict[int, Any] = {}
        self._remotes: dict[Callable[..., Any], Any] = {}
        if not ray.is_initialized():
            # A local Ray sends no usage statistics unless the user asked for them.
            os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
            kwargs: dict[str, Any] = {
                "include_dashboard": False,
                "log_to_driver": False,
                "logging_level": logging.ERROR,
            }
            if address:
                kwargs["address"] = address
                _probe(address, "Ray cluster")  # ray.init waits for ever on a dead address
            elif num_cpus is not None:
                kwargs["num_cpus"] = int(num_cpus)
            kwargs.update(init_kwargs)
            # ray.init installs its own SIGTERM handler (exit without cleanup): keep the
            # caller's, so that a batch scheduler's SIGTERM stops a sweep as Ctrl-C does.
            handlers = _signal_handlers()
            try:
                ray.init(**kwargs)
            except Exception as e:
                where = f"the Ray cluster at {address}" if address else "a local Ray"
                raise ExecutorError(f"cannot start or reach {where}: {type(e).__name__}: {e}") from None
            finally:
                _restore_signal_handlers(handlers)
            self._started = True

    @property
    def workers(self) -> int:
        """CPUs of the cluster: how many tasks run at once."""
        return max(1, int(self._ray.cluster_resources().get("CPU", 1)))

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        with self._lock:
            remote = self._remotes.get(fn)
            if remote is None:
                remote = self._remotes[fn] = self._ray.remote(num_cpus=1)(fn)
            ref = remote.remote(*args, **kwargs)
            self._pending[id(ref)] = ref
        future: Future = ref.future()

        def forget(_: Future, key: int = id(ref)) -> None:
            with self._lock:
                self._pending.pop(key, None)

        future.add_done_callback(forget)
        return future

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        with self._lock:
            refs = list(self._pending.values())
        if cancel_futures or not wait:
            for ref in refs:
                try:
                    self._ray.cancel(ref, force=True)
                except Exception:  # already finished or gone: nothing to cancel
                    pass
        elif refs:
            self._ray.wait(refs, num_returns=len(refs))
        if self._started and self._ray.is_initialized():
            self._ray.shutdown()
            self._started = False


@dataclass
class Backend:
    """An executor with what the sweep needs to know of it: how many points run at once
    (``capacity()``, asked again as the sweep goes: a cluster's workers come and go), and
    how to end it (``close(abandon)``; ``abandon``: stop running points now, after Ctrl-C)."""

    executor: Executor
    capacity: Callable[[], int]
    close: Callable[[bool], None]
    label: str

    @property
    def workers(self) -> int:
        return max(1, int(self.capacity()))


def _dask_threads(client: Any) -> int:
    """Worker threads of a Dask cluster now (0 while none has joined yet)."""
    workers = client.scheduler_info().get("workers", {})
    return sum(int(w.get("nthreads", 1)) for w in workers.values())


def _local(jobs: int) -> Backend:
    check_main_guard("a sweep on local processes")
    # Spawned, not forked: a fork of a process that has threads (a user's, Dask's) can hang.
    pool = LocalPool(jobs, initializer=init_local_worker, initargs=(os.getpid(),))

    def close(abandon: bool) -> None:
        # Its workers ignore SIGINT (Ctrl-C is the sweep's): after one, end them here rather
        # than wait for their points.
        if abandon:
            pool.terminate()
        else:
            pool.shutdown(wait=True)

    return Backend(pool, lambda: jobs, close, f"local processes ({jobs})")


def _dask(address: str | None, jobs: int) -> Backend:
    distributed = _require("distributed", "dask")
    cluster = None
    try:
        if address and address.endswith(".json"):
            if not Path(address).is_file():
                raise ExecutorError(f"no Dask scheduler file {address}")
            client = distributed.Client(scheduler_file=address, timeout="20s")
        elif address:
            _probe(address, "Dask scheduler")
            client = distributed.Client(address, timeout="20s")
        else:
            check_main_guard("a sweep on a local Dask cluster")
            cluster = distributed.LocalCluster(
                n_workers=jobs,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                silence_logs=logging.ERROR,
            )
            client = distributed.Client(cluster)
    except ExecutorError:
        raise
    except Exception as e:
        where = f"the Dask scheduler at {address}" if address else "a local Dask cluster"
        raise ExecutorError(f"cannot start or reach {where}: {type(e).__name__}: {e}") from None
    executor = client.get_executor(pure=False)

    def close(abandon: bool) -> None:
        executor.shutdown(wait=not abandon)
        client.close()
        if cluster is not None:
            cluster.close()

    label = f"Dask at {address}" if address else f"a local Dask cluster ({jobs} worker processes)"
    return Backend(executor, lambda: _dask_threads(client), close, label)


def _ray(address: str | None, jobs: int) -> Backend:
    executor = RayExecutor(address, num_cpus=None if address else jobs)

    def close(abandon: bool) -> None:
        executor.shutdown(wait=not abandon, cancel_futures=abandon)

    label = f"Ray at {address}" if address else f"a local Ray ({jobs} CPUs)"
    return Backend(executor, lambda: executor.workers, close, label)


def make_backend(kind: str, *, jobs: int | None = None, address: str | None = None) -> Backend:
    """Start (or connect to) an executor by name: ``"local"``, ``"dask"`` or ``"ray"``.
    ``jobs`` is the number of local worker processes (default: the CPUs); ``address``
    names a running Dask scheduler or Ray cluster."""
    if kind not in EXECUTORS:
        raise ExecutorError(f"unknown executor {kind!r}: expected one of {', '.join(EXECUTORS)}")
    if address and kind == "local":
        raise ExecutorError("--address is for the dask and ray executors; local runs on this machine")
    jobs = jobs or max(1, os.cpu_count() or 1)
    if kind == "local":
        return _local(jobs)
    if kind == "dask":
        return _dask(address, jobs)
    return _ray(address, jobs)


def wrap_executor(executor: Executor, workers: int | None = None) -> Backend:
    """A user's executor: used as it is and left running (its owner shuts it down). How
    many points it runs at once is ``workers`` if given, else asked of it: a Dask client's
    executor counts its cluster's threads, [`RayExecutor`][cram.sweeps.RayExecutor] its CPUs, a pool its
    ``max_workers``; else the CPUs of this machine."""
    client = getattr(executor, "_client", None)  # distributed's ClientExecutor
    capacity: Callable[[], int]
    if workers is not None:
        capacity = lambda: int(workers)  # noqa: E731
    elif client is not None and hasattr(client, "scheduler_info"):
        capacity = lambda: _dask_threads(client)  # noqa: E731
    elif isinstance(executor, RayExecutor):
        capacity = lambda: executor.workers  # noqa: E731
    else:
        fixed = getattr(executor, "_max_workers", None) or max(1, os.cpu_count() or 1)
        capacity = lambda: int(fixed)  # noqa: E731

    def close(abandon: bool) -> None:
        # The sweep cancels the futures it submitted; the executor itself is its owner's.
        return None

    return Backend(executor, capacity, close, type(executor).__name__)


__all__ = [
    "LocalPool",
    "WorkerDied",
    "RayExecutor",
    "ExecutorError",
    "EXECUTORS",
    "Backend",
    "make_backend",
    "wrap_executor",
    "check_main_guard",
]
