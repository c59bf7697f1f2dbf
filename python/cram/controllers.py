"""Controllers: their configuration, and the native controller built from it.

A [`ControllerConfig`][cram.ControllerConfig] ([`Neuroadaptive`][cram.Neuroadaptive]
for the neuroadaptive schemes, the baselines [`ModelBased`][cram.ModelBased] and
[`MotorPd`][cram.MotorPd], the rigid-arm [`RigidNeuroadaptive`][cram.RigidNeuroadaptive] and
[`JointPd`][cram.JointPd]) is plain data, the ``[controller]`` section of an experiment file.
Its [`build()`][cram.ControllerConfig.build] gives a [`Controller`][cram.Controller], the
native controller bound to a trajectory and a control period, to step against any plant:

```python
ctl = cram.Neuroadaptive.paper("E").build(cram.CatchingTask.paper(), period=1e-3)
arm = cram.ElasticArm.paper()           # or MuJoCo, or a real arm
for trial in range(5):
    ctl.reset()                         # begins a trial; what is learned stays
    x = ctl.initial_state()             # (θ1, θ2, θ̇1, θ̇2, φ1, φ2, φ̇1, φ̇2)
    for k in range(ctl.steps):
        u = ctl.step(k * ctl.period, x)
        x = arm.step(x, u, ctl.period)
    print(ctl.metrics()["rms_tip_error"])
```

That loop reproduces [`cram.Learner.run()`][cram.Learner.run] bitwise: both run the core's one control period.
"""

from __future__ import annotations

from typing import Any

from . import _cram
from ._config import merge
from ._cram import ConfigError, Controller
from ._deprecated import CONTROLLER_RENAMES, module_getattr, renamed_argument
from .trajectories import CatchingTask, Trajectory

SCHEMES: tuple[str, ...] = tuple(_cram.SCHEMES)
"""The labelled schemes of Table II, in the paper's order (from the core)."""
CONTROLLER_KINDS: dict[str, str] = dict(_cram.CONTROLLER_KINDS)
"""Controller kinds (the ``kind`` key of a ``[controller]`` section) and the arm each drives."""


def _check(config: dict[str, Any]) -> None:
    """Raise [`cram.ConfigError`][cram.ConfigError] naming the field if ``config`` is not a valid
    controller section (unknown field, wrong type, out of range)."""
    arm = CONTROLLER_KINDS.get(str(config.get("kind"))) if isinstance(config, dict) else None
    if arm is None:
        kinds = ", ".join(CONTROLLER_KINDS)
        got = config.get("kind") if isinstance(config, dict) else config
        raise ConfigError(f"controller: `kind` must be one of {kinds}, got {got!r}")
    _cram.check_controller(config)


class ControllerConfig:
    """A controller config: the `[controller]` section of an experiment file, checked.

    Args:
        config: The section, with its `kind` (one of `CONTROLLER_KINDS`).
        name: The label in plots and tables.

    Raises:
        ConfigError: An unknown kind, or an unknown or invalid field, naming it.
    """

    def __init__(self, config: dict[str, Any], name: str):
        _check(config)  # an unknown or bad field is refused here, where it is given
        self.config = config
        self.name = name

    @property
    def arm_kind(self) -> str:
        """``"elastic"`` or ``"rigid"``: the arm this controller drives."""
        return CONTROLLER_KINDS[self.config["kind"]]

    def with_overrides(self, **overrides: Any) -> ControllerConfig:
        """A copy with some fields replaced (nested dicts merge).

        Args:
            **overrides: The fields to replace.

        Returns:
            The new config, of the same class and name.

        Raises:
            ConfigError: An unknown or invalid field, naming it.
        """
        return type(self)(merge(self.config, overrides), self.name)

    def build(
        self,
        trajectory: Trajectory | None = None,
        period: float | None = None,
        *,
        arm: Any = None,
        trial: dict[str, Any] | None = None,
        task: Trajectory | None = None,
    ) -> Controller:
        """The controller, bound to a trajectory and a control period, to step from a loop.

        Args:
            trajectory: The trajectory to follow (the paper's catching task by default).
            period: The control period, s: the torque `step` returns is held that long
                (1 ms unless given here or as `trial["period"]`).
            arm: The controller's model of the plant: the tip kinematics of the metrics, the
                starting state, the model of model-based control (the paper's arm by default).
            trial: A `[trial]` section: divergence bounds (`{"bounds": {...}}`), actuator
                limits, RK4 substeps.
            task: The deprecated name of `trajectory`.

        Returns:
            A [`Controller`][cram.Controller].

        Raises:
            ConfigError: An invalid argument, naming it; an arm of the other kind; `period`
                and `trial["period"]` both given and different.
        """
        trajectory = renamed_argument("build", "task", task, "trajectory", trajectory)
        trajectory = trajectory if trajectory is not None else CatchingTask.paper()
        return _cram.Controller(self.config, trajectory.native, period, arm, trial, self.name)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r}, kind={self.config.get('kind')!r})"


