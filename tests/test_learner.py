"""The learner (fast part): results and logs of a few trials, determinism, the
ordering of controllers on trial 1, the rigid arm and its controller variants, sampled
trajectories and controller presets."""

from __future__ import annotations

import math

import numpy as np
import pytest

import cram
from cram.results import LOG_FIELDS, METRICS

T_STEPS = 7550  # 7.55 s at 1 ms


def paper_learner(controller=None, arm=None, trajectory=None) -> cram.Learner:
    return cram.Learner(
        arm if arm is not None else cram.ElasticArm.paper(),
        trajectory if trajectory is not None else cram.CatchingTask.paper(),
        controller if controller is not None else cram.Neuroadaptive.paper("E"),
    )


@pytest.fixture(scope="module")
def three_e() -> tuple[cram.Learner, cram.Results]:
    learner = paper_learner()
    return learner, learner.run(trials=3, keep=[1, 3])


def rms_norm(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum(a**2, axis=1))))


# -- results and logs -------------------------------------------------------------------------
def test_result_arrays_and_status(three_e):
    learner, result = three_e
    assert result.trials == 3 and learner.trials_run == 3
    for m in METRICS:
        arr = getattr(result, m)
        assert arr.shape == (3,), m
        assert np.all(np.isfinite(arr)), m
    assert result.status == ["completed"] * 3
    assert result.messages == [None] * 3
    assert not result.diverged and not result.interrupted
    assert np.all(result.steps == T_STEPS)
    assert sorted(result.logs) == [1, 3]
    assert result.stored_cells[-1] == learner.stored_cells
    assert result.weight_norm[-1] == learner.weight_norm
    assert np.all(np.diff(result.weight_norm) > 0)  # learning moves the weights
    assert result.rms_tip_error[2] < result.rms_tip_error[0]  # …and helps


def test_kept_log_shapes(three_e):
    _, result = three_e
    log = result.trial(3)
    assert len(log) == T_STEPS
    assert log.t.shape == (T_STEPS,)
    for f in ("theta", "tip", "torque", "theta_dot", "phi", "phi_dot", "theta_d", "tip_d"):
        assert getattr(log, f).shape == (T_STEPS, 2), f
    assert log.z_norm.shape == (T_STEPS, 3) and log.r_norm.shape == (T_STEPS, 3)
    assert set(log.arrays) == set(LOG_FIELDS)
    for f, v in log.arrays.items():
        assert np.all(np.isfinite(v)), f
    np.testing.assert_allclose(np.diff(log.t), 1e-3, atol=1e-12)
    assert log.t[0] == 0.0
    assert result.trial(-1) is log  # negative counts from the end
    assert log.trial == 3 and result.trial(1).trial == 1


def test_metrics_recomputed_from_the_log(three_e):
    _, result = three_e
    task = cram.CatchingTask.paper()
    for k in (1, 3):
        log = result.trial(k)
        m = result.at(k)
        err = log.tip - log.tip_d
        assert math.isclose(rms_norm(err), result.rms_tip_error[k - 1], rel_tol=1e-12)
        assert math.isclose(np.linalg.norm(err, axis=1).max(), m["peak_tip_error"], rel_tol=1e-12)
        assert math.isclose(rms_norm(log.torque), m["rms_torque"], rel_tol=1e-12)
        assert math.isclose(
            rms_norm(log.tip_velocity - log.tip_velocity_d), m["rms_tip_velocity_error"], rel_tol=1e-12
        )
        assert math.isclose(rms_norm(np.diff(log.torque, axis=0)), m["rms_torque_increment"], rel_tol=1e-12)
        hold = log.t >= task.hold_start
        assert math.isclose(rms_norm(err[hold]), m["hold_rms_tip_error"], rel_tol=1e-12)
        assert math.isclose(rms_norm(log.tip_velocity[hold]), m["residual_vibration"], rel_tol=1e-12)
        assert np.array_equal(log.tip_error, err)


