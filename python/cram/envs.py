"""Gymnasium environments (the ``gym`` extra: ``pip install 'cram-control[gym]'``).

``cram/ElasticArmCatch-v0`` ([`ElasticArmCatchEnv`][cram.envs.ElasticArmCatchEnv]): the paper's
elastic two-link arm on the catching task, one control period per step; or any elastic arm of
N = 1 to 7 joints (``arm=``) on a joint-space trajectory of N joints (``trajectory=``).

- **Observation** (7N,): the measured state ``(θ, θ̇, φ, φ̇)`` (4N numbers; for the paper's arm
  ``(θ1, θ2, θ̇1, θ̇2, φ1, φ2, φ̇1, φ̇2)``) and the desired sample ``(θ_d, θ̇_d, θ̈_d)`` (3N) at
  the current time.
- **Action** (N,) in [−1, 1]: the motor torques as fractions of ``torque_limit``, held for one
  period (values outside are clipped). The default, 128 N·m, is above the peaks of schemes
  A–E on the paper's catching task (about 100 N·m) and a power of two, so that ``u / limit`` scales
  back to ``u`` exactly.
- **Reward**: ``−(‖tip − tip_d‖² + c·‖u − u_prev‖²)`` after the period, tip error in m,
  torque increment in N·m, ``c = increment_weight``.
- **terminated** when the arm diverges (a joint error beyond ``max_joint_error``, a rate
  beyond ``max_rate``, or a state that overflowed); **truncated** at the end of the trajectory.
  Either way the episode is over: ``step`` then raises until ``reset``. An action that is
  not N finite numbers is a ``ValueError`` and changes nothing.
- An episode has at most `MAX_STEPS` periods (the limit of the core's trials); the
  desired motion is sampled period by period, so nothing is allocated per episode.
- ``reset(seed=…)`` starts at rest at the trajectory's start with the link and motor angles
  perturbed by ``initial_noise`` (rad, normal); the same seed gives the same episode.

The arm is integrated by cram's RK4 ([`cram.ElasticArm.step()`][cram.ElasticArm.step]). The cram
controller can act as the policy (``examples/gym_scheme_e.py``):

```python
env = gymnasium.make("cram/ElasticArmCatch-v0")
ctl = cram.Neuroadaptive.paper("E").build(env.unwrapped.trajectory, period=env.unwrapped.period)
obs, info = env.reset(seed=0)
ctl.reset()
done = False
while not done:
    u = ctl.step(info["time"], obs[:8], obs[8:])
    obs, reward, terminated, truncated, info = env.step(u / env.unwrapped.torque_limit)
    done = terminated or truncated
```
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from . import _cram
from ._cram import ElasticArm
from ._deprecated import renamed_argument, warn
from .trajectories import CatchingTask, Trajectory

ENV_ID = "cram/ElasticArmCatch-v0"
"""The id the environment is registered under."""

#: Most control periods of one episode: the most the core runs in one trial.
MAX_STEPS = 10_000_000


class ElasticArmCatchEnv(gymnasium.Env[np.ndarray, np.ndarray]):
    """The elastic two-link arm on a trajectory (the paper's catching task by default), one control
    period per step; see the module's documentation for spaces, reward and episode ends.

    Made by `gymnasium.make("cram/ElasticArmCatch-v0", **options)` with these options.

    Args:
        trajectory: The trajectory of every episode (the paper's catching task by default).
        arm: The plant (the paper's elastic arm by default; an elastic arm).
        period: The control period, s: one `step` integrates the arm this long.
        torque_limit: The torque of an action of ±1, N·m.
        increment_weight: The weight `c` of the torque increment in the reward.
        initial_noise: The standard deviation of the perturbation of the starting link and
            motor angles, rad.
        max_joint_error: The joint error that ends an episode as diverged, rad.
        max_rate: The joint rate that ends an episode as diverged, rad/s.
        render_mode: Must be None: the environment has no render modes (given for
            ``gymnasium.make(..., render_mode=...)``, which passes it on).
        task: The deprecated name of `trajectory`.

    Raises:
        ValueError: An option out of range (a period giving more than `MAX_STEPS`
            periods, a render mode), naming it.
        TypeError: An arm that is not a `cram.ElasticArm`.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        trajectory: Trajectory | None = None,
        arm: ElasticArm | None = None,
        period: float = 1e-3,
        torque_limit: float = 128.0,
        increment_weight: float = 1e-4,
        initial_noise: float = 1e-3,
        max_joint_error: float = 1.0,
        max_rate: float = 50.0,
        render_mode: str | None = None,
        *,
        task: Trajectory | None = None,
    ):
        if render_mode is not None:
            raise ValueError(
                f"`render_mode` {render_mode!r}: this environment does not render (it has no render modes)"
            )
        if arm is not None and not isinstance(arm, ElasticArm):
            raise TypeError(
                "`arm` must be a cram.ElasticArm (this environment is the elastic arm's), "
                f"got {type(arm).__name__}"
            )
        self.render_mode = None
        for name, value in [
            ("period", period),
            ("torque_limit", torque_limit),
            ("max_joint_error", max_joint_error),
            ("max_rate", max_rate),
        ]:
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"`{name}` must be finite and > 0, got {value}")
        for name, value in [("increment_weight", increment_weight), ("initial_noise", initial_noise)]:
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"`{name}` must be finite and >= 0, got {value}")
        trajectory = renamed_argument("ElasticArmCatchEnv", "task", task, "trajectory", trajectory)
        self.trajectory = trajectory if trajectory is not None else CatchingTask.paper()
        self.arm = arm if arm is not None else ElasticArm.paper()
        self.period = float(period)
        self.torque_limit = float(torque_limit)
        self.increment_weight = float(increment_weight)
        self.initial_noise = float(initial_noise)
        self.max_joint_error = float(max_joint_error)
        self.max_rate = float(max_rate)
        periods = self.trajectory.duration / self.period
        if not periods <= MAX_STEPS:
            raise ValueError(
                f"`period` = {period:g} s gives {periods:.3g} periods for the "
                f"{self.trajectory.duration:g} s trajectory, "
                f"more than the {MAX_STEPS:.0e} an episode may have"
            )
        #: Control periods in one episode: the trajectory's duration over the period, counted as
        #: the core counts a trial's periods (halves round up, not to even).
        self.steps = _cram.trial_steps(self.trajectory.duration, self.period)
        n = self.joints = self.arm.joints
        if self.trajectory.joints != n:
            raise ValueError(
                f"the arm has {n} joints but the trajectory {self.trajectory.joints}: "
                "give a trajectory of one angle per joint"
            )
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(7 * n,), dtype=np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)
        self._x = np.zeros(4 * n)
        self._u = np.zeros(n)
        self._k = 0
        self._over = True  # until reset
        self._desired_k = self._sample(0)

    def _sample(self, k: int) -> np.ndarray:
        """The desired sample (θ_d, θ̇_d, θ̈_d) at period ``k`` (3N,)."""
        theta, theta_dot, theta_ddot = self.trajectory.sample(np.array([k * self.period]))
        return np.concatenate([theta[0], theta_dot[0], theta_ddot[0]])

    @property
    def task(self) -> Trajectory:
        """The deprecated name of `trajectory`."""
        warn("ElasticArmCatchEnv.task", "ElasticArmCatchEnv.trajectory")
        return self.trajectory

    @property
    def time(self) -> float:
        """Time of the current observation, s."""
        return self._k * self.period

    def _observation(self) -> np.ndarray:
        return np.concatenate([self._x, self._desired_k])

    def _info(self) -> dict[str, Any]:
        return {"time": self.time, "torque": self._u.copy()}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self._desired_k = self._sample(0)
        n = self.joints
        theta0 = self._desired_k[:n]
        noise = (
            self.np_random.normal(0.0, self.initial_noise, size=2 * n)
            if self.initial_noise > 0
            else np.zeros(2 * n)
        )
        self._x = np.concatenate([theta0 + noise[:n], np.zeros(n), theta0 + noise[n:], np.zeros(n)])
        self._u = np.zeros(n)
        self._k = 0
        self._over = False
        return self._observation(), self._info()

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._over:
            raise RuntimeError("the episode has ended (or not started): call reset()")
        n = self.joints
        try:
            a = np.asarray(action, dtype=np.float64).reshape(n)
        except (TypeError, ValueError):
            raise ValueError(f"the action must be {n} numbers (one per joint), got {action!r}") from None
        if not np.all(np.isfinite(a)):
            raise ValueError(f"the action must be finite, got {a}")
        u = np.clip(a, -1.0, 1.0) * self.torque_limit
        try:
            x = self.arm.step(self._x, u, self.period)
            overflowed = False
        except ValueError:  # the inputs are finite: the state overflowed; keep the last finite one
            x, overflowed = self._x, True
        self._k += 1
        self._desired_k = self._sample(self._k)
        increment = u - self._u
        self._x, self._u = x, u
        tip_error = self.arm.tip(x[:n]) - self.arm.tip(self._desired_k[:n])
        reward = -float(tip_error @ tip_error + self.increment_weight * (increment @ increment))
        joint_error = np.max(np.abs(x[:n] - self._desired_k[:n]))
        rate = max(np.max(np.abs(x[n : 2 * n])), np.max(np.abs(x[3 * n : 4 * n])))
        terminated = bool(overflowed or joint_error > self.max_joint_error or rate > self.max_rate)
        truncated = bool(self._k >= self.steps and not terminated)
        self._over = terminated or truncated
        return self._observation(), reward, terminated, truncated, self._info()


def _register() -> None:
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="cram.envs:ElasticArmCatchEnv")


_register()

__all__ = ["ElasticArmCatchEnv", "ENV_ID", "MAX_STEPS"]