def _preset_controller(preset: str) -> dict[str, Any]:
    return _cram.default_config(preset)["controller"]


class Neuroadaptive(ControllerConfig):
    """Neuroadaptive backstepping (85)–(88) for the elastic-joint arm."""

    @classmethod
    def paper(cls, scheme: str = "E", **overrides: Any) -> Neuroadaptive:
        """A scheme of the paper's Table II (or our F) with its gains, fields replaced.

        Args:
            scheme: `"A"` … `"E"` (the paper's), or `"F"` (ours, smooth torques).
            **overrides: Fields of the `[controller]` section to replace, e.g. `beta=0.5`,
                `epsilon=0.1`, `modifications={"robust_term": False}`,
                `networks=[{...}, {...}, {...}]` (nested dicts merge).

        Returns:
            The controller config.

        Raises:
            ValueError: An unknown scheme.
            ConfigError: An unknown or invalid field, naming it (refused here, not at
                `build`).
        """
        label = scheme.strip().upper()
        if label not in SCHEMES:
            raise ValueError(f"`scheme` must be one of {', '.join(SCHEMES)}, got {scheme!r}")
        base = _preset_controller(label)
        if "modifications" in overrides and "scheme" not in overrides:
            # Modifications of its own: no longer the scheme's preset, so it carries no label.
            base.pop("scheme", None)
        return cls(merge(base, overrides), label)


class ModelBased(ControllerConfig):
    """Model-based backstepping with the true functions (63)–(65): the tracking a perfect
    network would give.

    Args:
        config: A whole `[controller]` section to start from (the preset by default).
        name: The label in plots and tables.
        **overrides: Fields to replace (nested dicts merge).

    Raises:
        ConfigError: An unknown or invalid field, naming it.
    """

    def __init__(self, config: dict[str, Any] | None = None, name: str = "model_based", **overrides: Any):
        super().__init__(merge(config or _preset_controller("model_based"), overrides), name)


class MotorPd(ControllerConfig):
    """PD on the motor angles: the industrial baseline (gains `kp`, `kd`).

    Args:
        config: A whole `[controller]` section to start from (the preset by default).
        name: The label in plots and tables.
        **overrides: Fields to replace (nested dicts merge).

    Raises:
        ConfigError: An unknown or invalid field, naming it.
    """

    def __init__(self, config: dict[str, Any] | None = None, name: str = "motor_pd", **overrides: Any):
        super().__init__(merge(config or _preset_controller("motor_pd"), overrides), name)


class RigidNeuroadaptive(ControllerConfig):
    """Neuroadaptive control of the rigid arm (Section 2) with its variants as options:
    ``robust={"kind": "saturation", "d_max": 1.0}``, ``dead_band=0.5``, ``online_learning=False``…

    Args:
        config: A whole `[controller]` section to start from (the preset by default).
        name: The label in plots and tables.
        **overrides: Fields to replace (nested dicts merge).

    Raises:
        ConfigError: An unknown or invalid field, naming it.
    """

    def __init__(
        self, config: dict[str, Any] | None = None, name: str = "rigid_neuroadaptive", **overrides: Any
    ):
        super().__init__(merge(config or _preset_controller("rigid_neuroadaptive"), overrides), name)


class JointPd(ControllerConfig):
    """PD on the joint angles of the rigid arm.

    Args:
        config: A whole `[controller]` section to start from (the preset by default).
        name: The label in plots and tables.
        **overrides: Fields to replace (nested dicts merge).

    Raises:
        ConfigError: An unknown or invalid field, naming it.
    """

    def __init__(self, config: dict[str, Any] | None = None, name: str = "joint_pd", **overrides: Any):
        super().__init__(merge(config or _preset_controller("joint_pd"), overrides), name)


#: The old spellings, kept one release (they warn).
__getattr__ = module_getattr(__name__, CONTROLLER_RENAMES, globals())

__all__ = [
    "Controller",
    "ControllerConfig",
    "CONTROLLER_KINDS",
    "Neuroadaptive",
    "ModelBased",
    "MotorPd",
    "RigidNeuroadaptive",
    "JointPd",
    "SCHEMES",
]
