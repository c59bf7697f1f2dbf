"""Elastic-joint arms built in MuJoCo, stepped in cram's state layout, so that a cram
controller can drive them (``pip install 'cram-control[mujoco]'``).

Two ways in, one model: the paper's two-link arm written in MJCF from its parameters
(`cram.ElasticArm.params()`, two link hinges in the horizontal plane), or any serial chain of
a URDF file (:meth:`MujocoArm.from_urdf`, MuJoCo's own URDF compiler). Either way every link
joint gets a rotor hinge (Spong's assumption: a rotor's kinetic energy is that of its own
spin, so the rotors hang from the world) coupled to it by a fixed tendon `θ_i − φ_i` with the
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
From URDF, the UR5 and the Panda of ``example-robot-data`` with elastic joints follow cram's
spatial chain for 2 s at 1 ms to about 1e-12 relative.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

#: The joints of the two-link model in cram's order: links, then rotors.
JOINTS = ("theta0", "theta1", "phi0", "phi1")

_MOVING = re.compile(
    r'(<joint\b[^>]*?\bname="([^"]+)"[^>]*?\btype=")(revolute|continuous|prismatic|floating|planar)(")'
)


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


def _per_joint(name: str, value: float | Sequence[float], n: int) -> np.ndarray:
    """One value for every joint or one per joint, as an array of ``n`` (non-negative)."""
    v = (
        np.broadcast_to(np.asarray(value, dtype=float), (n,))
        if np.ndim(value) == 0
        else np.asarray(value, float)
    )
    if v.shape != (n,):
        raise ValueError(f"{name} needs one value or {n} (one per joint), got {np.shape(value)}")
    if not np.all(np.isfinite(v)) or np.any(v < 0):
        raise ValueError(f"{name} must be finite and non-negative, got {v.tolist()}")
    return np.array(v)


def urdf_spec(
    urdf: str | Path,
    joints: Sequence[str],
    stiffness: float | Sequence[float],
    motor_inertia: float | Sequence[float],
    damping: float | Sequence[float] = 0.0,
    gravity: Sequence[float] = (0.0, 0.0, -9.81),
    period: float = 1e-3,
) -> Any:
    """The elastic-joint arm of a URDF file as a MuJoCo `MjSpec`.

    The file's meshes and its joint friction, damping and limits are dropped (the dynamics of
    cram's model have none of them); joints not in ``joints`` are locked (made fixed), as cram
    merges links hanging off the chain. Each joint of ``joints`` gets a rotor hinge ``phi<i>``
    and a spring tendon ``spring<i>``.

    Args:
        urdf: The URDF file, or its text.
        joints: The chain's joint names, base to tip (`cram.robots.UrdfArm.joint_names`).
        stiffness: Joint stiffness K, N·m/rad: one value or one per joint.
        motor_inertia: Rotor inertia J after the gear, kg·m²: one value or one per joint.
        damping: Joint damping D on `θ̇ − φ̇`, N·m·s/rad: one value or one per joint.
        gravity: The gravity vector in the base frame, m/s².
        period: The time step of the model, s.

    Returns:
        The `mujoco.MjSpec`; ``.compile()`` gives the `MjModel`.

    Raises:
        ImportError: MuJoCo is not installed.
        ValueError: A joint of ``joints`` is not a revolute or continuous joint of the file, or
            a parameter has the wrong length or sign.
    """
    import mujoco

    text = urdf if isinstance(urdf, str) and urdf.lstrip().startswith("<") else Path(urdf).read_text()
    text = re.sub(r"<(visual|collision)\b.*?</\1>", "", text, flags=re.S)
    text = re.sub(r"<(dynamics|safety_controller|mimic)\b[^>]*/>", "", text)
    n = len(joints)
    k, j, d = (
        _per_joint(name, v, n)
        for name, v in (("stiffness", stiffness), ("motor_inertia", motor_inertia), ("damping", damping))
    )
    kinds: dict[str, str] = {}

    def lock(m: re.Match[str]) -> str:
        kinds[m.group(2)] = m.group(3)
        return m.group(0) if m.group(2) in joints else f"{m.group(1)}fixed{m.group(4)}"

    text = _MOVING.sub(lock, text)
    for name in joints:
        if kinds.get(name) not in ("revolute", "continuous"):
            raise ValueError(f"joint `{name}` is not a revolute or continuous joint of the URDF")
    spec = mujoco.MjSpec.from_string(text)
    spec.compiler.discardvisual = True
    spec.option.timestep = period
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
    spec.option.gravity = list(map(float, gravity))
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    for i, name in enumerate(joints):
        link = spec.joint(name)
        for field in ("damping", "armature", "frictionloss"):  # a scalar or a vector by version
            setattr(
                link, field, np.zeros_like(getattr(link, field)) if np.ndim(getattr(link, field)) else 0.0
            )
        link.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        rotor = spec.worldbody.add_body(name=f"rotor{i}", mass=1.0, inertia=[j[i]] * 3, explicitinertial=True)
        rotor.add_joint(name=f"phi{i}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0.0, 0.0, 1.0])
        spring = spec.add_tendon(
            name=f"spring{i}", stiffness=float(k[i]), damping=float(d[i]), springlength=[0.0, 0.0]
        )
        spring.wrap_joint(name, 1.0)
        spring.wrap_joint(f"phi{i}", -1.0)
    return spec


class MujocoArm:
    """An elastic-joint arm in MuJoCo, read and driven in cram's state layout
    `(θ, θ̇, φ, φ̇)`, each of one entry per joint.

    Args:
        params: The two-link arm's parameters, as `cram.ElasticArm.params()` gives them.
        period: The control period, s: one `step` is one `mj_step` this long.

    Raises:
        ImportError: MuJoCo is not installed.
        ValueError: An arm with gravity.
    """

    def __init__(self, params: dict[str, Any], period: float):
        import mujoco

        self._attach(mujoco.MjModel.from_xml_string(mjcf(params, period)), ["theta0", "theta1"])

    @classmethod
    def from_urdf(
        cls,
        urdf: str | Path,
        joints: Sequence[str],
        stiffness: float | Sequence[float],
        motor_inertia: float | Sequence[float],
        damping: float | Sequence[float] = 0.0,
        gravity: Sequence[float] = (0.0, 0.0, -9.81),
        period: float = 1e-3,
    ) -> MujocoArm:
        """The elastic-joint arm of a URDF file, compiled by MuJoCo (see :func:`urdf_spec`).

        Args:
            urdf: The URDF file, or its text.
            joints: The chain's joint names, base to tip (`cram.robots.UrdfArm.joint_names`).
            stiffness: Joint stiffness K, N·m/rad: one value or one per joint.
            motor_inertia: Rotor inertia J after the gear, kg·m²: one value or one per joint.
            damping: Joint damping D on `θ̇ − φ̇`, N·m·s/rad: one value or one per joint.
            gravity: The gravity vector in the base frame, m/s².
            period: The control period, s: one `step` is one `mj_step` this long.

        Returns:
            The arm, at rest at zero.

        Raises:
            ImportError: MuJoCo is not installed.
            ValueError: As :func:`urdf_spec`.
        """
        arm = cls.__new__(cls)
        arm._attach(
            urdf_spec(urdf, joints, stiffness, motor_inertia, damping, gravity, period).compile(),
            list(joints),
        )
        return arm

    def _attach(self, model: Any, links: list[str]) -> None:
        import mujoco

        self._mj = mujoco
        self.model = model
        self.data = mujoco.MjData(model)
        #: Number of joints (links; as many rotors).
        self.joints = len(links)
        names = links + [f"phi{i}" for i in range(self.joints)]
        handles = [model.joint(n) for n in names]
        #: The joints' positions in ``data.qpos`` and their velocities in ``data.qvel``: links,
        #: then rotors.
        self.qpos = np.array([h.qposadr[0] for h in handles])
        self.dof = np.array([h.dofadr[0] for h in handles])

    def reset(self, x: np.ndarray) -> None:
        """Start from the state ``x`` (cram's layout), at rest otherwise."""
        n = self.joints
        x = np.asarray(x, dtype=float)
        if x.shape != (4 * n,):
            raise ValueError(f"the state needs {4 * n} entries (θ, θ̇, φ, φ̇), got shape {x.shape}")
        self._mj.mj_resetData(self.model, self.data)
        self.data.qpos[self.qpos] = np.concatenate([x[:n], x[2 * n : 3 * n]])
        self.data.qvel[self.dof] = np.concatenate([x[n : 2 * n], x[3 * n :]])

    def state(self) -> np.ndarray:
        """The state in cram's layout."""
        n = self.joints
        q, v = self.data.qpos[self.qpos], self.data.qvel[self.dof]
        return np.concatenate([q[:n], v[:n], q[n:], v[n:]])

    def step(self, torque: np.ndarray) -> None:
        """One period (one `mj_step`) with ``torque`` on the rotors."""
        self.data.qfrc_applied[self.dof[self.joints :]] = torque
        self._mj.mj_step(self.model, self.data)

    def simulate(self, x: np.ndarray, torques: np.ndarray) -> np.ndarray:
        """The states from ``x`` under one torque per period: shape (len(torques) + 1, 4·joints)."""
        self.reset(x)
        out = np.empty((len(torques) + 1, 4 * self.joints))
        out[0] = self.state()
        for k, u in enumerate(torques):
            self.step(u)
            out[k + 1] = self.state()
        return out


__all__ = ["JOINTS", "MujocoArm", "mjcf", "urdf_spec"]
