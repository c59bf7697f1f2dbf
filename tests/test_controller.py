"""The native controller stepped from Python: equivalence with the built-in trial, evaluate
without side effects, readable networks, exact save/load, checked inputs."""

from __future__ import annotations

import threading

import numpy as np
import pytest

import cram
from conftest import SHORT_MOVE
from cram import _cram


def same_metrics(a: dict, b: dict) -> bool:
    """Equal metric dicts, NaN (an undefined metric) equal to NaN."""

    def nan(v: object) -> bool:
        return isinstance(v, float) and bool(np.isnan(v))

    return a.keys() == b.keys() and all(a[k] == b[k] or (nan(a[k]) and nan(b[k])) for k in a)


def short_task() -> cram.CatchingTask:
    """The catching task with a shorter path and hold (1.6 s), so the tests stay fast."""
    return cram.CatchingTask.paper(stop_y=0.1, hold_time=0.3)


def config_of(preset: str) -> cram.ControllerConfig:
    """The controller config of a named preset, whatever its kind."""
    data = _cram.default_config(preset)
    return cram.ControllerConfig(data["controller"], data["name"])


def arm_for(config: cram.ControllerConfig):
    return cram.RigidArm.paper() if config.arm_kind == "rigid" else cram.ElasticArm.paper()


def python_trial(ctl: cram.Controller, arm) -> dict:
    """One trial driven from Python: ``ctl.step`` then ``arm.step``, period by period."""
    ctl.reset()
    x = ctl.initial_state()
    h = ctl.period
    for k in range(ctl.steps):
        u = ctl.step(k * h, x)
        x = arm.step(x, u, h)
    return ctl.metrics()


def test_presets_cover_every_controller_kind():
    kinds = {_cram.default_config(p)["controller"]["kind"] for p in _cram.PRESETS}
    assert kinds == set(cram.CONTROLLER_KINDS)
    assert set(cram.SCHEMES) <= set(_cram.PRESETS)


@pytest.mark.parametrize("preset", _cram.PRESETS)
def test_a_python_loop_reproduces_learner_run_bitwise(preset):
    config = config_of(preset)
    task = short_task()
    arm = arm_for(config)
    learner = cram.Learner(arm, task, config)
    result = learner.run(5, keep=())
    ctl = config.build(task, period=1e-3, arm=arm)
    external = [python_trial(ctl, arm) for _ in range(5)]
    for k in (1, 5):
        built_in = learner.history()[k - 1]
        assert built_in["status"] == "completed", (preset, k, built_in["message"])
        assert built_in["steps"] > 1000
        # Every metric, compared with == (bitwise for floats).
        assert external[k - 1] == built_in, (preset, k)
        assert result.at(k)["rms_tip_error"] == external[k - 1]["rms_tip_error"]


def test_evaluate_changes_nothing_and_equals_step():
    ctl = cram.Neuroadaptive.paper("E").build(short_task(), period=1e-3)
    arm = cram.ElasticArm.paper()
    x = ctl.initial_state()
    for k in range(300):
        t = k * ctl.period
        cells, weights, metrics = ctl.stored_cells, ctl.weights(), ctl.metrics()
        u_eval = ctl.evaluate(t, x)
        assert ctl.stored_cells == cells
        assert all(np.array_equal(a, b) for a, b in zip(ctl.weights(), weights))
        assert same_metrics(ctl.metrics(), metrics)
        u = ctl.step(t, x)
        np.testing.assert_array_equal(u_eval, u)
        x = arm.step(x, u, ctl.period)
    assert ctl.stored_cells > 0
    assert ctl.metrics()["steps"] == 300


def test_desired_passed_in_equals_the_task_sample():
    task = short_task()
    a = cram.Neuroadaptive.paper("E").build(task)
    b = cram.Neuroadaptive.paper("E").build(task)
    arm = cram.ElasticArm.paper()
    x = a.initial_state()
    for k in range(200):
        t = k * a.period
        th, thd, thdd = task.sample([t])
        desired = np.concatenate([th[0], thd[0], thdd[0]])
        u = a.step(t, x)
        np.testing.assert_array_equal(b.step(t, x, desired), u)
        x = arm.step(x, u, a.period)
    assert same_metrics(a.metrics(), b.metrics())


