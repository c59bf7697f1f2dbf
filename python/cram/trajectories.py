"""Desired trajectories: the paper's catching task, point-to-point moves, periodic excitations,
sampled arrays; for arms of 1 to 7 joints (the catching task is the two-link arm's).

Each is a thin, immutable wrapper over the native `cram._cram.Trajectory` that also
knows its config section, so a learner built from it is a reproducible experiment file.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from . import _cram
from ._deprecated import TRAJECTORY_RENAMES, module_getattr, renamed_argument

MAX_JOINTS = 7
"""Most joints of an arm cram drives."""


def _joint_vector(name: str, value: Any, joints: int | None = None) -> list[float]:
    """``value`` as one number per joint (1 to 7 joints, or exactly ``joints``); a
    ``ValueError`` naming ``name`` and the shape it needs otherwise."""
    array = np.asarray(value, dtype=float)
    if array.ndim != 1 or not 1 <= array.shape[0] <= MAX_JOINTS:
        raise ValueError(
            f"`{name}` must have shape (N,) with N from 1 to {MAX_JOINTS} joints (one angle per joint, rad), "
            f"got {array.shape}"
        )
    if joints is not None and array.shape[0] != joints:
        raise ValueError(
            f"`{name}` must have shape ({joints},) (one angle per joint of {joints}), got {array.shape}"
        )
    return [float(v) for v in array]


class Trajectory:
    """A desired joint trajectory of an arm of N joints (the base of the trajectory classes).

    Args:
        native: The native trajectory it wraps.
    """

    def __init__(self, native: _cram.Trajectory):
        self._native = native

    @classmethod
    def from_config(cls, config: dict[str, Any]) -> Trajectory:
        """The trajectory of a config section.

        Args:
            config: A `[trajectory]` section with its `kind`: `"catching"`,
                `"point_to_point"` or `"sampled"`.

        Returns:
            The trajectory.

        Raises:
            ConfigError: An unknown kind, or an unknown or invalid field, naming it.
        """
        return cls(_cram.Trajectory.from_config(dict(config)))

    @property
    def native(self) -> _cram.Trajectory:
        return self._native

    @property
    def joints(self) -> int:
        """The number of joints N."""
        return self._native.joints

    @property
    def duration(self) -> float:
        """Length of one trial, s."""
        return self._native.duration

    @property
    def hold_start(self) -> float | None:
        """Start of the final hold phase, s."""
        return self._native.hold_start

    def config(self) -> dict[str, Any]:
        """The ``[trajectory]`` config section that rebuilds this trajectory."""
        return self._native.config()

    def sample(self, times: Sequence[float] | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The desired motion at some times.

        Args:
            times: Times in the trial, s (any shape; read flat).

        Returns:
            `(θ_d, θ̇_d, θ̈_d)`, each of shape (len(times), N): rad, rad/s, rad/s².
        """
        return self._native.sample(np.asarray(times, dtype=float).ravel())

    def __repr__(self) -> str:
        c = self.config()
        kind = c.pop("kind", "?")
        shown = {k: v for k, v in c.items() if not isinstance(v, list) or len(v) <= 4}
        return f"{type(self).__name__}({kind}, {shown})"


class CatchingTask(Trajectory):
    """The catching task of the paper's Section 5, as this project reconstructs it.

    The tip starts at rest at (1.2, 0) m, speeds up along +y to 0.15 m/s, is stopped when it
    reaches y = 0.75 m, and holds: 7.55 s in all ([The experiment](../experiment.md)).
    """

    @classmethod
    def paper(cls, **overrides: Any) -> CatchingTask:
        """The paper's task, with single parameters replaced.

        Args:
            **overrides: Any of `start` (the tip's start, m), `speed` (m/s), `ramp_time`
                (s), `stop_y` (m), `stop_time` (s), `hold_time` (s), `lengths` (the arm's
                link lengths, m) and `elbow_up`.

        Returns:
            The task.

        Raises:
            ConfigError: An unknown or invalid parameter, naming it.
        """
        return cls(_cram.Trajectory.from_config({"kind": "catching", **overrides}))


class PointToPoint(Trajectory):
    """A joint-space rest-to-rest move, then a hold.

    Each joint goes from `start` to `goal` along a smooth blend in `move_time`, starting and
    ending at rest, then holds at `goal` for `hold_time` (the final hold of the metrics). A
    trial starts the arm at rest at `start`.

    Args:
        start: The joint angles at t = 0, one per joint (1 to 7), rad (θ_i relative to link
            i − 1).
        goal: The joint angles at the end of the move, as many as `start`, rad.
        move_time: The length of the move, s (> 0).
        hold_time: The length of the hold after it, s (≥ 0).
        blend: The blend's polynomial: `"septic"` (rest to rest with zero acceleration and
            jerk at both ends, the default) or `"quintic"`.

    Raises:
        ValueError: `start` not of shape (N,) with N from 1 to 7, or `goal` not of its shape.
        ConfigError: A time out of range or an unknown blend, naming it.

    Examples:
        >>> move = PointToPoint([0.0, 1.0], [0.3, 0.7], move_time=2.0, hold_time=1.0)
        >>> move.duration, move.hold_start
        (3.0, 2.0)
    """

    def __init__(
        self,
        start: Sequence[float],
        goal: Sequence[float],
        move_time: float,
        hold_time: float = 2.0,
        blend: str = "septic",
    ):
        config = {
            "kind": "point_to_point",
            "start": (first := _joint_vector("start", start)),
            "goal": _joint_vector("goal", goal, len(first)),
            "move_time": float(move_time),
            "hold_time": float(hold_time),
            "blend": blend,
        }
        super().__init__(_cram.Trajectory.from_config(config))


