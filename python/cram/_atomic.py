"""Atomic file writes: a reader (or a rerun after a crash) sees the old file or the new one,
never a torn one.

The data goes to a temporary file in the destination's folder (so the rename stays on one
file system), is flushed and fsynced, then renamed over the destination with
`os.replace()`. A crash or SIGKILL at any moment leaves the old file or the new one, and
the fsync makes sure a file that appeared holds its data. (The folder is not fsynced: after
a power cut a rename may be lost, which costs a redo, never a torn file; it would double the
cost of a small write, ~4 ms here.)
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO


@contextlib.contextmanager
def atomic_open(path: str | Path, durable: bool = True) -> Iterator[IO[bytes]]:
    """Open ``path`` for writing bytes so that it appears whole or not at all: write into
    the yielded file; on a clean exit it replaces ``path``, on an exception it is removed.
    ``durable=False`` skips the fsync, for files that can be made again (still atomic)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            yield f
            f.flush()
            if durable:
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def atomic_write_bytes(path: str | Path, data: bytes, durable: bool = True) -> Path:
    """Write ``data`` to ``path`` atomically."""
    with atomic_open(path, durable) as f:
        f.write(data)
    return Path(path)


def atomic_write_text(path: str | Path, text: str, durable: bool = True) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"), durable)


__all__ = ["atomic_open", "atomic_write_bytes", "atomic_write_text"]
