"""A sweep's files, and its results as arrays.

The folder of a sweep:

```python
base.toml            the base experiment, every default filled in
points/KEY.toml      each point's experiment: `cram run points/KEY.toml` repeats it alone
points/KEY.npz       each finished point's result, written atomically as it finishes
sweep.csv            one row per point: the axis values, status, every metric at trials
                     1, 10 and the last (units in the column names)
sweep.npz            every point's per-trial metrics, padded to the longest run
```

``KEY`` is a hash of the point's complete config, so a rerun finds the points already done
even when the sweep file changed around them.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import _cram
from .._files import CorruptFileError, load_npz, open_atomic, write_text
from ..results import COUNT_METRICS, METRICS, UNITS
from .spec import Point, Sweep, value_text

#: Integer metrics (counts): padded with -1 (not NaN) past a point's last trial.
INT_METRICS = COUNT_METRICS
#: The trials of sweep.csv: first, tenth and last.
TABLE_TRIALS: tuple[int | str, ...] = (1, 10, "last")
#: Statuses of a point in the table: the worker's, or not run yet.
PENDING = "pending"
#: Version of the point-file layout, stored in each file.
POINT_FORMAT = 1


def trial_label(trial: int | str) -> str:
    return "last" if trial in ("last", -1) else str(int(trial))


def metric_column(metric: str, trial: int | str) -> str:
    """The sweep.csv column of ``metric`` at ``trial``: ``rms_tip_error@1 [m]``."""
    unit = UNITS.get(metric, "")
    return f"{metric}@{trial_label(trial)}" + (f" [{unit}]" if unit else "")


# -- point files -----------------------------------------------------------------------------
def points_folder(out: Path) -> Path:
    return out / "points"


def write_point_config(out: Path, point: Point) -> Path:
    """``points/KEY.toml``, unless it is there already with the same text."""
    path = points_folder(out) / f"{point.key}.toml"
    text = point.config_toml()
    if not (path.is_file() and path.read_text(encoding="utf-8") == text):
        write_text(path, text, durable=False)  # made again by every run: no fsync
    return path


def write_point_result(out: Path, point: Point, record: Mapping[str, Any]) -> Path:
    """``points/KEY.npz``, written atomically (temporary file, fsync, rename)."""
    arrays: dict[str, Any] = {
        "format": np.array(POINT_FORMAT),
        "config_toml": np.array(point.config_toml()),
        "status": np.array(record["status"]),
        "message": np.array(record.get("message") or ""),
        "trial_status": np.array(list(record.get("trial_status", [])), dtype=str),
        "trial_messages": np.array([m or "" for m in record.get("trial_messages", [])], dtype=str),
        "elapsed_s": np.array(float(record.get("elapsed_s", float("nan")))),
        "worker": np.array(str(record.get("worker", ""))),
        "cram_version": np.array(str(record.get("cram_version", ""))),
    }
    metrics = record.get("metrics") or {}
    for m in METRICS:
        dtype = np.int64 if m in INT_METRICS else np.float64
        arrays[f"metric/{m}"] = np.asarray(metrics.get(m, []), dtype=dtype)
    path = points_folder(out) / f"{point.key}.npz"
    with open_atomic(path) as f:
        np.savez_compressed(f, **arrays)
    return path


def read_point_result(out: Path, point: Point) -> dict[str, Any] | None:
    """The record of a finished point, or None when it has no (readable, matching) file."""
    path = points_folder(out) / f"{point.key}.npz"
    if not path.is_file():
        return None
    try:
        files = load_npz(path, "point result")
        if str(files["config_toml"]) != point.config_toml():
            return None  # a hash collision or a hand-edited file: run the point again
        messages = [str(m) or None for m in files["trial_messages"]]
        return {
            "status": str(files["status"]),
            "message": str(files["message"]) or None,
            "metrics": {m: files[f"metric/{m}"] for m in METRICS},
            "trial_status": [str(s) for s in files["trial_status"]],
            "trial_messages": messages,
            "elapsed_s": float(files["elapsed_s"]),
            "worker": str(files["worker"]),
            "cram_version": str(files["cram_version"]),
        }
    except (CorruptFileError, OSError, ValueError, KeyError):
        return None  # torn or foreign: treated as not done (atomic writes make this rare)


# -- results ---------------------------------------------------------------------------------
def _axis_array(values: Sequence[Any]) -> np.ndarray:
    """Axis values as an array: numbers stay numbers, anything else is JSON text."""
    if all(isinstance(v, bool) for v in values):
        return np.array(values, dtype=bool)
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return np.array(values, dtype=np.int64)
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return np.array(values, dtype=np.float64)
    return np.array([v if isinstance(v, str) else json.dumps(v, sort_keys=True) for v in values], dtype=str)


@dataclass(repr=False)
class SweepResults:
    """The results of a sweep, one entry per point in the sweep's order.

    ``values[axis]`` holds each point's value of that axis; ``metrics[m]`` is an array of
    shape (points, trials) — trial k of point i at ``[i, k - 1]`` — padded past a point's
    ``trials_run`` with NaN (integer metrics: -1). ``status`` is ``completed``,
    ``diverged``, ``failed`` or ``pending`` (not run, e.g. after Ctrl-C); ``elapsed_s`` the
    seconds each point took on its worker (NaN: not run).

    Attributes:
        name: The sweep's label.
        axes: The axes' dotted config paths, in order.
        values: Axis → each point's value.
        keys: Each point's key (its file name in `points/`).
        status: Each point's status.
        messages: Why each point that did not complete stopped.
        trials_run: Trials each point ran.
        metrics: Metric → array (points, trials).
        trial_status: Each point's trials' statuses, (points, trials).
        combine: `"product"` or `"zip"`.
        base_toml: The base experiment, as TOML.
        interrupted: Whether the sweep was stopped before every point ran.
        folder: The folder the results were read from or written to.
        elapsed_s: Seconds each point took on its worker.
    """

    name: str
    axes: tuple[str, ...]
    values: dict[str, np.ndarray]
    keys: list[str]
    status: list[str]
    messages: list[str | None]
    trials_run: np.ndarray
    metrics: dict[str, np.ndarray]
    trial_status: np.ndarray
    combine: str = "product"
    base_toml: str = ""
    interrupted: bool = False
    folder: Path | None = None
    elapsed_s: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __len__(self) -> int:
        return len(self.keys)

    def __repr__(self) -> str:
        counts = ", ".join(f"{n} {s}" for s, n in self.counts.items()) or "no points"
        most = int(np.max(self.trials_run, initial=0))
        where = f", folder={str(self.folder)!r}" if self.folder is not None else ""
        stopped = ", interrupted" if self.interrupted else ""
        return (
            f"SweepResults({self.name!r}, axes={list(self.axes)}, {len(self)} points: {counts}; "
            f"up to {most} trials{stopped}{where})"
        )

    @classmethod
    def from_records(
        cls, sweep: Sweep, records: Mapping[str, Mapping[str, Any]], *, interrupted: bool = False
    ) -> SweepResults:
        """The results of a sweep's records.

        Args:
            sweep: The sweep.
            records: Point key → the record its worker returned.
            interrupted: Whether the sweep was stopped before every point ran.

        Returns:
            The results, in the sweep's order (points without a record pending).
        """
        points = sweep.points
        width = max([len(r.get("trial_status", [])) for r in records.values()] + [0])
        metrics: dict[str, np.ndarray] = {}
        for m in METRICS:
            integer = m in INT_METRICS
            metrics[m] = np.full(
                (len(points), width), -1 if integer else np.nan, np.int64 if integer else float
            )
        trial_status = np.full((len(points), width), "", dtype="<U16")
        trials_run = np.zeros(len(points), dtype=np.int64)
        status: list[str] = []
        messages: list[str | None] = []
        elapsed = np.full(len(points), np.nan)
        for i, p in enumerate(points):
            r = records.get(p.key)
            if r is None:
                status.append(PENDING)
                messages.append(None)
                continue
            status.append(str(r["status"]))
            messages.append(r.get("message"))
            n = len(r.get("trial_status", []))
            trials_run[i] = n
            trial_status[i, :n] = r.get("trial_status", [])
            elapsed[i] = float(r.get("elapsed_s", np.nan))
            for m in METRICS:
                values = np.asarray((r.get("metrics") or {}).get(m, []))
                metrics[m][i, : len(values)] = values
        return cls(
            name=sweep.name,
            axes=tuple(a.path for a in sweep.axes),
            values={a.path: _axis_array([p.values[j] for p in points]) for j, a in enumerate(sweep.axes)},
            keys=[p.key for p in points],
            status=status,
            messages=messages,
            trials_run=trials_run,
            metrics=metrics,
            trial_status=trial_status,
            combine=sweep.combine,
            base_toml=str(_cram.config_to_toml(sweep.base)),
            interrupted=interrupted,
            elapsed_s=elapsed,
        )

    # -- access ----------------------------------------------------------------------------
    def metric(self, name: str, trial: int | str = "last") -> np.ndarray:
        """A metric at one trial of every point.

        Args:
            name: A metric of [`cram.METRICS`][cram.METRICS].
            trial: 1-based, or `"last"` (each point's last trial run).

        Returns:
            One float per point; NaN where a point has no such trial (it stopped earlier).

        Raises:
            KeyError: An unknown metric.
            ValueError: A trial past every point's last one.
        """
        if name not in self.metrics:
            raise KeyError(f"no metric {name!r}: expected one of {', '.join(METRICS)}")
        if trial not in ("last", -1):
            if isinstance(trial, bool) or not isinstance(trial, (int, np.integer)) or trial < 1:
                raise ValueError(f"`trial` must be a trial number (1, 2, …) or 'last', got {trial!r}")
            most = int(np.max(self.trials_run, initial=0))
            if trial > most:
                raise ValueError(
                    f"trial {trial}: no point of this sweep ran it (the most trials a point ran: {most})"
                )
        table = self.metrics[name]
        out = np.full(len(self), np.nan)
        for i, n in enumerate(self.trials_run):
            k = int(n) if trial in ("last", -1) else int(trial)
            if 1 <= k <= n:
                out[i] = float(table[i, k - 1])
        return out

    def axis(self, path: str) -> np.ndarray:
        """Every point's value of an axis.

        Args:
            path: The axis's dotted config path.

        Returns:
            One value per point.

        Raises:
            KeyError: Not an axis of this sweep.
        """
        if path not in self.values:
            raise KeyError(f"no axis {path!r}: the axes are {', '.join(self.axes)}")
        return self.values[path]

    @property
    def counts(self) -> dict[str, int]:
        """Points by status."""
        out: dict[str, int] = {}
        for s in self.status:
            out[s] = out.get(s, 0) + 1
        return out

    def columns(self) -> list[str]:
        return [
            "point",
            "key",
            *self.axes,
            "status",
            "message",
            "trials_run",
            *(metric_column(m, k) for m in METRICS for k in TABLE_TRIALS),
        ]

    def rows(self) -> list[dict[str, Any]]:
        """The rows of sweep.csv, one per point, as Python values (None: no such trial)."""
        rows = []
        for i in range(len(self)):
            row: dict[str, Any] = {"point": i, "key": self.keys[i]}
            for a in self.axes:
                row[a] = self.values[a][i].item()
            row["status"] = self.status[i]
            row["message"] = self.messages[i]
            row["trials_run"] = int(self.trials_run[i])
            n = int(self.trials_run[i])
            for m in METRICS:
                for k in TABLE_TRIALS:
                    t = n if k == "last" else int(k)
                    row[metric_column(m, k)] = self.metrics[m][i, t - 1].item() if 1 <= t <= n else None
            rows.append(row)
        return rows

    # -- files -----------------------------------------------------------------------------
    def csv_text(self) -> str:
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        columns = self.columns()
        writer.writerow(columns)
        for row in self.rows():
            writer.writerow([_cell(row[c]) for c in columns])
        return buffer.getvalue()

    def write_csv(self, path: str | Path) -> Path:
        """Write `sweep.csv`, atomically. Floats are written with `repr` (they read back exactly).

        Args:
            path: The file to write.

        Returns:
            The path written.
        """
        return write_text(path, self.csv_text())

    def to_arrays(self) -> dict[str, np.ndarray]:
        arrays: dict[str, np.ndarray] = {
            "name": np.array(self.name),
            "combine": np.array(self.combine),
            "axes": np.array(list(self.axes), dtype=str),
            "key": np.array(self.keys, dtype=str),
            "status": np.array(self.status, dtype=str),
            "message": np.array([m or "" for m in self.messages], dtype=str),
            "trials_run": self.trials_run,
            "trial_status": self.trial_status,
            "base_toml": np.array(self.base_toml),
            "elapsed_s": np.asarray(self.elapsed_s, dtype=float),
        }
        for a in self.axes:
            arrays[f"axis/{a}"] = self.values[a]
        for m, v in self.metrics.items():
            arrays[f"metric/{m}"] = v
        return arrays

    def write_npz(self, path: str | Path) -> Path:
        """Write `sweep.npz` (compressed), atomically; [`read_sweep()`][cram.read_sweep] reads it back.

        Args:
            path: The file to write.

        Returns:
            The path written.
        """
        with open_atomic(path) as f:
            np.savez_compressed(f, **self.to_arrays())  # type: ignore[arg-type]
        return Path(path)

    def write(self, out: str | Path) -> list[Path]:
        """Write `sweep.csv` and `sweep.npz` into a folder.

        Args:
            out: The folder.

        Returns:
            The paths written.
        """
        out = Path(out)
        return [self.write_csv(out / "sweep.csv"), self.write_npz(out / "sweep.npz")]


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (int, str)):
        return str(v)
    return value_text(v)


def read_sweep(source: str | Path) -> SweepResults:
    """Read a sweep's results from its folder (or its `sweep.npz`).

    Args:
        source: The folder `cram sweep --out` wrote, or its `sweep.npz`.

    Returns:
        The results.

    Raises:
        FileNotFoundError: No `sweep.npz` there.
        ValueError: A damaged or foreign file.
    """
    path = Path(source)
    folder = path if path.is_dir() else path.parent
    if path.is_dir():
        path = path / "sweep.npz"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no sweep results here (run `cram sweep` first)")
    files = load_npz(path, "sweep results file")
    try:
        axes = tuple(str(a) for a in files["axes"])
        return SweepResults(
            name=str(files["name"]),
            axes=axes,
            values={a: files[f"axis/{a}"] for a in axes},
            keys=[str(k) for k in files["key"]],
            status=[str(s) for s in files["status"]],
            messages=[str(m) or None for m in files["message"]],
            trials_run=files["trials_run"],
            metrics={m: files[f"metric/{m}"] for m in METRICS},
            trial_status=files["trial_status"],
            combine=str(files["combine"]),
            base_toml=str(files["base_toml"]),
            folder=folder,
            elapsed_s=files.get("elapsed_s", np.full(len(files["key"]), np.nan)),
        )
    except KeyError as e:
        raise CorruptFileError(f"{path}: not a cram sweep file (no {e.args[0]!r} entry)") from None


__all__ = ["SweepResults", "read_sweep", "metric_column", "TABLE_TRIALS"]
