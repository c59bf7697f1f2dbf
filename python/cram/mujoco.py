"""The elastic two-link arm built in MuJoCo, stepped in cram's state layout, so that a cram
controller can drive it (``pip install 'cram-control[mujoco]'``).

The model is written in MJCF from an arm's parameters (`cram.ElasticArm.params()`): two link
hinges in the horizontal plane, two rotor hinges (Spong's assumption: a rotor's kinetic energy
is that of its own spin), each rotor coupled to its link by a fixed tendon `θ_i − φ_i` with the
joint's stiffness and damping. MuJoCo integrates it with its RK4, one `mj_step` per control
period, the torque held over the step (applied to the rotor hinges).

```python
from cram.mujoco import MujocoArm

plant = cram.ElasticArm.paper()
ctl = cram.Neuroadaptive.paper("C").build(cram.CatchingTask.paper(), period=1e-3, arm=plant)
arm = MujocoArm(plant.params(), ctl.period)
arm.reset(ctl.initial_state())
for k in range(ctl.steps):
    arm.step(ctl.step(k * ctl.period, arm.state()))
```

MuJoCo's model and cram's agree: 500 open-loop steps match cram's RK4 to 1e-9 rad, and a
trial's RMS tip error agrees with `cram.Learner`'s to about 1e-14 relative under schemes C and F.
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: The joints of the model in cram's order: links, then rotors.
JOINTS = ("theta0", "theta1", "phi0", "phi1")


def _f(v: float) -> str:
    """A number for the MJCF, exactly (shortest round-trip repr)."""
    return repr(float(v))


def _link_inertial(mass: float, tip_mass: float, length: float) -> str:
    """A uniform rod with a point mass at its tip, as one body: mass, centre and inertia."""
    total = mass + tip_mass
    com = (mass * length / 2 + tip_mass * length) / total
    izz = mass * length**2 / 3 + tip_mass * length**2 - total * com**2
    return f'<inertial pos="{_f(com)} 0 0" mass="{_f(total)}" diaginertia="{_f(izz)} {_f(izz)} {_f(izz)}"/>'


def mjcf(params: dict[str, Any], period: float) -> str:
    """The elastic two-link arm of ``params`` in MJCF.

    Args:
        params: The arm's parameters, as `cram.ElasticArm.params()` gives them.
        period: The time step of the model (the control period), s.

    Returns:
        The MJCF text.

    Raises:
        ValueError: An arm with gravity (this model lies in the horizontal plane).
    """
    if params.get("gravity", 0.0) != 0.0:
        raise ValueError("this model is of the arm in the horizontal plane (gravity = 0)")
    m, mt, lengths = params["link_masses"], params["tip_masses"], params["lengths"]
    inertias, stiffness, damping = params["motor_inertias"], params["stiffness"], params["damping"]
    rotors = "".join(
        f'<body name="rotor{i}"><joint name="phi{i}" type="hinge" axis="0 0 1"/>'
        f'<inertial pos="0 0 0" mass="1" diaginertia="{" ".join([_f(inertias[i])] * 3)}"/></body>'
        for i in range(2)
    )
    tendons = "".join(
        f'<fixed name="spring{i}" stiffness="{_f(stiffness[i])}" damping="{_f(damping[i])}" springlength="0">'
        f'<joint joint="theta{i}" coef="1"/><joint joint="phi{i}" coef="-1"/></fixed>'
        for i in range(2)
    )
    return f"""
<mujoco model="elastic-two-link">
  <option timestep="{_f(period)}" integrator="RK4" gravity="0 0 0">
    <flag contact="disable" constraint="disable"/>
  </option>
  <worldbody>
    <body name="link0"><joint name="theta0" type="hinge" axis="0 0 1"/>
      {_link_inertial(m[0], mt[0], lengths[0])}
      <body name="link1" pos="{_f(lengths[0])} 0 0"><joint name="theta1" type="hinge" axis="0 0 1"/>
        {_link_inertial(m[1], mt[1], lengths[1])}
      </body>
    </body>
    {rotors}
  </worldbody>
  <tendon>{tendons}</tendon>
</mujoco>"""


class MujocoArm:
    """The arm in MuJoCo, read and driven in cram's state layout
    `(θ1, θ2, θ̇1, θ̇2, φ1, φ2, φ̇1, φ̇2)`.

    Args:
        params: The arm's parameters, as `cram.ElasticArm.params()` gives them.
        period: The control period, s: one `step` is one `mj_step` this long.

    Raises:
        ImportError: MuJoCo is not installed.
        ValueError: An arm with gravity.
    """

    def __init__(self, params: dict[str, Any], period: float):
        import mujoco

        self._mj = mujoco
        self.model = mujoco.MjModel.from_xml_string(mjcf(params, period))
        self.data = mujoco.MjData(self.model)
        joints = [self.model.joint(n) for n in JOINTS]
        #: The joints' positions in ``data.qpos`` and their velocities in ``data.qvel``.
        self.qpos = np.array([j.qposadr[0] for j in joints])
        self.dof = np.array([j.dofadr[0] for j in joints])

    def reset(self, x: np.ndarray) -> None:
        """Start from the state ``x`` (cram's layout), at rest otherwise."""
        self._mj.mj_resetData(self.model, self.data)
        self.data.qpos[self.qpos] = np.concatenate([x[0:2], x[4:6]])
        self.data.qvel[self.dof] = np.concatenate([x[2:4], x[6:8]])

    def state(self) -> np.ndarray:
        """The state in cram's layout."""
        q, v = self.data.qpos[self.qpos], self.data.qvel[self.dof]
        return np.array([q[0], q[1], v[0], v[1], q[2], q[3], v[2], v[3]])

    def step(self, torque: np.ndarray) -> None:
        """One period (one `mj_step`) with ``torque`` on the rotors."""
        self.data.qfrc_applied[self.dof[2:]] = torque
        self._mj.mj_step(self.model, self.data)

    def simulate(self, x: np.ndarray, torques: np.ndarray) -> np.ndarray:
        """The states from ``x`` under one torque per period: shape (len(torques) + 1, 8)."""
        self.reset(x)
        out = np.empty((len(torques) + 1, 8))
        out[0] = self.state()
        for k, u in enumerate(torques):
            self.step(u)
            out[k + 1] = self.state()
        return out


__all__ = ["MujocoArm", "mjcf", "JOINTS"]
