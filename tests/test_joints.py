"""Arms of 1 to 7 joints from Python: arms, trajectories, every controller kind, Learner,
Controller (step / evaluate), checkpoints, TOML, `cram run`, the gym environment; and the
errors of wrong shapes and joint counts."""

from __future__ import annotations

import numpy as np
import pytest

import cram
from cram import _cram

SIZES = [1, 3, 7]

#: Short trials: a 0.05 rad move in 1.5 s (the paper arm's springs follow it) and a 0.1 s hold.
MOVE, HOLD = 1.5, 0.1


def move(n: int) -> cram.PointToPoint:
    start = np.linspace(-0.3, 0.3, n)
    return cram.PointToPoint(start, start + 0.05, move_time=MOVE, hold_time=HOLD)


CONTROLLERS = {
    "E": lambda: cram.Neuroadaptive.paper("E"),
    "F": lambda: cram.Neuroadaptive.paper("F"),
    "model_based": lambda: cram.ModelBased(),
    "motor_pd": lambda: cram.MotorPd(),
    "rigid_neuroadaptive": lambda: cram.RigidNeuroadaptive(),
    "joint_pd": lambda: cram.JointPd(),
}


def arm_for(controller: cram.ControllerConfig, n: int):
    return cram.RigidArm(joints=n) if controller.arm_kind == "rigid" else cram.ElasticArm(joints=n)


@pytest.mark.parametrize("n", SIZES)
def test_arms_of_n_joints_have_n_joint_shapes(n):
    arm = cram.ElasticArm(stiffness=np.full(n, 20.0))
    assert arm.joints == n
    theta = np.linspace(0.1, 0.5, n)
    assert arm.mass_matrix(theta).shape == (n, n)
    m = arm.mass_matrix(theta)
    np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(m) > 0)
    x = np.concatenate([theta, np.zeros(n), theta, np.zeros(n)])
    assert arm.step(x, np.zeros(n), 1e-3).shape == (4 * n,)
    states = arm.simulate(x, np.zeros((5, n)), 1e-3)
    assert states.shape == (6, 4 * n)
    # At rest with no gravity and no torque nothing moves.
    np.testing.assert_array_equal(states[-1], x)
    assert arm.params()["stiffness"] == [20.0] * n
    assert cram.ElasticArm.from_params(arm.params()).params() == arm.params()
    rigid = cram.RigidArm(lengths=np.ones(n))
    assert rigid.joints == n and rigid.step(np.zeros(2 * n), np.ones(n), 1e-3).shape == (2 * n,)
    assert len(arm.modes(theta)[0]) == n


def test_arm_shapes_and_joint_counts_are_checked_by_name():
    with pytest.raises(ValueError, match=r"`damping` has 2 values, but `stiffness` gives the arm 3 joints"):
        cram.ElasticArm(stiffness=[1.0, 2.0, 3.0], damping=[0.1, 0.1])
    arm = cram.ElasticArm(joints=3)
    with pytest.raises(ValueError, match=r"`state` must have shape \(12,\).*3 joints"):
        arm.step(np.zeros(8), np.zeros(3), 1e-3)
    with pytest.raises(ValueError, match=r"`torque` must have shape \(3,\).*3 joints"):
        arm.step(np.zeros(12), np.zeros(2), 1e-3)
    for joints in (0, 8):
        with pytest.raises(cram.ConfigError, match="1 to 7 joints"):
            cram.ElasticArm(joints=joints)
    with pytest.raises(cram.ConfigError, match="1 to 7 joints"):
        cram.ElasticArm(lengths=np.ones(8))
    with pytest.raises(ValueError, match="from 1 to 7 joints"):
        cram.PointToPoint(np.zeros(8), np.zeros(8), move_time=1.0)
    with pytest.raises(ValueError, match=r"`goal` must have shape \(3,\)"):
        cram.PointToPoint(np.zeros(3), np.zeros(2), move_time=1.0)


