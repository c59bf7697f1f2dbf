"""What runs on a worker: one sweep point, from its config to a plain record.

This module imports nothing heavy, so a Dask or Ray worker (or a spawned process) that
unpickles `run_point()` loads only cram itself.
"""

from __future__ import annotations

import os
import signal
import socket
import threading
import time
from typing import Any

#: A point's status: every trial completed, one diverged or failed (the run stops there), or
#: stopped before its last trial (never written as a result).
POINT_STATUSES = ("completed", "diverged", "failed", "interrupted")


def run_point(config: dict[str, Any]) -> dict[str, Any]:
    """Run one experiment config for its ``trials`` (exactly what ``cram run`` does with it)
    and return a plain record: ``status``, ``message``, per-trial ``metrics``,
    ``trial_status`` and ``trial_messages``, ``elapsed_s`` and ``worker``. An error inside
    the point becomes a ``"failed"`` record naming it, so one bad point never stops the
    others."""
    from .. import __version__
    from ..learner import Learner

    started = time.perf_counter()
    record: dict[str, Any] = {
        "worker": f"{socket.gethostname()}:{os.getpid()}",
        "cram_version": __version__,
    }
    try:
        learner = Learner.from_config(config)
        results = learner.run(int(config["trials"]), keep=())
    except Exception as e:  # the point's own failure: recorded, the sweep goes on
        record.update(
            status="failed",
            message=f"{type(e).__name__}: {e}",
            metrics={},
            trial_status=[],
            trial_messages=[],
        )
    else:
        bad = [
            (k, s, m) for k, (s, m) in enumerate(zip(results.status, results.messages), 1) if s != "completed"
        ]
        if bad:
            k, status, message = bad[0]
            record.update(status=status, message=f"trial {k}: {message or status}")
        elif results.interrupted or results.trials < int(config["trials"]):
            record.update(status="interrupted", message=f"stopped after trial {results.trials}")
        else:
            record.update(status="completed", message=None)
        record.update(
            metrics=dict(results.metrics),
            trial_status=list(results.status),
            trial_messages=list(results.messages),
        )
    record["elapsed_s"] = time.perf_counter() - started
    return record


# -- local worker processes ------------------------------------------------------------------
def init_local_worker(parent_pid: int) -> None:
    """Initialiser of the local process pool's workers: Ctrl-C is the parent's to handle
    (it stops the sweep and ends the workers), and a worker whose parent died (SIGKILL)
    exits instead of lingering as an orphan."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_exit_with_parent, args=(parent_pid,), daemon=True).start()


def _exit_with_parent(parent_pid: int) -> None:
    while True:
        time.sleep(0.25)
        if os.getppid() != parent_pid:
            os._exit(1)


__all__ = ["run_point", "init_local_worker", "POINT_STATUSES"]