def test_log_is_consistent_with_the_arm_and_the_task(three_e):
    _, result = three_e
    arm = cram.ElasticArm.paper()
    log = result.trial(3)
    th, thd, thdd = cram.CatchingTask.paper().sample(log.t)
    np.testing.assert_array_equal(log.theta_d, th)
    np.testing.assert_array_equal(log.theta_dot_d, thd)
    np.testing.assert_array_equal(log.theta_ddot_d, thdd)
    idx = np.arange(0, T_STEPS, 97)
    np.testing.assert_allclose([arm.tip(x) for x in log.theta[idx]], log.tip[idx], atol=1e-14)
    np.testing.assert_allclose([arm.tip(x) for x in log.theta_d[idx]], log.tip_d[idx], atol=1e-14)
    vel = [arm.jacobian(a) @ b for a, b in zip(log.theta[idx], log.theta_dot[idx])]
    np.testing.assert_allclose(vel, log.tip_velocity[idx], atol=1e-13)
    # every trial starts from rest at the task's start, motors unloaded (φ = θ)
    np.testing.assert_allclose(log.theta[0], [-0.9273, 1.8546], atol=1e-4)
    np.testing.assert_array_equal(log.phi[0], log.theta[0])
    np.testing.assert_array_equal(log.theta_dot[0], [0.0, 0.0])


def test_log_is_the_plants_response_to_the_logged_torques(three_e):
    """Zero-order hold at 1 ms: the arm driven open-loop by the logged torques retraces the
    logged states bitwise."""
    _, result = three_e
    log = result.trial(1)
    x0 = np.concatenate([log.theta[0], log.theta_dot[0], log.phi[0], log.phi_dot[0]])
    states = cram.ElasticArm.paper().simulate(x0, log.torque[:-1], 1e-3)
    assert np.array_equal(states[:, 0:2], log.theta)
    assert np.array_equal(states[:, 2:4], log.theta_dot)
    assert np.array_equal(states[:, 4:6], log.phi)
    assert np.array_equal(states[:, 6:8], log.phi_dot)


def test_unkept_trial_raises_key_error(three_e):
    _, result = three_e
    with pytest.raises(KeyError, match="keep"):
        result.trial(2)
    with pytest.raises(KeyError):
        result.trial(4)
    with pytest.raises(IndexError):
        result.at(4)


# -- determinism ------------------------------------------------------------------------------
def test_same_config_gives_bitwise_identical_metrics(three_e):
    _, first = three_e
    second = paper_learner().run(trials=3, keep=[3])
    for m in METRICS:
        assert np.array_equal(getattr(first, m), getattr(second, m)), m
    for f in LOG_FIELDS:
        assert np.array_equal(first.trial(3).arrays[f], second.trial(3).arrays[f]), f


def test_runs_continue_where_they_stopped(three_e):
    _, whole = three_e
    learner = paper_learner()
    learner.run(trials=1, keep=[])
    learner.run(trials=1, keep=[])
    result = learner.run(trials=1, keep=[-1])
    assert result.trials == 3 and sorted(result.logs) == [3]
    for m in METRICS:
        assert np.array_equal(getattr(result, m), getattr(whole, m)), m
    assert len(learner.history()) == 3


def test_from_config_and_toml_reproduce_the_learner(three_e):
    learner, whole = three_e
    config = learner.config()
    again = cram.Learner.from_config(config).run(trials=3)
    assert np.array_equal(again.rms_tip_error, whole.rms_tip_error)
    text = cram.ExperimentConfig(config).to_toml()
    from_toml = cram.ExperimentConfig.from_toml(text).learner().run(trials=3)
    assert np.array_equal(from_toml.weight_norm, whole.weight_norm)


def test_run_argument_checks():
    learner = paper_learner()
    for bad in (-1, 1.5, "3", True):
        with pytest.raises(ValueError, match="trials"):
            learner.run(trials=bad)
    empty = learner.run(trials=0)
    assert empty.trials == 0 and learner.trials_run == 0


# -- controllers --------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def trial_one() -> dict[str, cram.Results]:
    out = {
        "E": paper_learner(cram.Neuroadaptive.paper("E")).run(trials=1),
        "A": paper_learner(cram.Neuroadaptive.paper("A")).run(trials=1),
        "model-based": paper_learner(cram.ModelBased()).run(trials=1),
        "PD": paper_learner(cram.MotorPd()).run(trials=1),
    }
    for r in out.values():
        assert r.status == ["completed"]
    return out


def test_model_based_beats_scheme_e_on_trial_one(trial_one):
    mb, e = trial_one["model-based"].rms_tip_error[0], trial_one["E"].rms_tip_error[0]
    assert mb < e, (mb, e)
    assert mb < 1e-4  # docs/controllers.md: 0.0028 mm RMS, well under 0.01 mm


def test_pd_is_worse_than_scheme_e(trial_one):
    pd, e = trial_one["PD"], trial_one["E"]
    assert pd.rms_tip_error[0] > 5 * e.rms_tip_error[0]  # measured 0.091 m vs 0.0040 m
    assert pd.residual_vibration[0] > e.residual_vibration[0]


