"""A dependency-free progress display for trial runs: one line on a terminal, updated in
place; plain lines every few seconds when stderr is not a terminal."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any, TextIO

from ._files import usable_stream


def _show(stream: Any, tty: bool, text: Callable[[], str], force: bool, last: float) -> float:
    """Write a status line: rewritten in place on a terminal at most every 0.1 s, appended
    elsewhere at most every 5 s (``force`` writes now). Returns when a line was last written."""
    now = time.perf_counter()
    if tty:
        if force or now - last > 0.1:
            stream.write("\r" + text()[:200] + "\x1b[K")
            stream.flush()
            return now
    elif force or now - last > 5.0:
        stream.write(text() + "\n")
        stream.flush()
        return now
    return last


class Progress:
    """Progress of several named jobs, each with a total, shown on one line."""

    def __init__(self, totals: dict[str, int], stream: TextIO | None = None, enabled: bool = True):
        self.totals = dict(totals)
        self.done = {name: 0 for name in totals}
        self.last_value: dict[str, float] = {}
        self.stopped: dict[str, str] = {}
        self.stream = usable_stream(stream)
        self.enabled = enabled
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.started = time.perf_counter()
        self._last_print = 0.0
        self._lock = threading.Lock()

    def update(self, name: str, done: int, value: float | None = None) -> None:
        with self._lock:
            self.done[name] = done
            if value is not None:
                self.last_value[name] = value
            self._render(force=False)

    def stop(self, name: str, reason: str) -> None:
        """Mark the job ``name`` as ended before its total (``reason``: "trial 3 diverged"),
        shown on the line from now on."""
        with self._lock:
            self.stopped[name] = reason
            self._render(force=False)

    def _line(self) -> str:
        parts = []
        for name, total in self.totals.items():
            d = self.done[name]
            v = self.last_value.get(name)
            err = f" {v * 1e3:.3g}mm" if v is not None else ""
            stopped = f" stopped: {self.stopped[name]}" if name in self.stopped else ""
            parts.append(f"{name} {d}/{total}{err}{stopped}")
        return f"[{time.perf_counter() - self.started:6.1f}s] " + " | ".join(parts)

    def _render(self, force: bool) -> None:
        if self.enabled:
            self._last_print = _show(self.stream, self.tty, self._line, force, self._last_print)

    def close(self) -> None:
        with self._lock:
            self._render(force=True)
            if self.enabled and self.tty:
                self.stream.write("\n")
                self.stream.flush()


class SweepProgress:
    """One bar over the points of a sweep: done (of all, counting those a rerun found
    finished), running, failed, elapsed and estimated remaining time. On a terminal it is
    redrawn in place; otherwise a plain line every few seconds."""

    WIDTH = 24

    def __init__(self, total: int, done: int = 0, stream: TextIO | None = None, enabled: bool = True):
        self.total = total
        self.done = done
        self.skipped = done  # finished before this run: left out of the rate
        self.running = 0
        self.failed = 0
        self.stream = usable_stream(stream)
        self.enabled = enabled
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.started = time.perf_counter()
        self._last_print = 0.0

    def update(self, done: int, running: int, failed: int) -> None:
        self.done, self.running, self.failed = done, running, failed
        self._render(force=False)

    def eta(self) -> float | None:
        """Seconds left at this run's rate so far, or None before its first point."""
        finished = self.done - self.skipped
        if finished <= 0:
            return None
        return (time.perf_counter() - self.started) / finished * (self.total - self.done)

    def line(self) -> str:
        filled = round(self.WIDTH * self.done / self.total) if self.total else self.WIDTH
        bar = "#" * filled + "-" * (self.WIDTH - filled)
        eta = self.eta()
        left = "?" if eta is None else _duration(eta)
        return (
            f"[{_duration(time.perf_counter() - self.started):>7}] points [{bar}] {self.done}/{self.total} "
            f"done, {self.running} running, {self.failed} failed, ETA {left}"
        )

    def _render(self, force: bool) -> None:
        if self.enabled:
            self._last_print = _show(self.stream, self.tty, self.line, force, self._last_print)

    def close(self) -> None:
        self.running = 0
        self._render(force=True)
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()


def _duration(seconds: float) -> str:
    """``42.0s``, ``3m05s`` or ``2h01m``."""
    if seconds < 60:
        return f"{seconds:.1f}s"
    minutes, secs = divmod(int(round(seconds)), 60)
    if minutes < 60:
        return f"{minutes}m{secs:02d}s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours}h{minutes:02d}m"