@pytest.mark.parametrize("n", SIZES)
def test_trajectories_of_n_joints(n):
    p2p = move(n)
    assert p2p.joints == n
    theta, theta_dot, _ = p2p.sample([0.0, MOVE / 2, MOVE])
    assert theta.shape == (3, n)
    np.testing.assert_allclose(theta[-1] - theta[0], 0.05)
    assert np.all(theta_dot[1] > 0)
    t = np.arange(0, 0.3, 0.01)
    th, thd, thdd = p2p.sample(t)
    sampled = cram.SampledTrajectory(0.01, th, thd, thdd)
    assert sampled.joints == n
    np.testing.assert_allclose(sampled.sample([0.1])[0], p2p.sample([0.1])[0], atol=1e-12)
    periodic = cram.Periodic(
        np.zeros(n), sine=np.full((2, n), 0.1), base_period=1.0, ramp_time=0.5, cycles=2.0
    )
    assert periodic.joints == n and periodic.duration == 2.5
    th, thd, _ = periodic.sample([0.0, 1.0])
    np.testing.assert_array_equal(th[0], np.zeros(n))  # starts at rest at the center
    np.testing.assert_array_equal(thd[0], np.zeros(n))
    # After the fade-in it is the Fourier series.
    np.testing.assert_allclose(th[1], 0.1 * (np.sin(2 * np.pi) + np.sin(4 * np.pi)), atol=1e-12)
    assert cram.Trajectory.from_config(periodic.config()).config() == periodic.config()


def test_the_catching_task_is_refused_on_other_arms():
    with pytest.raises(cram.ConfigError, match="catching trajectory drives 2 joints, but the arm has 3"):
        cram.Learner.from_config({"arm": {"kind": "elastic", "lengths": [1.0, 1.0, 1.0]}})
    with pytest.raises(ValueError, match="the arm has 3 joints but the trajectory 2"):
        cram.Learner(cram.ElasticArm(joints=3), cram.CatchingTask.paper(), cram.Neuroadaptive.paper("E"))


@pytest.mark.parametrize("n", SIZES)
@pytest.mark.parametrize("kind", list(CONTROLLERS))
def test_every_controller_kind_steps_n_joints_as_the_learner_runs(kind, n):
    """A loop of Controller.step and the arm's step reproduces Learner.run_trial bit for bit."""
    config = CONTROLLERS[kind]()
    arm = arm_for(config, n)
    trajectory = move(n)
    ctl = config.build(trajectory, period=1e-3, arm=arm)
    assert ctl.joints == n
    x = ctl.initial_state()
    assert x.shape == (ctl.state_size,) and ctl.state_size == (2 if config.arm_kind == "rigid" else 4) * n
    evaluated = ctl.evaluate(0.0, x)
    for k in range(ctl.steps):
        try:
            u = ctl.step(k * ctl.period, x)
        except ValueError:  # the state left the networks' range after a divergence
            break
        if k == 0:
            np.testing.assert_array_equal(u, evaluated)  # evaluate changed nothing
        assert u.shape == (n,)
        x = arm.step(x, u, ctl.period)
        if ctl.metrics()["status"] != "completed":
            break
    stepped = ctl.metrics()
    learner = cram.Learner(arm, trajectory, config, trial={"period": 1e-3})
    metrics, _ = learner._native.run_trial()
    assert same(metrics, stepped)
    if n == 1 or kind in ("motor_pd", "joint_pd", "rigid_neuroadaptive"):
        # It tracks: the one-link benchmark for every kind, the PD baselines and the rigid
        # arm's controller on every arm (the backstepping defaults are the two-link arm's).
        assert metrics["status"] == "completed", metrics
    if n == 1:
        assert metrics["rms_tip_error"] < 0.06, metrics


def same(a: dict, b: dict) -> bool:
    """Equal dicts, NaN equal to NaN."""
    return a.keys() == b.keys() and all(
        x == y or (isinstance(x, float) and isinstance(y, float) and np.isnan(x) and np.isnan(y))
        for x, y in ((a[k], b[k]) for k in a)
    )


