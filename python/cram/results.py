"""Results of learning trials: per-trial metrics as arrays, and the logs of kept trials."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import _cram

METRICS: tuple[str, ...] = tuple(name for name, _, _, _ in _cram.METRIC_FIELDS)
"""Per-trial metrics, in the order tables and files list them (defined in the core)."""

UNITS: dict[str, str] = {name: unit for name, unit, _, _ in _cram.METRIC_FIELDS}
"""Units of each metric, for tables and axis labels."""

#: The name each metric is shown by in plots (axes, titles, colour bars), from the core's metric
#: table; the one table both `cram.plot` and `cram.sweeps.plot` read.
METRIC_NAMES: dict[str, str] = {name: display for name, _, _, display in _cram.METRIC_FIELDS}
#: The scale and unit a metric in a base unit is shown in: lengths in mm, velocities in mm/s,
#: angles in mrad.
DISPLAY_UNITS: dict[str, tuple[float, str]] = {"m": (1e3, "mm"), "m/s": (1e3, "mm/s"), "rad": (1e3, "mrad")}


def metric_name(metric: str) -> str:
    """The display name of ``metric`` (``"RMS tip error"``)."""
    return METRIC_NAMES.get(metric, metric.replace("_", " "))


def metric_scale(metric: str) -> tuple[float, str]:
    """The factor a value of ``metric`` is shown multiplied by, and the unit it is then in."""
    unit = UNITS.get(metric, "")
    return DISPLAY_UNITS.get(unit, (1.0, unit))


def metric_label(metric: str) -> str:
    """An axis label for ``metric``: its display name and unit (``"RMS tip error [mm]"``)."""
    _, unit = metric_scale(metric)
    return f"{metric_name(metric)} [{unit}]" if unit else metric_name(metric)


COUNT_METRICS: tuple[str, ...] = tuple(name for name, _, count, _ in _cram.METRIC_FIELDS if count)
"""The metrics that count (periods, cells), held as integers."""

LOG_FIELDS: tuple[str, ...] = tuple(_cram.LOG_FIELDS)
"""The time series of a trial's log, in the order the core lists them."""


@dataclass(frozen=True, repr=False)
class TrialLog:
    """Time series of one trial: `t` (T,), per-joint arrays (T, N) for an arm of N joints,
    tip arrays (T, 2) for a planar arm or (T, 3) for a spatial one, `z_norm` and `r_norm` (T, 3).

    Attributes:
        trial: The trial's number.
        arrays: Every series by name (`t`, `theta`, `tip`, `torque`, …), one row per
            control period.
    """

    trial: int
    arrays: dict[str, np.ndarray]

    @property
    def t(self) -> np.ndarray:
        """Time (T,), s."""
        return self.arrays["t"]

    @property
    def theta(self) -> np.ndarray:
        """Link angles θ (T, N), rad."""
        return self.arrays["theta"]

    @property
    def theta_dot(self) -> np.ndarray:
        """Link rates θ̇ (T, N), rad/s."""
        return self.arrays["theta_dot"]

    @property
    def phi(self) -> np.ndarray:
        """Motor angles φ (T, N), rad (zeros on a rigid arm)."""
        return self.arrays["phi"]

    @property
    def phi_dot(self) -> np.ndarray:
        """Motor rates φ̇ (T, N), rad/s."""
        return self.arrays["phi_dot"]

    @property
    def theta_d(self) -> np.ndarray:
        """Desired angles θ_d (T, N), rad."""
        return self.arrays["theta_d"]

    @property
    def theta_dot_d(self) -> np.ndarray:
        """Desired rates θ̇_d (T, N), rad/s."""
        return self.arrays["theta_dot_d"]

    @property
    def theta_ddot_d(self) -> np.ndarray:
        """Desired accelerations θ̈_d (T, N), rad/s²."""
        return self.arrays["theta_ddot_d"]

    @property
    def tip(self) -> np.ndarray:
        """Tip position (T, 2), or (T, 3) for a spatial arm, m."""
        return self.arrays["tip"]

    @property
    def tip_d(self) -> np.ndarray:
        """Desired tip position (T, 2), or (T, 3) for a spatial arm, m."""
        return self.arrays["tip_d"]

    @property
    def tip_velocity(self) -> np.ndarray:
        """Tip velocity (T, 2), or (T, 3) for a spatial arm, m/s."""
        return self.arrays["tip_velocity"]

    @property
    def tip_velocity_d(self) -> np.ndarray:
        """Desired tip velocity (T, 2), or (T, 3) for a spatial arm, m/s."""
        return self.arrays["tip_velocity_d"]

    @property
    def torque(self) -> np.ndarray:
        """Torque u applied by the actuator (T, N), N·m."""
        return self.arrays["torque"]

    @property
    def torque_command(self) -> np.ndarray:
        """Torque the controller commanded (T, N), N·m: :attr:`torque` unless an actuator
        limit acted."""
        return self.arrays["torque_command"]

    @property
    def z_norm(self) -> np.ndarray:
        """‖z1‖, ‖z2‖, ‖z3‖ (T, 3)."""
        return self.arrays["z_norm"]

    @property
    def r_norm(self) -> np.ndarray:
        """‖r1‖, ‖r2‖, ‖r3‖ (T, 3)."""
        return self.arrays["r_norm"]

    @property
    def tip_error(self) -> np.ndarray:
        """Cartesian tip position error (T, 2), or (T, 3) for a spatial arm, m."""
        return self.arrays["tip"] - self.arrays["tip_d"]

    @property
    def joint_error(self) -> np.ndarray:
        """Joint angle error θ − θ_d (T, N), rad."""
        return self.arrays["theta"] - self.arrays["theta_d"]

    def __len__(self) -> int:
        return len(self.arrays["t"])

    def __repr__(self) -> str:
        span = f", t = {self.t[0]:.4g} … {self.t[-1]:.4g} s" if len(self) else ""
        return f"TrialLog(trial {self.trial}, {len(self)} samples{span})"


