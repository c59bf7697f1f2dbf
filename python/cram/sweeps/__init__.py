"""Parameter sweeps: one base experiment, axes over any of its fields, every point run on
local processes, a Dask cluster or a Ray cluster, with results that survive interruptions.

    import cram
    res = cram.sweep("experiment.toml",
                     {"controller.epsilon": [0.001, 0.01, 0.1],
                      "controller.networks.*.layers": [5, 10, 25]},
                     trials=20, out="eps-layers")
    res.metric("rms_tip_error", trial="last")        # one value per point

From the command line: ``cram sweep SWEEP.toml`` (``--dry-run`` lists the points,
``--executor dask|ray``), then ``cram plot-sweep DIR --x AXIS --y METRIC``. A sweep's folder
holds one result file per finished point, ``sweep.csv`` and ``sweep.npz``; see
`cram.sweeps.store`.
"""

from __future__ import annotations

from .executors import EXECUTORS, ExecutorError, RayExecutor
from .runner import SweepInterrupted, run_sweep, sweep
from .spec import Axis, Point, Sweep
from .store import SweepResults, metric_column, read_sweep
from .worker import run_point

__all__ = [
    "sweep",
    "run_sweep",
    "Sweep",
    "Axis",
    "Point",
    "SweepResults",
    "SweepInterrupted",
    "read_sweep",
    "metric_column",
    "RayExecutor",
    "ExecutorError",
    "EXECUTORS",
    "run_point",
]
