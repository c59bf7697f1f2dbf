"""Spatial chains from URDF against the field's references: Pinocchio's CRBA, RNEA and ABA on
the UR5 and Panda of example-robot-data, and MuJoCo on the same chain with an elastic
transmission per joint."""

from __future__ import annotations

import numpy as np
import pytest

import cram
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


@pytest.mark.parametrize(
    ("name", "stiffness", "motor_inertia", "damping"), [("ur5", 2.0e3, 0.3, 0.0), ("panda", 1.0e4, 0.5, 2.0)]
)
def test_elastic_open_loop_matches_mujoco(name, stiffness, motor_inertia, damping):
    """The same URDF compiled by MuJoCo, with a rotor hinge and a spring tendon per joint
    (cram.mujoco), stepped by MuJoCo's RK4 for 2 s at 1 ms, follows cram's spatial chain."""
    pytest.importorskip("mujoco")
    from cram.mujoco import MujocoArm

    path = example_robot(name)
    arm = UrdfArm.from_urdf(path, stiffness=stiffness, motor_inertia=motor_inertia, damping=damping)
    n, h, steps = arm.joints, 1e-3, 2000
    mj = MujocoArm.from_urdf(path, arm.joint_names, stiffness, motor_inertia, damping, period=h)
    assert mj.model.nv == 2 * n
    rng = np.random.default_rng(3)
    torques = 5.0 * np.sin(np.outer(np.arange(steps) * h, rng.uniform(1, 4, n)) + rng.uniform(0, 6, n))
    x0 = np.concatenate([rng.uniform(-1, 1, n), np.zeros(n), np.zeros(n), np.zeros(n)])
    x0[2 * n : 3 * n] = x0[:n]
    ours = arm.simulate(x0, torques, h)
    ref = mj.simulate(x0, torques)
    assert np.abs(ref[-1] - ref[0]).max() > 0.1  # the arm moved: the check is not of a rest state
    err = np.linalg.norm(ours - ref, axis=1) / np.linalg.norm(ref, axis=1)
    assert err.max() <= 1e-9, err.max()


def test_mujoco_from_urdf_refuses_what_it_cannot_build():
    pytest.importorskip("mujoco")
    from cram.mujoco import MujocoArm

    path = example_robot("panda")
    with pytest.raises(ValueError, match="panda_finger_joint1.*not a revolute"):
        MujocoArm.from_urdf(path, ["panda_joint1", "panda_finger_joint1"], 1e4, 0.5)
    with pytest.raises(ValueError, match="stiffness needs one value or 2"):
        MujocoArm.from_urdf(path, ["panda_joint1", "panda_joint2"], [1.0, 2.0, 3.0], 0.5)
    arm = MujocoArm.from_urdf(path, ["panda_joint1", "panda_joint2"], 1e4, 0.5)
    with pytest.raises(ValueError, match="8 entries"):
        arm.reset(np.zeros(3))


def test_the_urdf_effort_limits_are_the_actuators_torque_limits_by_default():
    """A Learner or a Controller on a UrdfArm clips the torque at the file's effort limits when
    its trial sets none; `effort_limits=False` turns that off, and a trial's own limits win."""
    path = example_robot("panda")
    arm = UrdfArm.from_urdf(path, stiffness=1e4, motor_inertia=0.5)
    free = UrdfArm.from_urdf(path, stiffness=1e4, motor_inertia=0.5, effort_limits=False)
    np.testing.assert_array_equal(arm.torque_limit, arm.effort_limits)
    assert free.torque_limit is None
    start = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
    move = cram.PointToPoint(start, start + 0.2, move_time=2.0)

    def actuator(learner):
        return learner.config()["trial"]["actuator"]["torque_limit"]

    assert actuator(cram.Learner(arm, move, cram.MotorPd())) == list(arm.effort_limits)
    assert actuator(cram.Learner(free, move, cram.MotorPd())) == []
    own = cram.Learner(arm, move, cram.MotorPd(), trial={"actuator": {"torque_limit": [5.0]}})
    assert actuator(own) == [5.0]

    # Far from the move's start, PD asks for more than the wrist motors give: clipped.
    x = np.concatenate([start, np.zeros(7), start + 1.0, np.zeros(7)])
    limited = cram.MotorPd(kp=200.0).build(move, arm=arm).evaluate(0.0, x)
    unlimited = cram.MotorPd(kp=200.0).build(move, arm=free).evaluate(0.0, x)
    assert np.all(np.abs(limited) <= arm.effort_limits)
    assert np.any(np.abs(unlimited) > arm.effort_limits)
    np.testing.assert_array_equal(np.abs(limited), np.minimum(np.abs(unlimited), arm.effort_limits))


def test_the_urdf_velocity_limits_are_the_motors_speed_limits_by_default():
    """A Learner or a Controller on a UrdfArm stops pushing a motor that turns at or past its
    joint's velocity limit (torque against the motion still passes); `velocity_limits=False`
    turns that off, and a trial's own speed limits win."""
    path = example_robot("panda")
    kw = {"stiffness": 1e4, "motor_inertia": 0.5, "effort_limits": False}
    arm = UrdfArm.from_urdf(path, **kw)
    free = UrdfArm.from_urdf(path, velocity_limits=False, **kw)
    np.testing.assert_array_equal(arm.speed_limit, arm.velocity_limits)
    assert free.speed_limit is None
    start = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
    move = cram.PointToPoint(start, start + 0.2, move_time=2.0)

    def actuator(learner):
        return learner.config()["trial"]["actuator"].get("speed_limit", [])

    assert actuator(cram.Learner(arm, move, cram.MotorPd())) == list(arm.velocity_limits)
    assert actuator(cram.Learner(free, move, cram.MotorPd())) == []
    own = cram.Learner(arm, move, cram.MotorPd(), trial={"actuator": {"speed_limit": [9.0]}})
    assert actuator(own) == [9.0]

    # Motors behind their targets, turning past their limits, alternately with and against
    # the torque PD asks for: only the torque that opposes the motion passes.
    rate = 1.5 * arm.velocity_limits * np.array([1, -1, 1, -1, 1, -1, 1])
    x = np.concatenate([start, np.zeros(7), start - 0.5, rate])
    limited = cram.MotorPd(kp=200.0, kd=0.0).build(move, arm=arm).evaluate(0.0, x)
    unlimited = cram.MotorPd(kp=200.0, kd=0.0).build(move, arm=free).evaluate(0.0, x)
    along = unlimited * rate > 0
    assert along.any() and (~along).any()
    np.testing.assert_array_equal(limited[along], 0.0)
    np.testing.assert_array_equal(limited[~along], unlimited[~along])
