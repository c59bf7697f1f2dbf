"""Type stubs of the native module `cram._cram` (the PyO3 layer over cram-core)."""

from collections.abc import Sequence
from os import PathLike
from typing import Any, Union, final

import numpy as np
import numpy.typing as npt
from typing_extensions import Self

__version__: str
SCHEMES: tuple[str, ...]
PAPER_SCHEMES: tuple[str, ...]
CONTROLLER_KINDS: tuple[tuple[str, str], ...]
CONTROLLER_LABELS: tuple[tuple[str, str], ...]
RENAMED_PRESETS: tuple[tuple[str, str], ...]
PRESETS: tuple[str, ...]

class CramError(Exception): ...

class ConfigError(CramError, ValueError):
    loc: tuple[str | int, ...]
    line: int | None

class CheckpointError(CramError, ValueError): ...
class CapacityError(CramError, RuntimeError): ...
class BusyError(CramError, RuntimeError): ...

METRIC_FIELDS: tuple[tuple[str, str, bool, str], ...]
LOG_FIELDS: tuple[str, ...]

_Vec = Sequence[float] | npt.ArrayLike
_Path = Union[str, "PathLike[str]"]

@final
class ElasticArm:
    """The planar elastic-joint arm of 1 to 7 links (two by default): Spong's model, each joint a
    spring between motor and link.

    State `(θ, θ̇, φ, φ̇)`: N link angles and N rates, then N motor angles (after the gear) and
    N rates, rad and rad/s. Every parameter defaults to the paper's arm (Table I; extra links
    copy link 2); each is one number per link, and the number of links is the length of the
    arrays given (or `joints`).

    Args:
        link_masses: Rod masses, kg.
        tip_masses: Point masses at each link's end, kg.
        lengths: Link lengths, m.
        motor_inertias: Motor inertias after the gear, kg·m².
        stiffness: Joint stiffnesses, N·m/rad.
        damping: Joint damping, N·m·s/rad.
        gravity: Gravity along −y, m/s² (0: the horizontal plane, as in the paper).
        kind: `"elastic"` or absent, so that `ElasticArm(**arm.params())` works.
        joints: The number of links, 1 to 7, when no array gives it.

    Raises:
        ConfigError: A parameter out of range (a mass or length ≤ 0, …), naming it; more than 7
            joints.
        ValueError: Arrays of different lengths, naming the field and the joint count.
    """
    def __new__(
        cls,
        link_masses: _Vec | None = None,
        tip_masses: _Vec | None = None,
        lengths: _Vec | None = None,
        motor_inertias: _Vec | None = None,
        stiffness: _Vec | None = None,
        damping: _Vec | None = None,
        gravity: float = 0.0,
        kind: str | None = None,
        joints: int | None = None,
    ) -> Self: ...
    def __init__(
        self,
        link_masses: _Vec | None = None,
        tip_masses: _Vec | None = None,
        lengths: _Vec | None = None,
        motor_inertias: _Vec | None = None,
        stiffness: _Vec | None = None,
        damping: _Vec | None = None,
        gravity: float = 0.0,
        kind: str | None = None,
        joints: int | None = None,
    ) -> None: ...
    @staticmethod
    def paper() -> ElasticArm:
        """The paper's arm (Table I), with the joint damping that gives both elastic modes a damping
        ratio of 0.0015.

        Returns:
            The arm.
        """
    @staticmethod
    def from_params(params: dict[str, Any]) -> ElasticArm:
        """The arm of a parameter dict.

        Args:
            params: A dict as `params()` returns it (its `kind`, if there, must be `"elastic"`);
                the number of joints is the length of its per-joint arrays (2 if none is given).

        Returns:
            The arm.

        Raises:
            ConfigError: An unknown or invalid field, naming it; per-joint arrays of different
                lengths, or more than 7 joints.
        """
    def modes(self, theta: _Vec) -> tuple[np.ndarray, np.ndarray]:
        """The elastic modes of the arm linearised about rest at `theta`.

        Args:
            theta: The joint angles, one per joint, rad, at rest.

        Returns:
            `(frequencies, damping_ratios)`: two arrays, Hz and dimensionless, one entry per elastic
            mode (rigid-body modes left out).

        Raises:
            ValueError: A wrong shape or a non-finite number.
            ConfigError: A configuration where the linearisation is not finite.
        """
    def derivative(self, state: _Vec, torque: _Vec) -> np.ndarray:
        """The state derivative `ẋ = f(x, u)` of the arm's equations of motion.

        Args:
            state: The arm's state: 8 numbers `(θ1, θ2, θ̇1, θ̇2, φ1, φ2, φ̇1, φ̇2)` for the elastic
                arm, 4 numbers `(θ1, θ2, θ̇1, θ̇2)` for the rigid arm (rad, rad/s).
            torque: The motor torques `(u1, u2)`, N·m.

        Returns:
            The derivative, of the state's shape.

        Raises:
            ValueError: A wrong shape or a non-finite number, naming the argument; a result that
                is not finite.
        """
    def step(self, state: _Vec, torque: _Vec, h: float, substeps: int = 1) -> np.ndarray:
        """One step of the arm's RK4 integrator with the torque held over it (zero-order hold).

        Args:
            state: The arm's state (8 numbers elastic, 4 rigid; links first, then motors).
            torque: The motor torques `(u1, u2)`, N·m, held for the whole step.
            h: The step length, s (> 0): the control period in a control loop.
            substeps: RK4 steps within `h` (1 to 65536), for a stiff plant at a long period.

        Returns:
            The state after `h`, of the state's shape.

        Raises:
            ValueError: A wrong shape or a non-finite number, naming the argument; a result that
                overflowed.
            ConfigError: `substeps` out of range.
        """
    def simulate(self, state0: _Vec, torques: npt.ArrayLike, h: float, substeps: int = 1) -> np.ndarray:
        """Simulate from `state0` under a sequence of torques, each held for `h`.

        The whole run is in Rust with the GIL released; equal, bit for bit, to repeated `step`.

        Args:
            state0: The starting state (8 numbers elastic, 4 rigid).
            torques: The torques, shape (T, 2), N·m: row k is held over step k.
            h: The step length, s (> 0).
            substeps: RK4 steps within each `h` (1 to 65536).

        Returns:
            The states, shape (T + 1, 8) or (T + 1, 4): `state0` first.

        Raises:
            ValueError: A wrong shape or a non-finite number, naming the argument; a result that
                overflowed.
            ConfigError: `substeps` out of range.
        """
    def mass_matrix(self, theta: _Vec) -> np.ndarray:
        """The links' mass matrix `M(θ)`.

        Args:
            theta: The joint angles `(θ1, θ2)`, rad (θ2 relative to link 1).

        Returns:
            `M(θ)`, shape (2, 2), kg·m².

        Raises:
            ValueError: A wrong shape or a non-finite number.
        """
    def tip(self, theta: _Vec) -> np.ndarray:
        """The tip position of the arm at joint angles `theta`.

        Args:
            theta: The joint angles `(θ1, θ2)`, rad.

        Returns:
            The tip `(x, y)`, m, in the base frame.

        Raises:
            ValueError: A wrong shape or a non-finite number.
        """
    def jacobian(self, theta: _Vec) -> np.ndarray:
        """The tip Jacobian `∂(x, y)/∂θ` at joint angles `theta`.

        Args:
            theta: The joint angles `(θ1, θ2)`, rad.

        Returns:
            The Jacobian, shape (2, 2), m/rad: the tip velocity is `J @ θ̇`.

        Raises:
            ValueError: A wrong shape or a non-finite number.
        """
    def energy(self, state: _Vec) -> float:
        """The arm's total energy in `state`: kinetic, spring (elastic arm) and gravity.

        Args:
            state: The arm's state (8 numbers elastic, 4 rigid).

        Returns:
            The energy, J.

        Raises:
            ValueError: A wrong shape or a non-finite number.
        """
    def params(self) -> dict[str, Any]:
        """The arm's parameters, the `[arm]` section of an experiment config.

        Returns:
            A dict with `kind` and every parameter; `ElasticArm(**arm.params())` (or `RigidArm`)
            rebuilds the arm, and so does `from_params`.
        """
    @property
    def joints(self) -> int:
        """The number of joints."""

