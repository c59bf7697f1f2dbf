"""The output layer: every file cram writes or reads back, and every line it prints.

- **Files** are written atomically by one writer (`write_atomic()`, the core's): a short
  temporary file beside the target, created with the process umask (like any file a program
  writes: 0644 under the usual umask 022), fsynced, renamed over the target. A crash, a kill
  or a full disk leaves the old file or the new one, never a torn one, and the temporary
  files a killed writer left for a path are removed by the next write to it. Errors are
  ``OSError`` naming the target.
- **Files read back** (``.npz`` results, config and sweep files) go through
  `load_npz()` and `read_text()`: a torn, truncated or foreign file is a
  `CorruptFileError` naming it (never a bare ``BadZipFile``), and a text file longer
  than `MAX_TEXT_BYTES` is refused before it is read (``/dev/zero`` included).
- **Streams**: `usable_stream()` gives a stream that can always be written to, whatever
  the process was started with (a closed ``stderr`` is a ``None`` in Python, a terminal that
  cannot encode ``≤`` an ``UnicodeEncodeError``); `printable()` escapes the control
  characters of a user's text (names, paths) before it is printed.
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any, TextIO

from . import _cram
from .errors import CramError

#: Longest text file (an experiment or sweep file) cram reads: 64 MiB.
MAX_TEXT_BYTES = 64 << 20


class CorruptFileError(CramError, ValueError):
    """A file cram wrote earlier is torn, truncated, damaged or not cram's; the message names
    it."""


def write_atomic(path: str | os.PathLike[str], data: bytes, *, durable: bool = True) -> Path:
    """Write ``data`` to ``path`` atomically (see the module's notes). ``durable=False``
    skips the fsync, for files every run makes again (still atomic). Returns the path."""
    path = Path(path)
    _cram.write_atomic(os.fspath(path), bytes(data), durable)
    return path


def write_text(path: str | os.PathLike[str], text: str, *, durable: bool = True) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return write_atomic(path, text.encode("utf-8"), durable=durable)


@contextlib.contextmanager
def open_atomic(path: str | os.PathLike[str], *, durable: bool = True) -> Iterator[IO[bytes]]:
    """A binary file to write into (``np.savez`` and the like); on a clean exit its bytes
    replace ``path`` atomically, on an exception nothing is written."""
    buffer = io.BytesIO()
    yield buffer
    write_atomic(path, buffer.getvalue(), durable=durable)


def load_npz(path: str | os.PathLike[str], what: str = "results file") -> dict[str, Any]:
    """Every array of the ``.npz`` file at ``path``; a file that cannot be decoded whole (torn,
    bit-flipped, not a zip, a missing or mangled entry) is a `CorruptFileError` naming
    it. A missing file is ``FileNotFoundError``."""
    import numpy as np

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(2, f"no {what} here", os.fspath(path))
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except MemoryError:
        raise
    except Exception as e:  # zipfile.BadZipFile, zlib.error, ValueError, EOFError, OSError …
        raise CorruptFileError(
            f"{path}: not a readable {what} (torn or damaged: {type(e).__name__}: {e})"
        ) from None


def read_text(path: str | os.PathLike[str], what: str = "file", limit: int = MAX_TEXT_BYTES) -> str:
    """The UTF-8 text of ``path``, read at most ``limit`` bytes far: a longer file (or an
    endless one such as ``/dev/zero``) is refused naming it, as is text that is not UTF-8
    (with its line)."""
    from .errors import ConfigError

    path = Path(path)
    with open(path, "rb") as f:
        data = f.read(limit + 1)
    if len(data) > limit:
        raise ConfigError(
            f"{path}: the {what} is longer than {limit >> 20} MiB; cram reads no larger {what}s"
        )
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data[: e.start].count(b"\n") + 1
        raise ConfigError(f"{path}: line {line}: not UTF-8 text (byte {e.start}: {e.reason})") from None


# -- streams ---------------------------------------------------------------------------------
class _Sink(io.TextIOBase):
    """Where the text for a closed stream goes: nowhere."""

    def writable(self) -> bool:
        return True

    def write(self, s: str) -> int:
        return len(s)


def usable_stream(stream: TextIO | None = None, *, default: str = "stderr") -> TextIO:
    """``stream``, or ``sys.stderr`` (``default="stdout"``: ``sys.stdout``), or a sink that
    drops the text when that stream was closed when the process started."""
    s = stream if stream is not None else getattr(sys, default)
    if s is None or getattr(s, "closed", False):
        return _Sink()  # type: ignore[return-value]
    return s


def repair_streams() -> None:
    """Make ``sys.stdout`` and ``sys.stderr`` always writable, for the command line: a stream
    closed at start (``2>&-``) becomes a sink, and characters the stream's encoding cannot
    hold (``PYTHONIOENCODING=ascii``) are written as escapes instead of raising."""
    for name in ("stdout", "stderr"):
        s = getattr(sys, name)
        if s is None or getattr(s, "closed", False):
            setattr(sys, name, _Sink())
            continue
        reconfigure = getattr(s, "reconfigure", None)
        if reconfigure is not None:
            with contextlib.suppress(Exception):
                reconfigure(errors="backslashreplace")


def printable(text: object) -> str:
    """``text`` with its control characters (ESC, CR, LF, …) escaped, for printing a user's
    names and values on one line."""
    s = str(text)
    if s.isprintable():
        return s
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in s)


__all__ = [
    "write_atomic",
    "write_text",
    "open_atomic",
    "load_npz",
    "read_text",
    "CorruptFileError",
    "MAX_TEXT_BYTES",
    "usable_stream",
    "repair_streams",
    "printable",
]
