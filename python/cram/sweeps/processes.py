"""Local worker processes for sweeps: a pool that survives its workers (`LocalPool`: a dead
worker fails the one call it ran, `WorkerDied`, and is replaced), and the check that a script
starting spawned workers does so under its main guard."""

from __future__ import annotations

import ast
import collections
import multiprocessing
import sys
import threading
from collections.abc import Callable
from concurrent.futures import Executor, Future
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any


def _is_main_guard(node: ast.AST) -> bool:
    """Whether ``node`` is ``if __name__ == "__main__":`` (either way round)."""
    if not (isinstance(node, ast.If) and isinstance(node.test, ast.Compare)):
        return False
    test = node.test
    if len(test.ops) != 1 or not isinstance(test.ops[0], ast.Eq):
        return False
    sides = [test.left, test.comparators[0]]
    names = [s.id for s in sides if isinstance(s, ast.Name)]
    texts = [s.value for s in sides if isinstance(s, ast.Constant)]
    return names == ["__name__"] and texts == ["__main__"]


def unguarded_main_line() -> tuple[str, int] | None:
    """Where the main script calls into this sweep from its top level outside an
    ``if __name__ == "__main__":`` block, as (file, line); None when the call is guarded, or
    when the main module is no file (``python -c``, a notebook, an interactive session).

    Local worker processes are spawned: each imports the main script afresh, so an unguarded
    call would start a sweep again in every worker, which multiprocessing refuses."""
    main = sys.modules.get("__main__")
    spec = getattr(main, "__spec__", None)
    if spec is not None and (spec.name == "__main__" or spec.name.endswith(".__main__")):
        return None  # `python -m package`: spawned processes do not run a package's __main__
    path = getattr(main, "__file__", None)
    frame: FrameType | None = sys._getframe(1)
    top = None
    while frame is not None:
        if frame.f_code.co_name == "<module>" and frame.f_globals is getattr(main, "__dict__", None):
            top = frame
        frame = frame.f_back
    if not path or top is None:
        return None
    try:
        tree = ast.parse(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, SyntaxError, ValueError):
        return None
    line = top.f_lineno
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.If)
            and _is_main_guard(node)
            and node.body[0].lineno <= line <= (node.end_lineno or line)
        ):
            return None
    return str(path), line


def check_main_guard(what: str) -> None:
    """Stop with one line (``SystemExit``, status 1) when ``what`` would spawn worker
    processes from the unguarded top level of the main script (`unguarded_main_line()`)."""
    where = unguarded_main_line()
    if where is not None:
        raise SystemExit(
            f"cram: {where[0]}, line {where[1]}: {what} starts worker processes, which re-run this script; "
            f'put the code that starts it under `if __name__ == "__main__":`'
        )


class WorkerDied(RuntimeError):
    """The process running a call died before it answered (killed, out of memory, aborted)."""


def _serve(conn: Any, initializer: Callable[..., Any] | None, initargs: tuple[Any, ...]) -> None:
    """A `LocalPool` worker: run the calls that come down ``conn`` one at a time and
    send back ``(True, result)`` or ``(False, exception)``, until ``None`` arrives."""
    if initializer is not None:
        initializer(*initargs)
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        fn, args, kwargs = task
        try:
            answer: tuple[bool, Any] = (True, fn(*args, **kwargs))
        except BaseException as e:  # the call's error goes back to its future
            answer = (False, e)
        try:
            conn.send(answer)
        except Exception as e:  # an unpicklable result or error: say so instead
            conn.send(
                (False, RuntimeError(f"the call's answer cannot be sent back: {type(e).__name__}: {e}"))
            )