@final
class RigidArm:
    """The planar arm with rigid joints (the paper's Section 2), of 1 to 7 links (two by default).

    State `(θ, θ̇)`: N joint angles, then N rates, rad and rad/s; the equations are
    `(M(θ) + J) θ̈ + f(θ, θ̇) = u`. Every parameter defaults to the paper's arm (extra links
    copy link 2); each is one number per link, and the number of links is the length of the
    arrays given (or `joints`).

    Args:
        link_masses: Rod masses, kg.
        tip_masses: Point masses at each link's end, kg.
        lengths: Link lengths, m.
        motor_inertias: Motor inertias after the gear, kg·m² (they add to `M`).
        gravity: Gravity along −y, m/s².
        kind: `"rigid"` or absent, so that `RigidArm(**arm.params())` works.
        joints: The number of links, 1 to 7, when no array gives it.

    Raises:
        ConfigError: A parameter out of range, naming it; more than 7 joints.
        ValueError: Arrays of different lengths, naming the field and the joint count.
    """
    def __new__(
        cls,
        link_masses: _Vec | None = None,
        tip_masses: _Vec | None = None,
        lengths: _Vec | None = None,
        motor_inertias: _Vec | None = None,
        gravity: float = 0.0,
        kind: str | None = None,
        joints: int | None = None,
    ) -> Self: ...
    def __init__(
        self,
        link_masses: _Vec | None = None,
        tip_masses: _Vec | None = None,
        lengths: _Vec | None = None,
        motor_inertias: _Vec | None = None,
        gravity: float = 0.0,
        kind: str | None = None,
        joints: int | None = None,
    ) -> None: ...
    @staticmethod
    def paper() -> RigidArm:
        """The paper's arm (Table I) with stiff joints; the motor inertias add to `M`.

        Returns:
            The arm.
        """
    @staticmethod
    def from_params(params: dict[str, Any]) -> RigidArm:
        """The arm of a parameter dict.

        Args:
            params: A dict as `params()` returns it (its `kind`, if there, must be `"rigid"`);
                the number of joints is the length of its per-joint arrays (2 if none is given).

        Returns:
            The arm.

        Raises:
            ConfigError: An unknown or invalid field, naming it; per-joint arrays of different
                lengths, or more than 7 joints.
        """
    def derivative(self, state: _Vec, torque: _Vec) -> np.ndarray:
        """The state derivative `ẋ = f(x, u)` of the arm's equations of motion.

        Args:
            state: The arm's state: 8 numbers `(θ1, θ2, θ̇1, θ̇2, φ1, φ2, φ̇1, φ̇2)` for the elastic
                arm, 4 numbers `(θ1, θ2, θ̇1, θ̇2)` for the rigid arm (rad, rad/s).
            torque: The motor torques `(u1, u2)`, N·m.

        Returns:
            The derivative, of the state's shape.

        Raises:
            ValueError: A wrong shape or a non-finite number, naming the argument; a result that
                is not finite.
        """
    def step(self, state: _Vec, torque: _Vec, h: float, substeps: int = 1) -> np.ndarray:
        """One step of the arm's RK4 integrator with the torque held over it (zero-order hold).

        Args:
            state: The arm's state (8 numbers elastic, 4 rigid; links first, then motors).
            torque: The motor torques `(u1, u2)`, N·m, held for the whole step.
            h: The step length, s (> 0): the control period in a control loop.
            substeps: RK4 steps within `h` (1 to 65536), for a stiff plant at a long period.

        Returns:
            The state after `h`, of the state's shape.

        Raises:
            ValueError: A wrong shape or a non-finite number, naming the argument; a result that
                overflowed.
            ConfigError: `substeps` out of range.
        """
    def simulate(self, state0: _Vec, torques: npt.ArrayLike, h: float, substeps: int = 1) -> np.ndarray:
        """Simulate from `state0` under a sequence of torques, each held for `h`.

        The whole run is in Rust with the GIL released; equal, bit for bit, to repeated `step`.

        Args:
            state0: The starting state (8 numbers elastic, 4 rigid).
            torques: The torques, shape (T, 2), N·m: row k is held over step k.
            h: The step length, s (> 0).
            substeps: RK4 steps within each `h` (1 to 65536).

        Returns:
            The states, shape (T + 1, 8) or (T + 1, 4): `state0` first.

        Raises:
            ValueError: A wrong shape or a non-finite number, naming the argument; a result that
                overflowed.
            ConfigError: `substeps` out of range.
        """
    def mass_matrix(self, theta: _Vec) -> np.ndarray:
        """The links' mass matrix `M(θ)`.

        Args:
            theta: The joint angles `(θ1, θ2)`, rad (θ2 relative to link 1).

        Returns:
            `M(θ)`, shape (2, 2), kg·m².

        Raises:
            ValueError: A wrong shape or a non-finite number.
        """
    def tip(self, theta: _Vec) -> np.ndarray:
        """The tip position of the arm at joint angles `theta`.

        Args:
            theta: The joint angles `(θ1, θ2)`, rad.

        Returns:
            The tip `(x, y)`, m, in the base frame.

        Raises:
            ValueError: A wrong shape or a non-finite number.
        """
    def jacobian(self, theta: _Vec) -> np.ndarray:
        """The tip Jacobian `∂(x, y)/∂θ` at joint angles `theta`.

        Args:
            theta: The joint angles `(θ1, θ2)`, rad.

        Returns:
            The Jacobian, shape (2, 2), m/rad: the tip velocity is `J @ θ̇`.

        Raises:
            ValueError: A wrong shape or a non-finite number.
        """
    def energy(self, state: _Vec) -> float:
        """The arm's total energy in `state`: kinetic, spring (elastic arm) and gravity.

        Args:
            state: The arm's state (8 numbers elastic, 4 rigid).

        Returns:
            The energy, J.

        Raises:
            ValueError: A wrong shape or a non-finite number.
        """
    def params(self) -> dict[str, Any]:
        """The arm's parameters, the `[arm]` section of an experiment config.

        Returns:
            A dict with `kind` and every parameter; `ElasticArm(**arm.params())` (or `RigidArm`)
            rebuilds the arm, and so does `from_params`.
        """
    @property
    def joints(self) -> int:
        """The number of joints."""

