"""cram — neuroadaptive control of elastic-joint robots with the CMAC-RBF Associative Memory.

A Rust core (plant, RK4, CRAM network, controllers, whole trials) behind a thin Python layer
for orchestration, results and plots:

Examples:
    >>> import cram
    >>> learner = cram.Learner(cram.ElasticArm.paper(), cram.CatchingTask.paper(),
    ...                        cram.ElasticController.paper("E"))
    >>> result = learner.run(trials=3, keep=[1, 3])
    >>> result.rms_tip_error.shape                  # one RMS tip error per trial, metres
    (3,)
    >>> bool(result.rms_tip_error[-1] < result.rms_tip_error[0])   # it learns
    True
    >>> log = result.trial(3)                       # the kept log of the last trial
    >>> log.t.shape == (len(log),) and log.tip.shape == (len(log), 2)
    True

``cram reproduce`` runs the paper's whole study from the command line; [`cram.sweep()`][cram.sweep]
(and ``cram sweep``) runs parameter sweeps on local processes, Dask or Ray.
"""

from __future__ import annotations

from ._cram import Cram, ElasticArm, RigidArm, __version__
from .controllers import (
    CONTROLLER_KINDS,
    SCHEMES,
    Controller,
    ControllerConfig,
    ElasticController,
    JointPD,
    ModelBased,
    MotorPD,
    RigidController,
)
from .errors import BusyError, CapacityError, CheckpointError, ConfigError, CramError
from .experiment import (
    ExperimentConfig,
    load_configs,
    paper_configs,
    run_experiments,
    save_configs,
)
from .learner import Learner
from .results import METRICS, Results, TrialLog
from .sweeps import SweepResults, read_sweep, sweep
from .tasks import CatchingTask, PointToPoint, SampledTrajectory, Task

__all__ = [
    "__version__",
    "Cram",
    "ElasticArm",
    "RigidArm",
    "Task",
    "CatchingTask",
    "PointToPoint",
    "SampledTrajectory",
    "Controller",
    "ControllerConfig",
    "CONTROLLER_KINDS",
    "ElasticController",
    "ModelBased",
    "MotorPD",
    "RigidController",
    "JointPD",
    "SCHEMES",
    "Learner",
    "Results",
    "TrialLog",
    "METRICS",
    "ExperimentConfig",
    "load_configs",
    "save_configs",
    "paper_configs",
    "run_experiments",
    "sweep",
    "SweepResults",
    "read_sweep",
    "CramError",
    "ConfigError",
    "CheckpointError",
    "CapacityError",
    "BusyError",
]