def test_robust_scheme_e_beats_scheme_a(trial_one):
    assert trial_one["E"].rms_tip_error[0] < 0.5 * trial_one["A"].rms_tip_error[0]


def test_baselines_do_not_learn():
    result = paper_learner(cram.MotorPd()).run(trials=2)
    assert result.rms_tip_error[0] == result.rms_tip_error[1]
    assert np.all(result.stored_cells == 0)


def rigid_learner(controller) -> cram.Learner:
    return cram.Learner(cram.RigidArm.paper(), cram.CatchingTask.paper(), controller)


def test_rigid_neuroadaptive_learns():
    result = rigid_learner(cram.RigidNeuroadaptive()).run(trials=10)
    assert result.status == ["completed"] * 10
    e = result.rms_tip_error
    assert e[-1] < 0.98 * e[0], e  # measured 0.01565 → 0.01505
    assert np.all(np.diff(e) < 0)
    assert result.stored_cells[-1] > 0
    assert result.config["arm"]["kind"] == "rigid"


def test_rigid_joint_pd_runs():
    result = rigid_learner(cram.JointPd()).run(trials=2)
    assert result.status == ["completed"] * 2
    assert 0 < result.rms_tip_error[0] < 0.05  # measured 0.0084 m
    assert result.rms_tip_error[0] == result.rms_tip_error[1]


def test_learner_defaults_pick_the_arm_of_the_controller():
    assert cram.Learner(controller=cram.RigidNeuroadaptive()).config()["arm"]["kind"] == "rigid"
    assert cram.Learner(controller=cram.JointPd()).config()["arm"]["kind"] == "rigid"
    assert cram.Learner().config()["arm"]["kind"] == "elastic"


@pytest.mark.parametrize(
    "controller, arm",
    [
        (cram.RigidNeuroadaptive(), cram.ElasticArm.paper()),
        (cram.Neuroadaptive.paper("E"), cram.RigidArm.paper()),
        (cram.MotorPd(), cram.RigidArm.paper()),
    ],
    ids=["rigid-on-elastic", "elastic-on-rigid", "motor-pd-on-rigid"],
)
def test_controller_arm_mismatch_is_a_config_error(controller, arm):
    with pytest.raises(cram.ConfigError, match="arm"):
        cram.Learner(arm, cram.CatchingTask.paper(), controller)


RIGID_VARIANTS = {
    "saturation": {"robust": {"kind": "saturation", "d_max": 1.0}},
    "dead-band": {"dead_band": 0.01},
    "no-online-learning": {"online_learning": False},
    "min-max": {"robust": {"kind": "min_max", "d_max": 0.5}},
    "smooth": {"robust": {"kind": "smooth", "d_max": 1.0}},
}


@pytest.fixture(scope="module")
def rigid_variants() -> dict[str, cram.Results]:
    return {
        name: rigid_learner(cram.RigidNeuroadaptive(**kw)).run(trials=3, keep=[3])
        for name, kw in RIGID_VARIANTS.items()
    }


@pytest.mark.parametrize("name", list(RIGID_VARIANTS))
def test_rigid_variants_stay_bounded(rigid_variants, name):
    result = rigid_variants[name]
    for key, value in RIGID_VARIANTS[name].items():
        assert result.config["controller"][key] == value
    assert result.status == ["completed"] * 3
    assert np.all(result.rms_tip_error < 0.1), result.rms_tip_error  # measured ≤ 0.033 m
    assert np.all(result.peak_torque < 10.0), result.peak_torque  # measured ≤ 2.3 N·m
    assert np.all(np.isfinite(result.weight_norm)) and result.weight_norm[-1] < 10.0
    log = result.trial(3)
    assert np.all(np.isfinite(log.theta)) and np.abs(log.theta - log.theta_d).max() < 0.2


def test_rigid_variants_change_the_control(rigid_variants):
    base = rigid_learner(cram.RigidNeuroadaptive()).run(trials=3)
    for name, result in rigid_variants.items():
        assert not np.array_equal(result.rms_torque, base.rms_torque), name


def test_smooth_and_saturation_robust_terms():
    """d_max² z/(d_max‖z‖+ε) (23) equals d_max z/(‖z‖+ε) (18) at d_max = 1, not at d_max = 2."""

    def run(kind, d_max):
        robust = {"kind": kind, "d_max": d_max}
        return rigid_learner(cram.RigidNeuroadaptive(robust=robust)).run(trials=1).rms_tip_error[0]

    assert run("smooth", 1.0) == run("saturation", 1.0)
    assert run("smooth", 2.0) != run("saturation", 2.0)