class SampledTrajectory(Trajectory):
    """A trajectory of your own, given as samples at a fixed period.

    Between samples the trajectory is interpolated; after the last one it holds its last
    sample. A trial starts the arm at rest at the first sample, `theta[0]`: a trajectory
    whose first sample is not at rest begins with a tracking error.

    Args:
        sample_period: The spacing of the samples, s (> 0): sample k is at
            t = k·sample_period.
        theta: The desired joint angles, shape (T, N) for N joints (1 to 7), rad.
        theta_dot: The desired joint rates, shape (T, N), rad/s.
        theta_ddot: The desired joint accelerations, shape (T, N), rad/s².
        hold_start: The start of the final hold, s, for the hold metrics (none by default).

    Raises:
        ValueError: An array not of shape (T, N), or arrays of different shapes, naming it.
        ConfigError: Too few samples, a non-finite sample or a `hold_start` past the end.
    """

    def __init__(
        self,
        sample_period: float | None = None,
        theta: np.ndarray | None = None,
        theta_dot: np.ndarray | None = None,
        theta_ddot: np.ndarray | None = None,
        hold_start: float | None = None,
        *,
        dt: float | None = None,
    ):
        sample_period = renamed_argument("SampledTrajectory", "dt", dt, "sample_period", sample_period)
        if sample_period is None or theta is None or theta_dot is None or theta_ddot is None:
            given = {"sample_period": sample_period, "theta": theta, "theta_dot": theta_dot}
            given["theta_ddot"] = theta_ddot
            missing = ", ".join(f"`{name}`" for name, value in given.items() if value is None)
            raise TypeError(f"SampledTrajectory: missing {missing}")
        native = _cram.Trajectory.sampled(sample_period, theta, theta_dot, theta_ddot, hold_start)
        super().__init__(native)


class Periodic(Trajectory):
    """A periodic excitation: a finite Fourier series per joint, faded in from rest.

    `θ_d(t) = center + w(t) Σ_l (a_l sin(l ω t) + b_l cos(l ω t))` with `ω = 2π/base_period`,
    the standard excitation of identification; the fade-in `w` rises from 0 to 1 over
    `ramp_time` along the septic blend, so the trajectory starts at rest at `center` and is C³
    (the smoothness backstepping needs). It runs `cycles` base periods after the fade-in.

    Args:
        center: The joint angles it oscillates about and starts from, one per joint (1 to 7),
            rad.
        sine: The sine amplitudes `a_l`, shape (L, N): one row per harmonic `l = 1 … L`, rad.
        cosine: The cosine amplitudes `b_l`, shape (L, N), rad (none: all zero).
        base_period: The period of the first harmonic, s.
        ramp_time: The length of the fade-in, s (0: none).
        cycles: The number of base periods after the fade-in.

    Raises:
        ValueError: `center` not of shape (N,), or `sine`/`cosine` not of shape (L, N).
        ConfigError: A time out of range or a non-finite amplitude, naming it.

    Examples:
        >>> p = Periodic([0.0, 0.5, 0.0], sine=[[0.2, 0.1, 0.1]], base_period=4.0, ramp_time=1.0)
        >>> p.joints, p.duration
        (3, 5.0)
    """

    def __init__(
        self,
        center: Sequence[float],
        sine: Sequence[Sequence[float]] | np.ndarray,
        cosine: Sequence[Sequence[float]] | np.ndarray | None = None,
        base_period: float = 5.0,
        ramp_time: float = 1.0,
        cycles: float = 1.0,
    ):
        joints = len(_joint_vector("center", center))
        rows: dict[str, list[Any]] = {}
        for name, value in (("sine", sine), ("cosine", cosine)):
            if value is None:
                rows[name] = []
                continue
            array = np.asarray(value, dtype=float)
            if array.ndim == 1:
                array = array[None, :]
            if array.ndim != 2 or array.shape[1] != joints:
                raise ValueError(
                    f"`{name}` must have shape (L, {joints}) (one row per harmonic), got {array.shape}"
                )
            rows[name] = array.tolist()
        config = {
            "kind": "periodic",
            "center": _joint_vector("center", center),
            "base_period": float(base_period),
            "sine": rows["sine"],
            "cosine": rows["cosine"],
            "ramp_time": float(ramp_time),
            "cycles": float(cycles),
        }
        super().__init__(_cram.Trajectory.from_config(config))


#: The old spellings, kept one release (they warn).
__getattr__ = module_getattr(__name__, TRAJECTORY_RENAMES, globals())

__all__ = ["Trajectory", "CatchingTask", "PointToPoint", "SampledTrajectory"]
