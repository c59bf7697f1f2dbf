"""Desired trajectories: the paper's catching task, point-to-point moves, sampled arrays.

Each is a thin, immutable wrapper over the native :class:`cram._cram.Trajectory` that also
knows its config section, so a learner built from it is a reproducible experiment file.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from . import _cram


def _joint_vector(name: str, value: Any) -> list[float]:
    """``value`` as one number per joint of the two-link arm; a ``ValueError`` naming
    ``name`` and the shape it needs otherwise."""
    array = np.asarray(value, dtype=float)
    if array.shape != (2,):
        raise ValueError(f"`{name}` must have shape (2,) (one angle per joint, rad), got {array.shape}")
    return [float(v) for v in array]


class Task:
    """A desired joint trajectory of the two-link arm."""

    def __init__(self, native: _cram.Trajectory):
        self._native = native

    @classmethod
    def from_config(cls, config: dict[str, Any]) -> Task:
        """Build from a ``[trajectory]`` config section (with its ``kind`` key)."""
        return cls(_cram.Trajectory.from_config(dict(config)))

    @property
    def native(self) -> _cram.Trajectory:
        return self._native

    @property
    def duration(self) -> float:
        """Length of one trial, s."""
        return self._native.duration

    @property
    def hold_start(self) -> float | None:
        """Start of the final hold phase, s."""
        return self._native.hold_start

    def config(self) -> dict[str, Any]:
        """The ``[trajectory]`` config section that rebuilds this task."""
        return self._native.config()

    def sample(self, times: Sequence[float] | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(θ_d, θ̇_d, θ̈_d) at ``times``, each of shape (len(times), 2)."""
        return self._native.sample(np.asarray(times, dtype=float).ravel())

    def __repr__(self) -> str:
        c = self.config()
        kind = c.pop("kind", "?")
        shown = {k: v for k, v in c.items() if not isinstance(v, list) or len(v) <= 4}
        return f"{type(self).__name__}({kind}, {shown})"


class CatchingTask(Task):
    """The catching task of the paper's Section 5 (Fig. 5, reconstructed in docs/experiment.md)."""

    @classmethod
    def paper(cls, **overrides: Any) -> CatchingTask:
        """The paper's task; keyword arguments override single parameters
        (``start``, ``speed``, ``ramp_time``, ``stop_y``, ``stop_time``, ``hold_time``,
        ``lengths``, ``elbow_up``)."""
        return cls(_cram.Trajectory.from_config({"kind": "catching", **overrides}))


class PointToPoint(Task):
    """A joint-space rest-to-rest move, then a hold."""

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
            "start": _joint_vector("start", start),
            "goal": _joint_vector("goal", goal),
            "move_time": float(move_time),
            "hold_time": float(hold_time),
            "blend": blend,
        }
        super().__init__(_cram.Trajectory.from_config(config))


class SampledTrajectory(Task):
    """A user-supplied trajectory sampled at period ``dt`` (arrays of shape (T, 2))."""

    def __init__(
        self,
        dt: float,
        theta: np.ndarray,
        theta_dot: np.ndarray,
        theta_ddot: np.ndarray,
        hold_start: float | None = None,
    ):
        super().__init__(_cram.Trajectory.sampled(dt, theta, theta_dot, theta_ddot, hold_start))


__all__ = ["Task", "CatchingTask", "PointToPoint", "SampledTrajectory"]