# -- trajectories -----------------------------------------------------------------------------
def test_sampled_catching_task_matches_the_task(trial_one):
    task = cram.CatchingTask.paper()
    t = np.arange(T_STEPS + 1) * 1e-3
    th, thd, thdd = task.sample(t)
    sampled = cram.SampledTrajectory(1e-3, th, thd, thdd, hold_start=task.hold_start)
    assert math.isclose(sampled.duration, task.duration, rel_tol=1e-12)
    assert sampled.hold_start == task.hold_start
    np.testing.assert_allclose(sampled.sample(t[:-1:37])[0], th[:-1:37], atol=1e-12)
    result = paper_learner(trajectory=sampled).run(trials=1)
    assert result.status == ["completed"]
    e_task = trial_one["E"].rms_tip_error[0]
    e_sampled = result.rms_tip_error[0]
    assert abs(e_sampled - e_task) <= 0.05 * e_task, (e_sampled, e_task)  # measured 0.0000 % apart


def test_point_to_point_task_runs():
    start = cram.CatchingTask.paper().sample([0.0])[0][0]
    task = cram.PointToPoint(start, start + np.array([0.3, -0.2]), move_time=1.5, hold_time=0.5)
    assert math.isclose(task.duration, 2.0)
    result = paper_learner(trajectory=task).run(trials=2)
    assert result.status == ["completed"] * 2
    assert np.all(result.steps == 2000)
    assert result.rms_tip_error[1] < result.rms_tip_error[0]


# -- presets and overrides ------------------------------------------------------------------
def test_unknown_scheme_raises_value_error():
    with pytest.raises(ValueError, match="scheme"):
        cram.Neuroadaptive.paper("G")


def test_preset_overrides():
    c = cram.Neuroadaptive.paper("E", beta=0.5)
    assert c.config["beta"] == 0.5
    assert cram.Neuroadaptive.paper("E").config["beta"] == 1.0  # the preset is untouched
    d = cram.Neuroadaptive.paper("e", modifications={"robust_term": False})
    assert d.name == "E"
    assert d.config["modifications"]["robust_term"] is False
    assert d.config["modifications"]["alpha_leakage"] is True  # nested dicts merge
    w = c.with_overrides(nu=2.0)
    assert w.config["nu"] == 2.0 and w.config["beta"] == 0.5 and w.name == "E"
    learner = paper_learner(c)
    assert learner.config()["controller"]["beta"] == 0.5


def test_schemes_are_sets_of_modifications():
    mods = {s: cram.Neuroadaptive.paper(s).config["modifications"] for s in cram.SCHEMES}
    on = {s: {k for k, v in m.items() if v} for s, m in mods.items()}
    assert on["A"] == set()
    assert on["A"] < on["B"] < on["C"] < on["D"] < on["E"]
    assert on["E"] == {"optimal_factor", "online_learning", "robust_term", "alpha_leakage"}


def test_override_changes_the_result(trial_one):
    slow = paper_learner(cram.Neuroadaptive.paper("E", beta=0.5)).run(trials=1)
    assert slow.rms_tip_error[0] != trial_one["E"].rms_tip_error[0]


def test_bad_override_is_a_config_error():
    with pytest.raises(cram.ConfigError, match="beta"):
        paper_learner(cram.Neuroadaptive.paper("E", beta=-1.0))
    with pytest.raises(cram.ConfigError):
        paper_learner(cram.Neuroadaptive.paper("E", no_such_field=1.0))


def test_overriding_a_tagged_section_replaces_it_whole():
    # Switching `robust` from saturation to the modelling-error term must drop `d_max`
    # (a field-by-field merge would leave it behind and the config would be rejected).
    ctl = cram.RigidNeuroadaptive(robust={"kind": "saturation", "d_max": 1.0})
    switched = ctl.with_overrides(robust={"kind": "modelling_error"})
    assert switched.config["robust"] == {"kind": "modelling_error"}
    learner = cram.Learner(cram.RigidArm.paper(), cram.CatchingTask.paper(), switched)
    assert learner.run(trials=1, keep=()).status == ["completed"]
    # A plain nested dict still merges field by field.
    tuned = cram.Neuroadaptive.paper("E", modifications={"robust_term": False})
    assert tuned.config["modifications"]["optimal_factor"] is True
    assert tuned.config["modifications"]["robust_term"] is False