def test_networks_are_readable():
    ctl = cram.Neuroadaptive.paper("E").build(short_task())
    python_trial(ctl, cram.ElasticArm.paper())
    nets = ctl.networks()
    assert len(nets) == 3
    assert sum(n.stored_cells for n in nets) == ctl.stored_cells > 0
    weights = ctl.weights()
    assert [w.shape for w in weights] == [(n.stored_cells, 2) for n in nets]
    assert np.isclose(np.sqrt(sum(float(np.sum(w**2)) for w in weights)), ctl.weight_norm)
    assert cram.MotorPd().build(short_task()).networks() == []
    rigid = cram.RigidNeuroadaptive().build(short_task())
    assert rigid.state_size == 4 and len(rigid.networks()) == 1


def test_save_and_load_are_exact(tmp_path):
    arm = cram.ElasticArm.paper()
    ctl = cram.Neuroadaptive.paper("E").build(short_task())
    for _ in range(2):
        python_trial(ctl, arm)
    ctl.save(tmp_path / "e.ctl")
    again = cram.Controller.load(tmp_path / "e.ctl")
    assert again.stored_cells == ctl.stored_cells and again.period == ctl.period
    assert all(np.array_equal(a, b) for a, b in zip(again.weights(), ctl.weights()))
    assert python_trial(again, arm) == python_trial(ctl, arm)


def test_bad_inputs_name_the_argument():
    ctl = cram.Neuroadaptive.paper("E").build(short_task())
    with pytest.raises(ValueError, match="`x`"):
        ctl.step(0.0, np.zeros(4))
    with pytest.raises(ValueError, match="`x`"):
        ctl.step(0.0, [0.0] * 7 + [float("nan")])
    with pytest.raises(ValueError, match="`desired`"):
        ctl.step(0.0, ctl.initial_state(), np.zeros(5))
    with pytest.raises(ValueError, match="`t`"):
        ctl.step(float("inf"), ctl.initial_state())
    with pytest.raises(ValueError, match="`period`"):
        cram.Neuroadaptive.paper("E").build(short_task(), period=0.0)
    with pytest.raises(cram.ConfigError, match="needs an rigid arm|rigid"):
        cram.RigidNeuroadaptive().build(short_task(), arm=cram.ElasticArm.paper())


def test_a_diverged_trial_matches_too_and_the_torque_keeps_coming():
    task = short_task()
    trial = {"bounds": {"max_joint_error": 1e-3}}
    arm = cram.ElasticArm.paper()
    config = cram.Neuroadaptive.paper("A")
    built_in, _ = cram.Learner(arm, task, config, trial=trial).run_trial()
    assert built_in["status"] == "diverged"
    ctl = config.build(task, trial=trial)
    x = ctl.initial_state()
    k = 0
    while ctl.metrics()["status"] == "completed":
        u = ctl.step(k * ctl.period, x)
        x = arm.step(x, u, ctl.period)
        k += 1
    # Stopped where the built-in loop stops: every metric the same.
    assert same_metrics(ctl.metrics(), built_in) and k == built_in["steps"] + 1
    # The loop may go on (it decides for itself); the trial's errors and torques stay as they were.
    for j in range(k, k + 10):
        x = arm.step(x, ctl.step(j * ctl.period, x), ctl.period)
    after = ctl.metrics()
    assert same_metrics(
        {m: after[m] for m in after if m not in ("stored_cells", "weight_norm")},
        {m: built_in[m] for m in built_in if m not in ("stored_cells", "weight_norm")},
    )


def test_a_full_memory_raises_capacity_error_and_fails_the_trial():
    networks = [{"max_cells": 30, "reserve_cells": 30}] * 3
    ctl = cram.Neuroadaptive.paper("E", networks=networks).build(short_task())
    arm = cram.ElasticArm.paper()
    x = ctl.initial_state()
    with pytest.raises(cram.CapacityError):
        for k in range(ctl.steps):
            x = arm.step(x, ctl.step(k * ctl.period, x), ctl.period)
    assert ctl.metrics()["status"] == "failed"


def test_a_period_given_twice_must_agree():
    """``period=`` and ``trial={"period": …}`` are one setting: different values are an
    error (the trial's used to be ignored), equal ones or either alone are fine."""
    config = cram.Neuroadaptive.paper("E")
    with pytest.raises(cram.ConfigError, match="disagree"):
        config.build(short_task(), period=1e-3, trial={"period": 2e-3})
    assert config.build(short_task(), trial={"period": 2e-3}).period == 2e-3
    assert config.build(short_task(), period=2e-3, trial={"period": 2e-3}).period == 2e-3
    assert config.build(short_task()).period == 1e-3


