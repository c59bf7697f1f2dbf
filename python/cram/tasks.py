"""The old name of `cram.trajectories` (deprecated: it goes in the next release)."""

from __future__ import annotations

from ._deprecated import warn
from .trajectories import CatchingTask, PointToPoint, SampledTrajectory, Trajectory

warn("the module cram.tasks", "cram.trajectories")

Task = Trajectory

__all__ = ["Task", "Trajectory", "CatchingTask", "PointToPoint", "SampledTrajectory"]