@pytest.mark.parametrize("n", SIZES)
def test_controller_calls_check_shapes_naming_the_joint_count(n):
    ctl = cram.Neuroadaptive.paper("E").build(move(n), arm=cram.ElasticArm(joints=n))
    with pytest.raises(ValueError, match=rf"`x` must have shape \({4 * n},\).*{n} joints"):
        ctl.step(0.0, np.zeros(4 * n + 1))
    with pytest.raises(ValueError, match=rf"`desired` must have shape \({3 * n},\)"):
        ctl.step(0.0, ctl.initial_state(), desired=np.zeros(3 * n + 1))
    with pytest.raises(ValueError, match=r"`arm` has|the arm has"):
        cram.Neuroadaptive.paper("E").build(move(n), arm=cram.ElasticArm(joints=n % 7 + 1))
    with pytest.raises(ValueError, match=rf"`lambda`.*{n} joints|lambda"):
        cram.Neuroadaptive.paper("E", **{"lambda": list(np.arange(1.0, n + 2))}).build(
            move(n), arm=cram.ElasticArm(joints=n)
        )


@pytest.mark.parametrize("n", SIZES)
def test_learner_of_n_joints_learns_checkpoints_and_reads_its_config(n, tmp_path):
    learner = cram.Learner(cram.ElasticArm(joints=n), move(n), cram.Neuroadaptive.paper("E"))
    result = learner.run(trials=2, stop_on_divergence=False)
    assert learner.trials_run == 2 and learner.stored_cells > 0
    log = result.trial(-1)
    assert log.theta.shape == (log.t.size, n) and log.torque.shape == (log.t.size, n)
    config = learner.config()
    assert len(config["arm"]["stiffness"]) == n and len(config["controller"]["lambda"]) == n
    path = tmp_path / "learner.cram"
    learner.save(path)
    back = cram.Learner.load(path)
    assert back.config() == config and back.trials_run == 2
    again = cram.Learner.from_config(config)
    assert again.config() == config
    # The restored learner continues exactly as the original.
    assert same(back._native.run_trial()[0], learner._native.run_trial()[0])
    # The config as TOML builds the same experiment.
    text = cram.ExperimentConfig(config).to_toml()
    assert cram.ExperimentConfig.from_toml(text).to_dict() == config
    assert _cram.ExperimentConfig.from_toml(text).joints == n