def test_evaluate_is_step_under_torque_and_rate_limits():
    """With the actuator's limits acting, ``evaluate`` gives the torque ``step`` then gives
    (the same period on a copy, limits included) and changes nothing."""
    trial = {"actuator": {"torque_limit": [2.0], "rate_limit": [200.0]}}
    ctl = cram.Neuroadaptive.paper("E").build(short_task(), trial=trial)
    arm = cram.ElasticArm.paper()
    x = ctl.initial_state()
    clipped = 0
    for k in range(200):
        t = k * ctl.period
        u_eval = ctl.evaluate(t, x)
        u = ctl.step(t, x)
        np.testing.assert_array_equal(u_eval, u)
        clipped += int(np.any(np.abs(u) >= 2.0))
        x = arm.step(x, u, ctl.period)
    assert clipped > 0, "the torque limit never acted"
    assert ctl.metrics()["saturated_fraction"] > 0


def test_a_controller_for_the_other_arm_says_which_arm_it_drives():
    message = "`rigid_neuroadaptive` drives the rigid arm, but the arm is elastic"
    with pytest.raises(cram.ConfigError, match=message):
        cram.RigidNeuroadaptive().build(arm=cram.ElasticArm.paper())


@pytest.mark.parametrize(
    "make",
    [
        lambda: cram.Neuroadaptive.paper("E", gain=3),
        lambda: cram.Neuroadaptive.paper("E").with_overrides(gain=3),
        lambda: cram.ModelBased(gain=3),
        lambda: cram.MotorPd(gain=3),
        lambda: cram.RigidNeuroadaptive(gain=3),
        lambda: cram.JointPd(gain=3),
    ],
)
def test_unknown_controller_options_are_refused_where_given(make):
    with pytest.raises(cram.ConfigError, match="`controller.gain`: unknown field") as info:
        make()
    assert info.value.loc == ("controller", "gain")


def test_bad_controller_values_are_refused_where_given():
    with pytest.raises(cram.ConfigError, match="epsilon"):
        cram.Neuroadaptive.paper("E", epsilon=-1.0)
    assert cram.Neuroadaptive.paper("E", epsilon=0.1).config["epsilon"] == 0.1


def test_a_step_outside_the_trajectory_is_an_error():
    ctl = cram.Neuroadaptive.paper("E").build(SHORT_MOVE, period=1e-3)
    x = ctl.initial_state()
    last = (ctl.steps - 1) * ctl.period
    assert np.all(np.isfinite(ctl.step(last, x)))
    for t in (100.0, SHORT_MOVE.duration + 0.01, -0.001):
        for method in (ctl.step, ctl.evaluate):
            with pytest.raises(
                ValueError, match=r"`t` = .* is outside the trajectory, which runs from 0 to 1\.5"
            ):
                method(t, x)
    desired = np.concatenate(
        SHORT_MOVE.sample([SHORT_MOVE.duration]), axis=1
    ).ravel()  # the caller's own sample
    assert np.all(np.isfinite(ctl.step(100.0, x, desired)))


@pytest.mark.hardening
def test_a_controller_saved_in_one_thread_steps_in_another(tmp_path):
    ctl = cram.Neuroadaptive.paper("E").build(cram.CatchingTask.paper(stop_y=0.1, hold_time=0.3))
    arm = cram.ElasticArm.paper()
    errors: list[BaseException] = []
    stop = threading.Event()

    def saver() -> None:
        try:
            while not stop.is_set():
                ctl.save(tmp_path / "ctl.cram")  # writes with the GIL released
        except BaseException as e:  # noqa: BLE001 - reported below
            errors.append(e)

    thread = threading.Thread(target=saver)
    thread.start()
    try:
        x = ctl.initial_state()
        for k in range(400):
            x = arm.step(x, ctl.step(k * ctl.period, x), ctl.period)
    except RuntimeError as e:
        errors.append(e)
    finally:
        stop.set()
        thread.join()
    assert not errors, errors
    assert cram.Controller.load(tmp_path / "ctl.cram").stored_cells <= ctl.stored_cells
