"""cram — neuroadaptive control of elastic-joint robots with the CMAC-RBF Associative Memory.

A Rust core (plant, RK4, CRAM network, controllers, whole trials) behind a thin Python layer
for orchestration, results and plots:

Examples:
    >>> import cram
    >>> learner = cram.Learner(cram.ElasticArm.paper(), cram.CatchingTask.paper(),
    ...                        cram.Neuroadaptive.paper("E"))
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
from ._deprecated import CONTROLLER_RENAMES, TRAJECTORY_RENAMES, module_getattr
from .controllers import (
    CONTROLLER_KINDS,
    SCHEMES,
    Controller,
    ControllerConfig,
    JointPd,
    ModelBased,
    MotorPd,
    Neuroadaptive,
    RigidNeuroadaptive,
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
from .trajectories import CatchingTask, Periodic, PointToPoint, SampledTrajectory, Trajectory

__all__ = [
    "__version__",
    "Cram",
    "ElasticArm",
    "RigidArm",
    "Trajectory",
    "CatchingTask",
    "PointToPoint",
    "Periodic",
    "SampledTrajectory",
    "Controller",
    "ControllerConfig",
    "CONTROLLER_KINDS",
    "Neuroadaptive",
    "ModelBased",
    "MotorPd",
    "RigidNeuroadaptive",
    "JointPd",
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

#: The old spellings, kept one release: ``cram.ElasticController`` and the others still work
#: and warn (`DeprecationWarning`).
DEPRECATED_NAMES = {**CONTROLLER_RENAMES, **TRAJECTORY_RENAMES}
__getattr__ = module_getattr(__name__, DEPRECATED_NAMES, globals())