@final
class UrdfArm:
    @staticmethod
    def from_urdf(
        path: str | PathLike[str],
        base: str | None = None,
        tip: str | None = None,
        *,
        stiffness: float | _Vec,
        motor_inertia: float | _Vec,
        damping: float | _Vec | None = None,
        gravity: tuple[float, float, float] = ...,
        effort_limits: bool = True,
        velocity_limits: bool = True,
    ) -> UrdfArm: ...
    @staticmethod
    def from_urdf_string(
        text: str,
        base: str | None = None,
        tip: str | None = None,
        *,
        stiffness: float | _Vec,
        motor_inertia: float | _Vec,
        damping: float | _Vec | None = None,
        gravity: tuple[float, float, float] = ...,
        effort_limits: bool = True,
        velocity_limits: bool = True,
    ) -> UrdfArm: ...
    @property
    def joints(self) -> int: ...
    @property
    def joint_names(self) -> list[str]: ...
    @property
    def links(self) -> tuple[str, str]: ...
    @property
    def effort_limits(self) -> np.ndarray: ...
    @property
    def torque_limit(self) -> np.ndarray | None: ...
    @property
    def velocity_limits(self) -> np.ndarray: ...
    @property
    def speed_limit(self) -> np.ndarray | None: ...
    @property
    def position_limits(self) -> np.ndarray: ...
    def mass_matrix(self, theta: _Vec) -> np.ndarray: ...
    def bias_forces(self, theta: _Vec, theta_dot: _Vec) -> np.ndarray: ...
    def inverse_dynamics(self, theta: _Vec, theta_dot: _Vec, theta_ddot: _Vec) -> np.ndarray: ...
    def forward_dynamics(self, theta: _Vec, theta_dot: _Vec, torque: _Vec) -> np.ndarray: ...
    def tip(self, theta: _Vec) -> np.ndarray: ...
    def equilibrium(self, theta: _Vec) -> np.ndarray: ...
    def energy(self, state: _Vec) -> float: ...
    def simulate(self, x0: _Vec, torques: npt.ArrayLike, period: float, substeps: int = 1) -> np.ndarray: ...

