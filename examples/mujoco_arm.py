"""The paper's elastic arm built in MuJoCo, driven by the cram controller.

    pip install '.[mujoco]' && python examples/mujoco_arm.py [--trials 3] [--scheme E]

The arm is written in MJCF from `cram.ElasticArm.paper()`'s parameters: two link hinges in
the horizontal plane, two rotor hinges (Spong's assumption: a rotor's kinetic energy is that
of its own spin), each rotor coupled to its link by a fixed tendon `θ_i − φ_i` with the
joint's stiffness and damping. MuJoCo integrates it with its RK4 at h = 1 ms, one `mj_step`
per control period, the torque held over the step (applied to the rotor hinges). Once per
period the controller reads the measured state `(θ, θ̇, φ, φ̇)` from MuJoCo and returns the
torque; it learns as it goes, and its `metrics()` are those of the trial.

MuJoCo's model and cram's agree: 500 open-loop steps match cram's RK4 to 1e-9 rad, and trial
1's RMS tip error agrees with cram's own loop (`cram.Learner`) to 2e-15 relative under scheme C
and 8e-15 under F, as measured; `tests/test_mujoco.py` checks 1e-12. Under scheme E the two
differ by about 1e-6: E's robust term amplifies the last-bit differences of the two integrators
(the scheme is chaotic), so its agreement measures the scheme, not the model.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

import cram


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
    """The elastic two-link arm of `params` (as `cram.ElasticArm.params()` gives) in MJCF."""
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
    """The arm in MuJoCo, read and driven in cram's state layout `(θ1, θ2, θ̇1, θ̇2, φ1, φ2, φ̇1, φ̇2)`."""

    def __init__(self, params: dict[str, Any], period: float):
        import mujoco

        self._mj = mujoco
        self.model = mujoco.MjModel.from_xml_string(mjcf(params, period))
        self.data = mujoco.MjData(self.model)
        joints = [self.model.joint(n) for n in ("theta0", "theta1", "phi0", "phi1")]
        self._qpos = np.array([j.qposadr[0] for j in joints])
        self._dof = np.array([j.dofadr[0] for j in joints])

    def reset(self, x: np.ndarray) -> None:
        self._mj.mj_resetData(self.model, self.data)
        self.data.qpos[self._qpos] = np.concatenate([x[0:2], x[4:6]])
        self.data.qvel[self._dof] = np.concatenate([x[2:4], x[6:8]])

    def state(self) -> np.ndarray:
        q, v = self.data.qpos[self._qpos], self.data.qvel[self._dof]
        return np.array([q[0], q[1], v[0], v[1], q[2], q[3], v[2], v[3]])

    def step(self, torque: np.ndarray) -> None:
        """One period (one `mj_step`) with `torque` on the rotors."""
        self.data.qfrc_applied[self._dof[2:]] = torque
        self._mj.mj_step(self.model, self.data)


def run(ctl: cram.Controller, arm: MujocoArm, trials: int) -> list[dict[str, Any]]:
    """`trials` trials of `ctl` on the MuJoCo arm; the metrics of each."""
    out = []
    for _ in range(trials):
        ctl.reset()
        arm.reset(ctl.initial_state())
        for k in range(ctl.steps):
            u = ctl.step(k * ctl.period, arm.state())
            arm.step(u)
        out.append(ctl.metrics())
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description="The cram controller on the arm built in MuJoCo")
    parser.add_argument("--trials", type=int, default=3)
    parser.add_argument("--scheme", default="E")
    parser.add_argument("--period", type=float, default=1e-3)
    args = parser.parse_args()

    plant = cram.ElasticArm.paper()
    task = cram.CatchingTask.paper()
    config = cram.Neuroadaptive.paper(args.scheme)
    ctl = config.build(task, period=args.period, arm=plant)
    mujoco_metrics = run(ctl, MujocoArm(plant.params(), args.period), args.trials)
    own = cram.Learner(plant, task, config, trial={"period": args.period}).run(args.trials, keep=())
    print(f"scheme {args.scheme}, {ctl.steps} periods a trial: RMS tip error, m")
    print("trial       MuJoCo           cram        relative difference")
    for k, m in enumerate(mujoco_metrics, start=1):
        theirs, ours = m["rms_tip_error"], float(own.rms_tip_error[k - 1])
        print(f"{k:5d}  {theirs:.9e}  {ours:.9e}  {abs(theirs - ours) / ours:.2e}")


if __name__ == "__main__":
    main()