class LocalPool(Executor):
    """A pool of local worker processes (spawned) that survives its workers.

    Each worker runs one call at a time, so the pool knows which call a worker was running:
    a worker that dies (SIGKILL, the kernel's OOM killer, an abort) fails that call alone,
    with `WorkerDied`, and is replaced; every other call runs on. (The standard
    `concurrent.futures.ProcessPoolExecutor` instead breaks as a whole: every pending
    call fails with ``BrokenProcessPool`` and it takes no more.)"""

    def __init__(
        self,
        max_workers: int,
        *,
        initializer: Callable[..., Any] | None = None,
        initargs: tuple[Any, ...] = (),
    ):
        self._max_workers = max(1, int(max_workers))
        self._context = multiprocessing.get_context("spawn")
        self._initializer, self._initargs = initializer, initargs
        self._lock = threading.Lock()
        self._queue: collections.deque[tuple[Future, Callable[..., Any], tuple, dict]] = collections.deque()
        self._workers: list[_Worker] = []
        self._closing = False
        #: Calls whose worker died while running them.
        self.lost = 0
        self._wake_r, self._wake_w = self._context.Pipe(duplex=False)
        self._thread = threading.Thread(target=self._manage, name="cram-local-pool", daemon=True)
        self._thread.start()

    # -- Executor --------------------------------------------------------------------------
    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        future: Future = Future()
        with self._lock:
            if self._closing:
                raise RuntimeError("cannot submit to a LocalPool after shutdown")
            self._queue.append((future, fn, args, kwargs))
        self._wake()
        return future

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        with self._lock:
            self._closing = True
            if cancel_futures:
                while self._queue:
                    self._queue.popleft()[0].cancel()
        self._wake()
        if wait:
            self._thread.join()

    def terminate(self) -> None:
        """Stop now: cancel the queued calls and end the workers (their calls fail)."""
        self.shutdown(wait=False, cancel_futures=True)
        with self._lock:
            workers = list(self._workers)
        for w in workers:
            w.process.terminate()
        for w in workers:
            w.process.join(5)
        self._thread.join(10)

    @property
    def pids(self) -> list[int]:
        """Process ids of the live workers (for tests and monitoring)."""
        with self._lock:
            return [w.process.pid for w in self._workers if w.process.pid is not None]

    @property
    def running_pids(self) -> list[int]:
        """Process ids of the workers running a call now."""
        with self._lock:
            return [w.process.pid for w in self._workers if w.future is not None and w.process.pid]

    # -- the manager thread ----------------------------------------------------------------
    def _wake(self) -> None:
        try:
            self._wake_w.send_bytes(b"!")
        except OSError:  # closing: the manager is gone
            pass

    def _spawn(self) -> _Worker:
        mine, theirs = self._context.Pipe()
        process = self._context.Process(
            target=_serve, args=(theirs, self._initializer, self._initargs), daemon=True
        )
        process.start()
        theirs.close()
        return _Worker(process, mine)

    def _manage(self) -> None:
        from multiprocessing.connection import wait

        try:
            while True:
                with self._lock:
                    closing, queued = self._closing, bool(self._queue)
                    busy = [w for w in self._workers if w.future is not None]
                if closing and not queued and not busy:
                    break
                self._dispatch()
                with self._lock:
                    workers = list(self._workers)
                waitables: list[Any] = [self._wake_r]
                for w in workers:
                    waitables += [w.conn, w.process.sentinel]
                for ready in wait(waitables, timeout=1.0):
                    if ready is self._wake_r:
                        while self._wake_r.poll():
                            self._wake_r.recv_bytes()
                for w in workers:
                    self._collect(w)
        except BaseException as e:  # the pool itself broke (a bug, a failed spawn): fail every call
            with self._lock:
                self._closing = True
                waiting = [item[0] for item in self._queue]
                self._queue.clear()
            for future in waiting:
                if future.set_running_or_notify_cancel():
                    future.set_exception(RuntimeError(f"the local pool stopped: {type(e).__name__}: {e}"))
            raise
        finally:
            self._stop_workers()

    def _dispatch(self) -> None:
        """Give queued calls to idle workers, starting workers up to ``max_workers``."""
        while True:
            with self._lock:
                if not self._queue:
                    return
                idle = next((w for w in self._workers if w.future is None), None)
                if idle is None and len(self._workers) >= self._max_workers:
                    return
                future, fn, args, kwargs = self._queue.popleft()
            if not future.set_running_or_notify_cancel():
                continue  # cancelled while queued
            if idle is None:
                idle = self._spawn()
                with self._lock:
                    self._workers.append(idle)
            try:
                idle.conn.send((fn, args, kwargs))
            except Exception as e:  # unpicklable arguments, or the worker already gone
                future.set_exception(e)
                continue
            idle.future = future

    def _collect(self, w: _Worker) -> None:
        """The answer of worker ``w`` if it has one; a dead worker's call fails and the
        worker is dropped (a new one starts when a call needs it)."""
        answer: tuple[bool, Any] | None = None
        try:
            if w.conn.poll():
                answer = w.conn.recv()
        except (EOFError, OSError):
            answer = None
        if answer is not None:
            future, w.future = w.future, None
            if future is not None:
                ok, value = answer
                if ok:
                    future.set_result(value)
                else:
                    future.set_exception(value)
            return
        if w.process.is_alive():
            return
        w.process.join()
        future, w.future = w.future, None
        if future is not None:
            code = w.process.exitcode
            how = (
                f"was killed by signal {-code}"
                if code is not None and code < 0
                else f"exited with code {code}"
            )
            self.lost += 1
            future.set_exception(WorkerDied(f"worker process {w.process.pid} {how} while running this point"))
        w.conn.close()
        with self._lock:
            self._workers.remove(w)

    def _stop_workers(self) -> None:
        with self._lock:
            workers, self._workers = list(self._workers), []
        for w in workers:
            try:
                w.conn.send(None)
            except OSError:
                pass
        for w in workers:
            w.process.join(5)
            if w.process.is_alive():
                w.process.terminate()
                w.process.join(5)
            if w.future is not None:
                w.future.set_exception(WorkerDied(f"worker process {w.process.pid} was stopped"))
            w.conn.close()


@dataclass
class _Worker:
    process: Any
    conn: Any
    future: Future | None = None


__all__ = ["LocalPool", "WorkerDied", "check_main_guard", "unguarded_main_line"]
