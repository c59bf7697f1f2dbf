"""The learner: an arm, a trajectory and a controller, run for trials with learning carried over.

Each trial runs whole in Rust with the GIL released, so learners in several Python threads
run in parallel; Python only loops over trials (for progress, interrupts and logs).
"""

from __future__ import annotations

import os
import threading
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from . import _cram
from ._deprecated import renamed_argument
from .controllers import CONTROLLER_KINDS, ControllerConfig, Neuroadaptive
from .progress import Progress
from .results import Results, TrialLog, keep_set
from .trajectories import CatchingTask, Trajectory

ArmType = Any  # _cram.ElasticArm | _cram.RigidArm


def _path(name: str, path: Any) -> str:
    """A file path argument as a string: a ``str`` or ``os.PathLike`` (not ``None``, which
    ``str()`` would turn into a file called "None")."""
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"`{name}` must be a str or os.PathLike, got {type(path).__name__}")
    return os.fspath(path)  # type: ignore[return-value]


class Learner:
    """Runs learning trials of one experiment.

    Examples:
        >>> from cram import ElasticArm
        >>> learner = Learner(ElasticArm.paper(), CatchingTask.paper(), Neuroadaptive.paper("E"))
        >>> result = learner.run(trials=2, keep=[2])
        >>> learner.trials_run, sorted(result.logs)
        (2, [2])
        >>> bool(0 < result.rms_tip_error[-1] < 0.01)   # metres: a few mm from the first trial
        True
    """

    def __init__(
        self,
        arm: ArmType | None = None,
        trajectory: Trajectory | None = None,
        controller: ControllerConfig | _cram.Controller | None = None,
        *,
        trial: dict[str, Any] | None = None,
        name: str | None = None,
        task: Trajectory | None = None,
    ):
        """A learner for an arm, a trajectory and a controller (the paper's by default).

        Arm, trajectory and controller reach the core as they are, with no config round-trip.

        Args:
            arm: The plant: an [`ElasticArm`][cram.ElasticArm], a [`RigidArm`][cram.RigidArm]
                or a `cram.robots.UrdfArm`, of 1 to 7 joints (the paper's arm
                of the controller's kind by default, with one link per joint of the
                trajectory).
            trajectory: The trajectory of every trial (the paper's catching task by default).
            controller: A controller config ([`Neuroadaptive`][cram.Neuroadaptive] …;
                scheme E by default) or a built [`Controller`][cram.Controller], whose learned
                memory the learner takes over (and its period and bounds, unless `trial` is
                given).
            trial: A `[trial]` section: the control period, RK4 substeps, divergence bounds,
                actuator, sensors, payload.
            name: The label of the results (the controller's by default).
            task: The deprecated name of `trajectory`.

        Raises:
            ConfigError: An invalid config, naming the field; an arm of the other kind.
            ValueError: An arm and a trajectory of different joint counts; a per-joint gain
                of another length.
        """
        controller = controller if controller is not None else Neuroadaptive.paper("E")
        if isinstance(controller, _cram.Controller):
            rigid = CONTROLLER_KINDS.get(controller.kind) == "rigid"
            native: dict[str, Any] | _cram.Controller = controller
            label = name or controller.name
        else:
            rigid = controller.arm_kind == "rigid"
            native = controller.config
            label = name or controller.name
        trajectory = renamed_argument("Learner", "task", task, "trajectory", trajectory)
        trajectory = trajectory if trajectory is not None else CatchingTask.paper()
        if arm is None:
            # The paper's arm of the controller's kind, with as many links as the trajectory has
            # joints (extra links copy link 2).
            arm = (_cram.RigidArm if rigid else _cram.ElasticArm)(joints=trajectory.joints)
        self._native = _cram.Learner.from_parts(arm, trajectory.native, native, trial, label)

    @classmethod
    def from_config(cls, config: Any) -> Learner:
        """A learner for an experiment config.

        Args:
            config: An [`ExperimentConfig`][cram.ExperimentConfig] (taken as it is: one
                crossing into the core, one build) or an experiment config dict.

        Returns:
            A fresh learner.

        Raises:
            ConfigError: An invalid config, naming the field.
        """
        self = cls.__new__(cls)
        native = getattr(config, "native", None)
        self._native = _cram.Learner(native if isinstance(native, _cram.ExperimentConfig) else dict(config))
        return self

    @classmethod
    def _wrap(cls, native: _cram.Learner) -> Learner:
        self = cls.__new__(cls)
        self._native = native
        return self

    # -- state -----------------------------------------------------------------------------
    @property
    def name(self) -> str:
        return str(self.config()["name"])

    def config(self) -> dict[str, Any]:
        """The complete experiment config (every default filled in)."""
        return self._native.config()

    @property
    def trials_run(self) -> int:
        return self._native.trials_run

    @property
    def stored_cells(self) -> int:
        return self._native.stored_cells

    @property
    def weight_norm(self) -> float:
        return self._native.weight_norm

    def history(self) -> list[dict[str, Any]]:
        """Metrics of every trial run so far."""
        return self._native.history()

    def results(self, logs: dict[int, TrialLog] | None = None, interrupted: bool = False) -> Results:
        """The results of every trial run so far.

        Args:
            logs: Time series of trials to attach, by trial number.
            interrupted: Mark the results as interrupted.

        Returns:
            The results.
        """
        return Results.from_history(self.name, self.config(), self.history(), logs, interrupted)

    # -- running ---------------------------------------------------------------------------
    def run_trial(
        self, log: bool = False, stop: threading.Event | None = None
    ) -> tuple[dict[str, Any], TrialLog | None]:
        """Run one trial; with ``log=True`` also return its time series. Ctrl-C (raises
        ``KeyboardInterrupt``) or setting ``stop`` (status ``"interrupted"``) ends the trial
        within a fraction of a second and leaves the learner as it was before it.

        Args:
            log: Also return the trial's time series.
            stop: An event that ends the trial when set.

        Returns:
            `(metrics, log)`: the trial's metrics (as `Learner.history()` entries) and its
            [`TrialLog`][cram.TrialLog], or `None` without `log`.

        Raises:
            KeyboardInterrupt: Ctrl-C during the trial (the learner is left as before it).
            BusyError: A trial is already running in another thread.
        """
        metrics, arrays = self._native.run_trial(log, stop)
        return metrics, (TrialLog(self.trials_run, arrays) if arrays is not None else None)

    def run(
        self,
        trials: int = 100,
        *,
        progress: bool | Progress | None = False,
        keep: Iterable[int] | None = (1, -1),
        stop: threading.Event | None = None,
        stop_on_divergence: bool = True,
    ) -> Results:
        """Run more trials, learning carried over, and return the results of every trial so far.

        ``keep`` lists trial numbers whose time series to keep (1-based over this learner's
        whole life; negative counts back from the last trial of this call). Ctrl-C, or
        setting ``stop``, ends the run after the trial in progress; the finished trials are
        kept and the result says ``interrupted=True``; the trial in progress is dropped (the
        learner is left as after the last finished trial), and negative ``keep`` entries count
        back from the last finished trial, so its log is kept. A diverged trial ends the run
        too unless ``stop_on_divergence=False``. A run that ends before ``trials`` says so in
        the result's ``stopped_early`` (how many trials ran, and why) and on the progress bar.

        Args:
            trials: How many trials to run now.
            progress: Show a progress bar (tqdm) on stderr: `True` anywhere, `None` only on a
                terminal or in a notebook; or update the `Progress` board given.
            keep: The trials whose time series to keep (see above); `None` keeps none.
            stop: An event that ends the run after the trial in progress when set.
            stop_on_divergence: End the run at the first trial that does not complete.

        Returns:
            [`Results`][cram.Results] of every trial this learner has run.

        Raises:
            ValueError: `trials` not a non-negative integer.
            CapacityError: A network's memory is full.
        """
        if isinstance(trials, bool) or not isinstance(trials, int) or trials < 0:
            raise ValueError(f"`trials` must be a non-negative integer, got {trials!r}")
        first = self.trials_run + 1
        last = self.trials_run + trials
        keep = tuple(int(k) for k in keep or ())
        wanted = keep_set([k for k in keep if k > 0], first, last)
        # The run may end early, so the trials a negative entry names are known only at its
        # end: the logs of the last `back` trials are kept as they come.
        back = max([-k for k in keep if k < 0], default=0)
        board: Progress | None
        if isinstance(progress, Progress):
            board = progress
        elif progress is False:
            board = None
        else:  # True: a bar anywhere; None: on a terminal or in a notebook
            board = Progress({self.name: last}, enabled=progress, initial={self.name: first - 1})
        logs: dict[int, TrialLog] = {}
        interrupted = False
        stopped: str | None = None
        try:
            for k in range(first, last + 1):
                if stop is not None and stop.is_set():
                    interrupted = True
                    break
                metrics, log = self.run_trial(log=back > 0 or k in wanted, stop=stop)
                if metrics["status"] == "interrupted":
                    interrupted = True
                    break
                if log is not None:
                    logs[k] = log
                    if back and k - back not in wanted:
                        logs.pop(k - back, None)
                if board is not None:
                    board.update(self.name, k, metrics["rms_tip_error"])
                if metrics["status"] != "completed" and stop_on_divergence:
                    stopped = f"trial {k} {metrics['status']}"
                    if metrics.get("message"):
                        stopped += f": {metrics['message']}"
                    break
        except KeyboardInterrupt:
            interrupted = True
        finally:
            ran = self.trials_run
            if interrupted:
                stopped = (
                    f"interrupted after trial {ran}" if ran >= first else "interrupted in its first trial"
                )
            if board is not None:
                if stopped is not None:
                    board.stop(self.name, stopped.split(":", 1)[0])
                if not isinstance(progress, Progress):
                    board.close()
        kept = wanted | keep_set([k for k in keep if k < 0], first, ran)
        result = self.results({k: v for k, v in logs.items() if k in kept}, interrupted)
        if stopped is not None:
            result.stopped_early = f"ran {ran - first + 1} of the {trials} trials asked for: {stopped}"
        return result

    # -- checkpoints -----------------------------------------------------------------------
    def save(self, path: str | Path) -> None:
        """Write a checkpoint atomically: config, networks (cells, weights, centres),
        controller memory and the metrics of every trial. Resuming from it gives results
        bitwise identical to never having stopped.

        Args:
            path: The file to write.

        Raises:
            BusyError: A trial is running in another thread.
            OSError: The file cannot be written.
        """
        self._native.save(_path("path", path))

    @classmethod
    def load(cls, path: str | Path) -> Learner:
        """A learner restored from `save`, exactly.

        Args:
            path: The checkpoint file.

        Returns:
            The learner, ready to run more trials.

        Raises:
            CheckpointError: A damaged, foreign or future-version file.
            OSError: The file cannot be read.
        """
        return cls._wrap(_cram.Learner.load(_path("path", path)))

    def __repr__(self) -> str:
        return f"Learner(name={self.name!r}, trials_run={self.trials_run}, stored_cells={self.stored_cells})"


__all__ = ["Learner"]