@final
class Cram:
    """A CMAC-RBF Associative Memory: a CMAC whose cells carry radial basis functions.

    The index input selects one cell per layer (cells of `cell_sizes`, layers displaced by
    `offsets`); within a cell an RBF over the state input weights it; the output is the
    normalised weighted sum. `predict` and `basis` only read the memory; `learn` enters cells
    (creating them, moving their RBF centres) and takes one LMS step. Cells live in a sparse
    memory: only those visited are stored.

    Args:
        index_dim: Inputs that select the cells (the desired trajectory in the controllers).
        state_dim: Inputs of the RBFs (0: a plain CMAC over the index input).
        outputs: Outputs per evaluation.
        cell_sizes: Cell size along each index input (`index_dim` numbers).
        layers: Layers `L`: the cells active at each input.
        offsets: `"uniform"` (Albus) or `"asymmetric"` displacement of the layers.
        basis: `"cram"` (spline × RBF), `"cmac"` (spline alone) or `"binary"` (Albus's cells).
        sigma: RBF width over the state input.
        max_cells: The most cells the memory may store; an evaluation past it fails.
        reserve_cells: Cells preallocated, so that learning allocates nothing until that many exist.

    Raises:
        ConfigError: A size, width or option out of range, naming it.
    """
    def __new__(
        cls,
        index_dim: int,
        state_dim: int,
        outputs: int,
        cell_sizes: _Vec,
        layers: int = 25,
        offsets: str = "uniform",
        basis: str = "cram",  # "cram", "cmac" or "binary"
        sigma: float = 0.1,
        max_cells: int = ...,
        reserve_cells: int = 4096,
    ) -> Self: ...
    def __init__(
        self,
        index_dim: int,
        state_dim: int,
        outputs: int,
        cell_sizes: _Vec,
        layers: int = 25,
        offsets: str = "uniform",
        basis: str = "cram",  # "cram", "cmac" or "binary"
        sigma: float = 0.1,
        max_cells: int = ...,
        reserve_cells: int = 4096,
    ) -> None: ...
    def config(self) -> dict[str, Any]:
        """The network's configuration.

        Returns:
            A dict of the constructor's arguments.
        """
    def predict(self, index_input: npt.ArrayLike, state_input: npt.ArrayLike | None = None) -> np.ndarray:
        """The output `Γŵ` at an input, changing nothing.

        Cells not stored yet count as fresh: zero weights, centre at the state input.

        Args:
            index_input: Shape (index_dim,), or (N, index_dim) for N inputs.
            state_input: Shape (state_dim,) or (N, state_dim); None when `state_dim` is 0.

        Returns:
            Shape (outputs,), or (N, outputs) for N inputs.

        Raises:
            ValueError: A wrong shape or a non-finite number, naming the argument.
        """
    def basis(
        self, index_input: npt.ArrayLike, state_input: npt.ArrayLike | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """The active cells and the normalised basis at one input, changing nothing.

        Args:
            index_input: Shape (index_dim,).
            state_input: Shape (state_dim,); None when `state_dim` is 0.

        Returns:
            `(cells, basis)`: the active cell of each layer (-1 where it is not stored yet) and its
            basis value, each of shape (layers,).

        Raises:
            ValueError: A wrong shape or a non-finite number, naming the argument.
        """
    def learn(
        self,
        index_input: npt.ArrayLike,
        state_input: npt.ArrayLike | None,
        target: npt.ArrayLike,
        rate: float,
    ) -> np.ndarray:
        """One LMS step toward `target` at an input: `w += rate · F̄ (target − Γŵ)`.

        Enters the active cells (creating them, moving their RBF centres). Batched inputs take one
        step per row, in order.

        Args:
            index_input: Shape (index_dim,), or (N, index_dim).
            state_input: Shape (state_dim,) or (N, state_dim); None when `state_dim` is 0.
            target: Shape (outputs,), or (N, outputs).
            rate: The learning rate, ≥ 0.

        Returns:
            The output before the step, shaped as `target`.

        Raises:
            ValueError: A wrong shape, a non-finite number or a negative `rate`, naming the argument.
            ConfigError: An update that would overflow (refused).
            CapacityError: The memory is full (`max_cells`).
        """
    @property
    def stored_cells(self) -> int:
        """Cells stored so far."""
    @property
    def weight_norm(self) -> float:
        """The Euclidean norm of all weights."""
    def save(self, path: _Path) -> None:
        """Write the network to a versioned, checksummed file, atomically.

        Args:
            path: The file to write.

        Raises:
            OSError: The file cannot be written.
        """
    @staticmethod
    def load(path: _Path) -> Cram:
        """A network saved with `save`, restored exactly.

        Args:
            path: The file to read.

        Returns:
            The network.

        Raises:
            CheckpointError: A damaged, foreign or future-version file.
            OSError: The file cannot be read.
        """

@final
class Trajectory:
    @staticmethod
    def from_config(config: dict[str, Any]) -> Trajectory: ...
    @staticmethod
    def sampled(
        sample_period: float,
        theta: npt.ArrayLike,
        theta_dot: npt.ArrayLike,
        theta_ddot: npt.ArrayLike,
        hold_start: float | None = None,
    ) -> Trajectory: ...
    @property
    def duration(self) -> float: ...
    @property
    def hold_start(self) -> float | None: ...
    @property
    def joints(self) -> int: ...
    def config(self) -> dict[str, Any]: ...
    def sample(self, times: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...

@final
class Learner:
    def __new__(cls, config: ExperimentConfig | dict[str, Any]) -> Self: ...
    def __init__(self, config: ExperimentConfig | dict[str, Any]) -> None: ...
    @staticmethod
    def from_parts(
        arm: ElasticArm | RigidArm | UrdfArm,
        trajectory: Trajectory,
        controller: dict[str, Any] | Controller,
        trial: dict[str, Any] | None = None,
        name: str | None = None,
    ) -> Learner: ...
    def run_trial(
        self, log: bool = False, stop: Any | None = None
    ) -> tuple[dict[str, Any], dict[str, np.ndarray] | None]: ...
    def config(self) -> dict[str, Any]: ...
    def config_toml(self) -> str: ...
    @property
    def joints(self) -> int: ...
    @property
    def trials_run(self) -> int: ...
    @property
    def stored_cells(self) -> int: ...
    @property
    def weight_norm(self) -> float: ...
    def history(self) -> list[dict[str, Any]]: ...
    def save(self, path: _Path) -> None: ...
    @staticmethod
    def load(path: _Path) -> Learner: ...

@final
class Controller:
    """A controller bound to its trajectory and control period, stepped from any loop that
    integrates a plant, for an arm of 1 to 7 joints.

    Built by `ControllerConfig.build` (or from a config dict here). State `x` of an arm of N
    joints: elastic `(θ, θ̇, φ, φ̇)` (4 N numbers: links, then motors), rigid `(θ, θ̇)` (2 N).
    `step` learns; `evaluate` changes nothing; `reset` begins a trial and keeps what is
    learned. On the same plant, a loop of `step` and the arm's `step` reproduces `Learner.run`
    bit for bit.

    Args:
        config: A controller config dict with its `kind` (a `[controller]` section); per-joint
            gains given as one number, or as equal numbers (the presets'), fit any arm.
        trajectory: The trajectory to follow (`Trajectory.native`): its joints are the arm's.
        period: The control period, s: the torque is held that long.
        arm: The controller's model of the plant: the tip kinematics of the metrics, the
            starting state, the model of model-based control (the paper's arm by default).
        trial: A `[trial]` section: divergence bounds, RK4 substeps.
        name: A label for plots and tables.
        task: The deprecated name of `trajectory` (warns).

    Raises:
        ConfigError: An invalid config, naming the field; a controller for the other kind of
            arm.
        ValueError: An arm and a trajectory of different joint counts; a per-joint gain of
            another length.
    """

    def __new__(
        cls,
        config: dict[str, Any],
        trajectory: Trajectory | None = None,
        period: float | None = None,
        arm: ElasticArm | RigidArm | UrdfArm | None = None,
        trial: dict[str, Any] | None = None,
        name: str | None = None,
        *,
        task: Trajectory | None = None,
    ) -> Self: ...
    def __init__(
        self,
        config: dict[str, Any],
        trajectory: Trajectory | None = None,
        period: float | None = None,
        arm: ElasticArm | RigidArm | UrdfArm | None = None,
        trial: dict[str, Any] | None = None,
        name: str | None = None,
        *,
        task: Trajectory | None = None,
    ) -> None: ...
    def reset(self) -> None:
        """Begin a trial: forget the previous period and restart the metrics; keep what is learned."""
    def step(self, t: float, x: _Vec, desired: _Vec | None = None) -> np.ndarray:
        """The torque for the control period starting at `t`, learning from it.

        The period counts in `metrics()`. The desired motion is the trajectory's at `t`, or
        `desired` when given.

        Args:
            t: The time in the trial, s, from 0 to the trajectory's end.
            x: The measured state (4 N numbers elastic, 2 N rigid; links first, then motors).
            desired: `(θ_d, θ̇_d, θ̈_d)` flat (3 N numbers) to use in place of the trajectory's
                sample; with it, `t` may lie past the trajectory's end.

        Returns:
            The torque, one per joint, N·m, to hold for one period.

        Raises:
            ValueError: A wrong shape (naming the argument and the joint count) or a non-finite
                number; a `t` outside the trajectory without `desired`; a torque that is not
                finite.
            CapacityError: A network's memory is full.
        """
    def evaluate(self, t: float, x: _Vec, desired: _Vec | None = None) -> np.ndarray:
        """The torque `step` would return, changing nothing: no learning, no memory of the period, no
        metrics.

        The same control period as `step` (the actuator's limits included) on a copy. Copies the
        networks: slower than `step`.

        Args:
            t: The time in the trial, s, from 0 to the trajectory's end.
            x: The measured state (4 N numbers elastic, 2 N rigid).
            desired: The desired sample to use in place of the trajectory's, as for `step`.

        Returns:
            The torque, one per joint, N·m.

        Raises:
            ValueError: A wrong shape or a non-finite number, naming the argument; a `t` outside
                the trajectory without `desired`.
        """
    def initial_state(self) -> np.ndarray:
        """Where a trial begins: the arm model at rest at the trajectory's first sample (motors at `φ
        = θ` with no gravity).

        Returns:
            The state, 4 N numbers (elastic) or 2 N (rigid).
        """
    def metrics(self) -> dict[str, Any]:
        """The metrics of the trial since `reset()`.

        Returns:
            A dict with the keys of `Learner.history()` entries: `status`, `message` and every
            metric of `cram.METRICS`.
        """
    @property
    def period(self) -> float:
        """The control period, s."""
    @property
    def steps(self) -> int:
        """Control periods in one trial of the trajectory."""
    @property
    def kind(self) -> str:
        """The controller kind (`kind` of its config)."""
    @property
    def name(self) -> str:
        """The label given at build time."""
    @property
    def joints(self) -> int:
        """The number of joints of the arm it drives."""
    @property
    def state_size(self) -> int:
        """Length of the state vector `x`: 4 N for the elastic arm, 2 N for the rigid arm."""
    @property
    def stored_cells(self) -> int:
        """Cells stored over all networks."""
    @property
    def weight_norm(self) -> float:
        """The norm of all weights."""
    def networks(self) -> list[Cram]:
        """Copies of the networks, to inspect with `Cram.predict`, `basis` and `stored_cells`.

        Returns:
            Γ1, Γ2, Γ3 for the elastic schemes; Γ for the rigid one; none for the baselines.
        """
    def weights(self) -> list[np.ndarray]:
        """The weights of each network.

        Returns:
            One array per network, shape (stored cells, outputs), cells in the order they were
            created.
        """
    def controller_config(self) -> dict[str, Any]:
        """The controller's config.

        Returns:
            A dict with its `kind`: the `[controller]` section.
        """
    def config(self) -> dict[str, Any]:
        """The whole experiment config this controller was built from (its arm is the controller's
        model).

        Returns:
            A complete experiment config dict.
        """
    def save(self, path: _Path) -> None:
        """Write the config and everything learned, atomically (the learner's checkpoint format,
        without history). The bytes are taken first and the controller let go before the file
        is written (with the GIL released), so another thread may step it meanwhile: the file
        holds the state at the call.

        Args:
            path: The file to write.

        Raises:
            OSError: The file cannot be written.
        """
    @staticmethod
    def load(path: _Path) -> Controller:
        """A controller restored from `save` (or from a learner's checkpoint), exactly; it begins a
        trial.

        Args:
            path: The file to read.

        Returns:
            The controller.

        Raises:
            CheckpointError: A damaged, foreign or future-version file, or one whose config does
                not match its contents.
            OSError: The file cannot be read.
        """

def default_config(preset: str) -> dict[str, Any]: ...
def config_from_toml(text: str) -> dict[str, Any]: ...
def config_to_toml(config: dict[str, Any]) -> str: ...
def configs_from_toml(text: str) -> list[dict[str, Any]]: ...
def configs_to_toml(configs: Sequence[ExperimentConfig | dict[str, Any]]) -> str: ...
def check_controller(config: dict[str, Any]) -> None:
    """Check a controller section (with its `kind`) as building would, on the paper's arm of
    its kind with as many joints as its per-joint gains give, allocating no network.

    Raises:
        ConfigError: An unknown kind, or an unknown or invalid field, naming it.
    """

def normalize_config(config: dict[str, Any]) -> dict[str, Any]: ...
def write_atomic(path: str, data: bytes, durable: bool = True) -> None: ...
def trial_steps(duration: float, period: float) -> int: ...
def experiments_from_toml(text: str, file: _Path | None = None) -> list[ExperimentConfig]: ...
def config_schema() -> dict[str, Any]: ...
def builds() -> int: ...

@final
class ExperimentConfig:
    """A complete, checked experiment config (the core's own); immutable."""

    def __new__(cls, data: dict[str, Any] | None = None) -> Self: ...
    def __init__(self, data: dict[str, Any] | None = None) -> None: ...
    @staticmethod
    def preset(name: str) -> ExperimentConfig: ...
    @staticmethod
    def from_toml(text: str, base_dir: _Path | None = None) -> ExperimentConfig: ...
    def to_toml(self) -> str: ...
    def to_dict(self) -> dict[str, Any]: ...
    def replace(self, **fields: Any) -> ExperimentConfig: ...
    def validate(self) -> None: ...
    @property
    def name(self) -> str: ...
    @property
    def trials(self) -> int: ...
    @property
    def controller_kind(self) -> str: ...
    @property
    def joints(self) -> int: ...
    def __eq__(self, value: object, /) -> bool: ...