@dataclass(repr=False)
class Results:
    """Metrics of trials `1 … n` of one learner, and logs of the kept trials.

    Every metric is also an attribute holding an array of shape `(n,)`:
    `results.rms_tip_error[k - 1]` is trial k's RMS tip error in metres.

    Attributes:
        name: The experiment's label.
        config: The complete experiment config it ran.
        metrics: Every metric of [`cram.METRICS`][cram.METRICS], an array `(n,)` each.
        status: Each trial's outcome: `"completed"`, `"diverged"`, `"failed"` or
            `"interrupted"`.
        messages: Why each trial that did not complete stopped (the signal, the bound, the
            value and the time), `None` for a completed one.
        logs: The kept trials' time series, by trial number.
        interrupted: Whether the run was stopped from outside (Ctrl-C, a stop event).
        stopped_early: How many of the trials asked for ran and why the run ended, when it
            ended early; `None` otherwise.
    """

    name: str
    config: dict[str, Any]
    metrics: dict[str, np.ndarray]
    status: list[str]
    messages: list[str | None]
    logs: dict[int, TrialLog] = field(default_factory=dict)
    interrupted: bool = False
    stopped_early: str | None = None
    #: With ``realizations = K > 1``: the results of every realization, 0 … K − 1 (this one,
    #: realization 0, first); empty for a single run. Realization k repeats the experiment
    #: with its initial states perturbed far below any sensor (``trial.realization``).
    realizations: list[Results] = field(default_factory=list)

    def __repr__(self) -> str:
        last = f", last rms_tip_error={self.rms_tip_error[-1]:.4g} m" if self.trials else ""
        bad = sum(s != "completed" for s in self.status)
        flags = f", {bad} not completed" if bad else ""
        flags += ", interrupted" if self.interrupted else ""
        flags += f", stopped early ({self.stopped_early})" if self.stopped_early else ""
        flags += f", {len(self.realizations)} realizations" if self.realizations else ""
        trials = f"{self.trials} trial" + ("" if self.trials == 1 else "s")
        return f"Results({self.name!r}, {trials}{last}, logs of {sorted(self.logs)}{flags})"

    @classmethod
    def from_history(
        cls,
        name: str,
        config: dict[str, Any],
        history: list[dict[str, Any]],
        logs: dict[int, TrialLog] | None = None,
        interrupted: bool = False,
    ) -> Results:
        """Results from a learner's history.

        Args:
            name: The experiment's label.
            config: The experiment config.
            history: One metrics dict per trial (as `Learner.history()` returns them).
            logs: The kept trials' time series, by trial number.
            interrupted: Whether the run was stopped from outside.

        Returns:
            The results.
        """
        metrics = {
            m: np.array([h[m] for h in history], dtype=np.int64 if m in COUNT_METRICS else float)
            for m in METRICS
        }
        return cls(
            name=name,
            config=config,
            metrics=metrics,
            status=[h["status"] for h in history],
            messages=[h["message"] for h in history],
            logs=dict(logs or {}),
            interrupted=interrupted,
        )

    @property
    def rms_tip_error(self) -> np.ndarray:
        """RMS tip position error of each trial, m (the learning curve)."""
        return self.metrics["rms_tip_error"]

    @property
    def peak_tip_error(self) -> np.ndarray:
        """Largest tip position error of each trial, m."""
        return self.metrics["peak_tip_error"]

    @property
    def rms_tip_velocity_error(self) -> np.ndarray:
        """RMS tip velocity error of each trial, m/s."""
        return self.metrics["rms_tip_velocity_error"]

    @property
    def residual_vibration(self) -> np.ndarray:
        """RMS tip velocity error over each trial's final hold, m/s."""
        return self.metrics["residual_vibration"]

    @property
    def hold_rms_tip_error(self) -> np.ndarray:
        """RMS tip position error over each trial's final hold, m."""
        return self.metrics["hold_rms_tip_error"]

    @property
    def rms_joint_error(self) -> np.ndarray:
        """RMS joint angle error ‖θ − θ_d‖ of each trial, rad (the learning curve of a
        joint-space task)."""
        return self.metrics["rms_joint_error"]

    @property
    def rms_torque(self) -> np.ndarray:
        """RMS torque of each trial, N·m."""
        return self.metrics["rms_torque"]

    @property
    def rms_torque_increment(self) -> np.ndarray:
        """RMS torque increment between periods of each trial, N·m (chatter)."""
        return self.metrics["rms_torque_increment"]

    @property
    def peak_torque(self) -> np.ndarray:
        """Largest |u| of any joint in each trial, N·m."""
        return self.metrics["peak_torque"]

    @property
    def saturated_fraction(self) -> np.ndarray:
        """Fraction of each trial's control periods in which an actuator limit changed the
        commanded torque (0 without limits)."""
        return self.metrics["saturated_fraction"]

    @property
    def stored_cells(self) -> np.ndarray:
        """Cells stored over all networks at the end of each trial."""
        return self.metrics["stored_cells"]

    @property
    def weight_norm(self) -> np.ndarray:
        """Norm of all weights at the end of each trial."""
        return self.metrics["weight_norm"]

    @property
    def steps(self) -> np.ndarray:
        """Control periods run in each trial."""
        return self.metrics["steps"]

    @property
    def trials(self) -> int:
        """Number of trials."""
        return len(self.status)

    @property
    def diverged(self) -> bool:
        """Whether any trial diverged or failed."""
        return any(s != "completed" for s in self.status)

    # -- realizations ----------------------------------------------------------------------
    @property
    def runs(self) -> list[Results]:
        """Every realization's results: :attr:`realizations`, or ``[self]`` for a single run."""
        return self.realizations or [self]

    def per_realization(self, metric: str) -> np.ndarray:
        """``metric`` of every realization and trial, shape ``(K, trials)``: NaN where a
        realization did not complete that trial (it diverged there or earlier).

        Args:
            metric: A metric of [`cram.METRICS`][cram.METRICS].

        Returns:
            An array (realizations, trials).

        Raises:
            KeyError: An unknown metric.
        """
        if metric not in METRICS:
            raise KeyError(f"unknown metric {metric!r}; expected one of {list(METRICS)}")
        runs = self.runs
        n = max(r.trials for r in runs)
        out = np.full((len(runs), n), np.nan)
        for i, r in enumerate(runs):
            done = np.array([s == "completed" for s in r.status], dtype=bool)
            out[i, : r.trials] = np.where(done, np.asarray(r.metrics[metric], dtype=float), np.nan)
        return out

    def median(self, metric: str) -> np.ndarray:
        """The median of ``metric`` over the realizations that completed each trial.

        Args:
            metric: A metric of [`cram.METRICS`][cram.METRICS].

        Returns:
            One value per trial (NaN where no realization completed it).
        """
        values = self.per_realization(metric)
        with np.errstate(all="ignore"):
            return _nan_quantile(values, 50.0)

    def band(self, metric: str, low: float = 10.0, high: float = 90.0) -> tuple[np.ndarray, np.ndarray]:
        """The ``low``–``high`` percent band of ``metric`` (linear interpolation between
        realizations) over the realizations that completed each trial.

        Args:
            metric: A metric of [`cram.METRICS`][cram.METRICS].
            low: The lower percentile, %.
            high: The upper percentile, %.

        Returns:
            `(lower, upper)`, one value per trial each.
        """
        values = self.per_realization(metric)
        return _nan_quantile(values, low), _nan_quantile(values, high)

    def completed(self) -> np.ndarray:
        """How many realizations completed each trial."""
        return np.sum(np.isfinite(self.per_realization("steps")), axis=0)

    def divergence_trials(self) -> list[int | None]:
        """Per realization, the first trial that diverged or failed (1-based), None if none."""
        out: list[int | None] = []
        for r in self.runs:
            bad = [i + 1 for i, s in enumerate(r.status) if s in ("diverged", "failed")]
            out.append(bad[0] if bad else None)
        return out

    def trial(self, k: int) -> TrialLog:
        """The log of a kept trial.

        Args:
            k: The trial number, 1-based; negative counts from the end.

        Returns:
            Its time series.

        Raises:
            KeyError: Trial `k` was not kept (pass `keep=[k]` to
                [`Learner.run`][cram.Learner.run]).
        """
        if k < 0:
            k = self.trials + 1 + k
        if k not in self.logs:
            kept = sorted(self.logs) or "none"
            raise KeyError(f"trial {k} was not kept (kept: {kept}); pass keep=[{k}] to Learner.run")
        return self.logs[k]

    def at(self, k: int) -> dict[str, float]:
        """Every metric of one trial.

        Args:
            k: The trial number, 1-based; negative counts from the end.

        Returns:
            Metric name → value, and `status`.

        Raises:
            IndexError: No such trial.
        """
        i = k - 1 if k > 0 else self.trials + k
        if not 0 <= i < self.trials:
            raise IndexError(f"trial {k} out of range 1..{self.trials}")
        row: dict[str, Any] = {m: self.metrics[m][i].item() for m in METRICS}
        row["status"] = self.status[i]
        return row

    # -- persistence -----------------------------------------------------------------------
    def to_arrays(self, prefix: str = "") -> dict[str, np.ndarray]:
        """Flat arrays for `np.savez`: metrics, status and every kept log.

        Args:
            prefix: Put before every key (to hold several results in one file).

        Returns:
            Key → array.
        """
        out = {f"{prefix}{m}": v for m, v in self.metrics.items()}
        out[f"{prefix}status"] = np.array(self.status)
        for k, log in self.logs.items():
            for f, v in log.arrays.items():
                out[f"{prefix}trial{k}/{f}"] = v
        return out

    def save(self, path: str | Path) -> None:
        """Write these results to a compressed `.npz` file, atomically.

        Args:
            path: The file (`.npz` is added when missing).

        Raises:
            OSError: The file cannot be written.
        """
        import io

        from ._files import write_atomic

        path = Path(path)
        if path.suffix != ".npz":  # as np.savez names it
            path = path.with_name(path.name + ".npz")
        data = io.BytesIO()
        np.savez_compressed(data, **self.to_arrays())  # type: ignore[arg-type]
        write_atomic(path, data.getvalue())


