"""Progress bars of trial runs and sweeps, drawn by tqdm: a bar redrawn in place on a terminal,
a widget in a Jupyter notebook (`tqdm.auto`).

``enabled=None`` shows the bars only where someone watches them: on a terminal or in a
notebook, not when stderr is a log file or a pipe. ``enabled=True`` shows them anywhere (each
update then rewrites the line, at most every 5 s when the stream is not a terminal)."""

from __future__ import annotations

import os
import sys
import threading
from typing import Any, TextIO

from tqdm import std as _tqdm_std

from ._files import printable, usable_stream

#: Seconds between two redraws of a bar on a terminal, and on any other stream.
REDRAW_TERMINAL = 0.1
REDRAW_STREAM = 5.0


def in_notebook() -> bool:
    """Whether this runs in a Jupyter kernel (where `tqdm.auto` draws widgets)."""
    ipython = sys.modules.get("IPython")
    shell = ipython.get_ipython() if ipython is not None else None  # type: ignore[attr-defined]
    return shell is not None and "IPKernelApp" in getattr(shell, "config", {})


def _is_terminal(stream: Any) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False


def _columns(stream: Any) -> int:
    try:
        return os.get_terminal_size(stream.fileno()).columns
    except (AttributeError, ValueError, OSError):
        return 0


def _bar(stream: TextIO | None, enabled: bool | None, **kwargs: Any) -> Any:
    """A tqdm bar on ``stream`` (stderr by default): a notebook widget in Jupyter when no
    stream is given, a text bar elsewhere; disabled (it draws nothing) when ``enabled`` is
    False, or None and nobody watches."""
    fp = usable_stream(stream)
    terminal = _is_terminal(fp)
    notebook = stream is None and in_notebook()
    show = enabled if enabled is not None else (terminal or notebook)
    kwargs.setdefault("mininterval", REDRAW_TERMINAL if terminal or notebook else REDRAW_STREAM)
    kwargs.update(file=fp, disable=not show, dynamic_ncols=terminal and _columns(fp) > 0)
    if terminal and not kwargs["dynamic_ncols"]:  # a terminal that reports no size
        kwargs.setdefault("ncols", 80)
        kwargs.setdefault("nrows", 24)
    if show and notebook:
        try:
            from tqdm.auto import tqdm as auto

            return auto(**kwargs)
        except ImportError:  # a notebook without ipywidgets: the text bar
            pass
    return _tqdm_std.tqdm(**kwargs)


def _millimetres(value: float) -> str:
    return f"rms tip error {value * 1e3:.3g} mm"


class Progress:
    """Progress of several named jobs (trial runs), one bar each: trials done of the total,
    the last trial's rms tip error, and why a job stopped early."""

    def __init__(
        self,
        totals: dict[str, int],
        stream: TextIO | None = None,
        enabled: bool | None = True,
        initial: dict[str, int] | None = None,
    ) -> None:
        """``totals``: each job's name and number of trials; ``initial``: trials a job had run
        before (left out of its rate); ``enabled``: see the module's doc."""
        self.totals = dict(totals)
        self.done = {name: (initial or {}).get(name, 0) for name in totals}
        self.stopped: dict[str, str] = {}
        self._lock = threading.Lock()
        self.bars = {
            name: _bar(
                stream,
                enabled,
                total=total,
                initial=self.done[name],
                desc=printable(name),
                unit="trial",
                position=i,
            )
            for i, (name, total) in enumerate(self.totals.items())
        }
        self._closed = False

    def update(self, name: str, done: int, value: float | None = None) -> None:
        """Job ``name`` has run ``done`` trials, the last with rms tip error ``value`` (m)."""
        with self._lock:
            self.done[name] = done
            bar = self.bars.get(name)
            if bar is None:
                return
            if value is not None and name not in self.stopped:
                bar.set_postfix_str(_millimetres(value), refresh=False)
            bar.update(done - bar.n)

    def stop(self, name: str, reason: str) -> None:
        """Mark the job ``name`` as ended before its total (``reason``: "trial 3 diverged"),
        shown on its bar from now on."""
        with self._lock:
            self.stopped[name] = reason
            bar = self.bars.get(name)
            if bar is not None:
                bar.set_postfix_str(f"stopped: {printable(reason)}", refresh=False)

    def close(self) -> None:
        """Draw every bar's last state and leave it on the screen."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            for bar in self.bars.values():
                bar.close()


class SweepProgress:
    """One bar over the points of a sweep: done (of all, counting those a rerun found
    finished), running and failed; the rate and the time left count only this run's points."""

    def __init__(
        self, total: int, done: int = 0, stream: TextIO | None = None, enabled: bool | None = True
    ) -> None:
        self.total = total
        self.running = 0
        self.failed = 0
        # smoothing 0: the rate is the run's average (points take very different times)
        self.bar = _bar(stream, enabled, total=total, initial=done, desc="points", unit="point", smoothing=0)

    @property
    def done(self) -> int:
        return int(self.bar.n)

    def _postfix(self) -> str:
        return f"{self.running} running, {self.failed} failed"

    def update(self, done: int, running: int, failed: int) -> None:
        self.running, self.failed = running, failed
        self.bar.set_postfix_str(self._postfix(), refresh=False)
        self.bar.update(done - self.bar.n)

    def line(self) -> str:
        """The bar's text as it stands."""
        return str(self.bar)

    def close(self) -> None:
        self.running = 0
        self.bar.set_postfix_str(self._postfix(), refresh=False)
        self.bar.close()