def test_toml_of_n_joints_and_cram_run(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    from cram import cli, report

    text = (
        'name = "three"\ntrials = 2\n\n[arm]\nkind = "elastic"\nlengths = [0.5, 0.4, 0.3]\n\n'
        '[trajectory]\nkind = "periodic"\ncenter = [0.0, 0.5, 0.3]\nbase_period = 0.5\n'
        "sine = [[0.05, 0.05, 0.05]]\nramp_time = 0.1\ncycles = 0.5\n\n"
        '[controller]\nkind = "motor_pd"\n'
    )
    config = cram.ExperimentConfig.from_toml(text)
    # Fields left out take the defaults of three joints (extra joints copy joint 2).
    assert config.to_dict()["controller"]["kp"] == [45.0, 20.0, 20.0]
    path = tmp_path / "three.toml"
    path.write_text(text)
    code = cli.main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet", "--jobs", "1"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    results = report.read_results_npz(tmp_path / "out" / "results.npz")
    assert results["three"].trials == 2
    assert len(results["three"].config["arm"]["lengths"]) == 3
    # A joint-space task on three joints: the joint-space figures, not the paper's task-space ones.
    written = sorted(p.name for p in (tmp_path / "out").glob("*.png"))
    assert written == sorted(
        [
            "learning_curve_joints.png",
            "joints_last.png",
            "joint_errors_first.png",
            "joint_errors_last.png",
            "torques_last.png",
            "torque_increments_last.png",
            "weights.png",
        ]
    ), written
    np.testing.assert_array_equal(results["three"].rms_joint_error > 0, [True, True])
    bad = text.replace("lengths = [0.5, 0.4, 0.3]", "lengths = [0.5, 0.4]")
    path.write_text(bad)
    code = cli.main(["run", str(path), "--out", str(tmp_path / "bad"), "--quiet"])
    err = capsys.readouterr().err
    # The arm's two lengths decide the count: the error names the line and the field at fault.
    assert code == 2 and "`trajectory.center`" in err and "line 10" in err, err


@pytest.mark.parametrize("n", SIZES)
def test_gym_environment_of_n_joints(n):
    pytest.importorskip("gymnasium")
    from cram.envs import ElasticArmCatchEnv

    env = ElasticArmCatchEnv(trajectory=move(n), arm=cram.ElasticArm(joints=n))
    obs, info = env.reset(seed=0)
    assert obs.shape == (7 * n,) and env.action_space.shape == (n,)
    ctl = cram.MotorPd().build(env.trajectory, period=env.period, arm=env.arm)
    done, steps = False, 0
    while not done:
        u = ctl.step(info["time"], obs[: 4 * n], obs[4 * n :])
        obs, reward, terminated, truncated, info = env.step(u / env.torque_limit)
        done, steps = terminated or truncated, steps + 1
    assert truncated and not terminated and steps == env.steps
    with pytest.raises(ValueError, match=f"{n} numbers"):
        env.reset(seed=0)
        env.step(np.zeros(n + 1))


def test_toml_arm_from_a_urdf_file(tmp_path):
    robots = pytest.importorskip("cram.robots")
    try:
        panda = robots.example_robot("panda")
    except Exception as e:  # example-robot-data missing
        pytest.skip(f"no example-robot-data: {e}")
    text = (
        f'name = "panda"\ntrials = 1\n\n[arm]\nurdf = "{panda}"\nstiffness = 1e4\nmotor_inertia = 0.5\n\n'
        '[trajectory]\nkind = "point_to_point"\nstart = [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8]\n'
        "goal = [0.05, -0.25, 0.05, -1.95, 0.05, 1.85, 0.85]\nmove_time = 0.05\nhold_time = 0.0\n\n"
        '[controller]\nkind = "motor_pd"\nkp = 300.0\nkd = 30.0\n'
    )
    (config,) = cram.load_configs(text)
    assert config.joints == 7
    data = config.to_dict()
    assert data["arm"]["kind"] == "elastic" and len(data["arm"]["spatial"]["masses"]) == 7
    assert data["arm"]["stiffness"] == [1e4] * 7
    # The file's effort limits are the actuator's torque limits.
    arm = robots.UrdfArm.from_urdf(panda, stiffness=1e4, motor_inertia=0.5)
    np.testing.assert_array_equal(data["trial"]["actuator"]["torque_limit"], arm.effort_limits)
    # The config written back holds the model: it rebuilds without the file.
    assert cram.ExperimentConfig.from_toml(config.to_toml()).to_dict() == data
    metrics, _ = cram.Learner.from_config(config)._native.run_trial()
    assert metrics["status"] in ("completed", "diverged")
    # A relative path is the config file's folder's.
    (tmp_path / "robot.urdf").write_text(open(panda).read())
    path = tmp_path / "robot.toml"
    path.write_text(text.replace(f'urdf = "{panda}"', 'urdf = "robot.urdf"'))
    assert cram.load_configs(path)[0].to_dict()["arm"] == data["arm"]
    with pytest.raises(cram.ConfigError, match=r"`arm.stiffness`: has 3 values, but the chain has 7 joints"):
        cram.load_configs(text.replace("stiffness = 1e4", "stiffness = [1.0, 2.0, 3.0]"))


def test_scheme_f_on_the_one_link_bench_arm_stays_inside_its_torque_limit():
    # The classic single elastic joint (a 1 kg, 1 m rod under gravity, K = 100 N·m/rad,
    # J = 0.5 kg·m², a 50 N·m motor) with the defaults a user gets. On one joint the smooth
    # optimal factor used to switch the learned deflection out of the control at every zero
    # crossing of z1: the torque hit the limit from trial 8 and F diverged in trial 22.
    arm = cram.ElasticArm(
        link_masses=[1.0], tip_masses=[0.0], lengths=[1.0], motor_inertias=[0.5],
        stiffness=[100.0], damping=[0.0], gravity=9.81,
    )  # fmt: skip
    move = cram.PointToPoint(start=[0.0], goal=[0.3], move_time=2.0, hold_time=1.0)
    trial = {"actuator": {"torque_limit": [50.0]}}
    learner = cram.Learner(arm, move, cram.Neuroadaptive.paper("F"), trial=trial)
    learner.run(trials=30)
    history = learner.history()
    assert [m["status"] for m in history] == ["completed"] * 30
    assert max(m["saturated_fraction"] for m in history) == 0.0
    assert max(m["peak_torque"] for m in history) < 25.0
    assert max(m["rms_torque_increment"] for m in history) < 0.2
    assert history[-1]["rms_joint_error"] < 0.2 * history[0]["rms_joint_error"]