def _nan_quantile(values: np.ndarray, q: float) -> np.ndarray:
    """The ``q`` percentile over axis 0, ignoring NaN; NaN where a column has no value."""
    out = np.full(values.shape[1], np.nan)
    has = np.any(np.isfinite(values), axis=0)
    if has.any():
        out[has] = np.nanpercentile(values[:, has], q, axis=0)
    return out


def from_arrays(name: str, arrays: dict[str, np.ndarray], config: dict[str, Any] | None = None) -> Results:
    """Rebuild [`Results`][cram.Results] from [`Results.to_arrays()`][cram.Results.to_arrays] output
    (without prefix). A metric the arrays lack (a file written before the metric existed) is
    NaN in every trial; a count metric so lacking raises KeyError."""
    status = [str(s) for s in arrays["status"]]
    # A metric added after the file was written is undefined (NaN) in it, not made up.
    missing = [m for m in COUNT_METRICS if m not in arrays]
    if missing:
        raise KeyError(f"the arrays of {name!r} hold no {', '.join(missing)}")
    metrics = {m: np.asarray(arrays[m]) if m in arrays else np.full(len(status), np.nan) for m in METRICS}
    logs: dict[int, dict[str, np.ndarray]] = {}
    for key, v in arrays.items():
        if key.startswith("trial") and "/" in key:
            head, f = key.split("/", 1)
            logs.setdefault(int(head[5:]), {})[f] = np.asarray(v)
    return Results(
        name=name,
        config=config or {},
        metrics=metrics,
        status=status,
        messages=[None] * len(status),
        logs={k: TrialLog(k, a) for k, a in logs.items()},
    )


def keep_set(keep: Iterable[int] | None, first: int, last: int) -> set[int]:
    """Absolute trial numbers to log, from ``keep`` (1-based; negative counts back from ``last``)."""
    out = set()
    for k in keep or ():
        k = int(k)
        k = last + 1 + k if k < 0 else k
        if first <= k <= last:
            out.add(k)
    return out


__all__ = [
    "Results",
    "TrialLog",
    "METRICS",
    "UNITS",
    "METRIC_NAMES",
    "metric_name",
    "metric_label",
    "metric_scale",
    "COUNT_METRICS",
    "LOG_FIELDS",
    "from_arrays",
]
