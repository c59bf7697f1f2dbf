"""Spatial chains from URDF against the field's references: Pinocchio's CRBA, RNEA and ABA on
the UR5 and Panda of example-robot-data, and MuJoCo on the same chain with an elastic
transmission per joint."""

from __future__ import annotations

import re

import numpy as np
import pytest

from cram.robots import UrdfArm, example_robot

pin = pytest.importorskip("pinocchio")


def _models(name: str):
    """cram's arm and Pinocchio's model of the same file (Panda: fingers locked at zero)."""
    path = example_robot(name)
    arm = UrdfArm.from_urdf(path, stiffness=1e4, motor_inertia=0.5)
    model = pin.buildModelFromUrdf(str(path))
    names = [model.names[i] for i in range(1, model.njoints)]
    locked = [model.getJointId(n) for n in names if n not in arm.joint_names]
    if locked:
        model = pin.buildReducedModel(model, locked, pin.neutral(model))
    assert [model.names[i] for i in range(1, model.njoints)] == arm.joint_names
    return arm, model


def _rel(a, b) -> float:
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)) / np.linalg.norm(b))


@pytest.mark.parametrize(("name", "joints"), [("ur5", 6), ("panda", 7)])
def test_dynamics_match_pinocchio(name, joints):
    arm, model = _models(name)
    assert arm.joints == joints
    data = model.createData()
    rng = np.random.default_rng(7)
    worst = {"M": 0.0, "rnea": 0.0, "bias": 0.0, "aba": 0.0}
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, joints)
        qd = rng.uniform(-2, 2, joints)
        qdd = rng.uniform(-5, 5, joints)
        tau = rng.uniform(-20, 20, joints)
        m = pin.crba(model, data, q).copy()
        m = np.triu(m) + np.triu(m, 1).T
        worst["M"] = max(worst["M"], _rel(arm.mass_matrix(q), m))
        worst["rnea"] = max(
            worst["rnea"], _rel(arm.inverse_dynamics(q, qd, qdd), pin.rnea(model, data, q, qd, qdd))
        )
        worst["bias"] = max(
            worst["bias"], _rel(arm.bias_forces(q, qd), pin.nonLinearEffects(model, data, q, qd))
        )
        worst["aba"] = max(
            worst["aba"], _rel(arm.forward_dynamics(q, qd, tau), pin.aba(model, data, q, qd, tau))
        )
    assert max(worst.values()) <= 1e-10, worst


def test_effort_and_velocity_limits_come_from_the_urdf():
    arm, model = _models("panda")
    np.testing.assert_array_equal(arm.effort_limits, model.effortLimit)
    np.testing.assert_array_equal(arm.velocity_limits, model.velocityLimit)
    lim = arm.position_limits
    np.testing.assert_array_equal(lim[:, 0], model.lowerPositionLimit)
    np.testing.assert_array_equal(lim[:, 1], model.upperPositionLimit)


def test_unsupported_joint_is_refused_by_name(tmp_path):
    text = example_robot("panda").read_text()
    with pytest.raises(ValueError, match="panda_finger_joint1.*prismatic"):
        UrdfArm.from_urdf_string(text, tip="panda_leftfinger", stiffness=1e4, motor_inertia=0.5)
    with pytest.raises(ValueError, match="no link `nowhere`"):
        UrdfArm.from_urdf_string(text, tip="nowhere", stiffness=1e4, motor_inertia=0.5)
    with pytest.raises(ValueError, match="stiffness"):
        UrdfArm.from_urdf_string(text, stiffness=[1.0, 2.0], motor_inertia=0.5)
    with pytest.raises(ValueError, match="shape"):
        UrdfArm.from_urdf_string(text, stiffness=1e4, motor_inertia=0.5).mass_matrix(np.zeros(3))


def test_elastic_open_loop_matches_mujoco():
    mujoco = pytest.importorskip("mujoco")
    path = example_robot("ur5")
    k, j = 2.0e3, 0.3
    arm = UrdfArm.from_urdf(path, stiffness=k, motor_inertia=j)
    n = arm.joints
    # Meshes are not needed for the dynamics (and their package:// paths do not resolve).
    text = re.sub(r"<(visual|collision)>.*?</\1>", "", path.read_text(), flags=re.S)
    model = mujoco.MjModel.from_xml_string(text)
    assert model.nv == n
    model.opt.gravity[:] = (0.0, 0.0, -9.81)
    model.dof_damping[:] = 0.0
    model.dof_armature[:] = 0.0
    model.dof_frictionloss[:] = 0.0
    model.jnt_limited[:] = 0
    data = mujoco.MjData(model)
    h, steps = 1e-3, 2000
    rng = np.random.default_rng(3)
    torques = 5.0 * np.sin(np.outer(np.arange(steps) * h, rng.uniform(1, 4, n)) + rng.uniform(0, 6, n))
    x0 = np.concatenate([rng.uniform(-1, 1, n), np.zeros(n), np.zeros(n), np.zeros(n)])
    x0[2 * n : 3 * n] = x0[:n]
    ours = arm.simulate(x0, torques, h)

    # The same URDF compiled by MuJoCo gives the link accelerations under the spring torques;
    # the motors and springs of the elastic transmission are added here, and the whole state
    # integrated by the same classical RK4 at the same step.
    def deriv(x, u):
        q, qd, phi, phid = np.split(x, 4)
        data.qpos[:] = q
        data.qvel[:] = qd
        spring = k * (q - phi)
        data.qfrc_applied[:] = -spring
        data.ctrl[:] = 0.0
        mujoco.mj_forward(model, data)
        return np.concatenate([qd, data.qacc.copy(), phid, (u + spring) / j])

    x = x0.copy()
    ref = [x.copy()]
    for u in torques:
        k1 = deriv(x, u)
        k2 = deriv(x + 0.5 * h * k1, u)
        k3 = deriv(x + 0.5 * h * k2, u)
        k4 = deriv(x + h * k3, u)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        ref.append(x.copy())
    ref = np.array(ref)
    err = np.linalg.norm(ours - ref, axis=1) / np.linalg.norm(ref, axis=1)
    assert err.max() <= 1e-9, err.max()
