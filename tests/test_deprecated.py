"""The old spellings kept for one release: each still works as its new name does, and warns
(`DeprecationWarning`) naming the new name."""

from __future__ import annotations

import importlib
import sys

import numpy as np
import pytest

import cram
from conftest import SHORT_MOVE
from cram._deprecated import CONTROLLER_RENAMES, TRAJECTORY_RENAMES

RENAMED_CLASSES = [
    ("ElasticController", "Neuroadaptive"),
    ("MotorPD", "MotorPd"),
    ("RigidController", "RigidNeuroadaptive"),
    ("JointPD", "JointPd"),
    ("Task", "Trajectory"),
]


@pytest.mark.parametrize("old, new", RENAMED_CLASSES)
def test_an_old_class_name_warns_and_is_the_new_class(old, new):
    with pytest.warns(DeprecationWarning, match=rf"cram\.{old} is deprecated, use cram\.{new}"):
        cls = getattr(cram, old)
    assert cls is getattr(cram, new)
    with pytest.warns(DeprecationWarning, match=new):
        exec(f"from cram import {old}", {})


@pytest.mark.parametrize(
    "module, renames",
    [("cram.controllers", CONTROLLER_RENAMES), ("cram.trajectories", TRAJECTORY_RENAMES)],
)
def test_the_modules_keep_their_old_class_names_too(module, renames):
    mod = importlib.import_module(module)
    for old, new in renames.items():
        with pytest.warns(DeprecationWarning, match=rf"{module}\.{old} is deprecated, use {module}\.{new}"):
            assert getattr(mod, old) is getattr(mod, new)
    with pytest.raises(AttributeError, match="no attribute 'Nothing'"):
        mod.Nothing  # noqa: B018


def test_old_controller_classes_build_the_same_configs():
    with pytest.warns(DeprecationWarning):
        old = [
            cram.ElasticController.paper("C", beta=0.5),
            cram.MotorPD(kp=[100.0, 100.0]),
            cram.RigidController(dead_band=0.5),
            cram.JointPD(),
        ]
    new = [
        cram.Neuroadaptive.paper("C", beta=0.5),
        cram.MotorPd(kp=[100.0, 100.0]),
        cram.RigidNeuroadaptive(dead_band=0.5),
        cram.JointPd(),
    ]
    for a, b in zip(old, new):
        assert type(a) is type(b) and a.config == b.config and a.name == b.name


def test_the_old_module_cram_tasks_warns_and_gives_the_same_classes():
    sys.modules.pop("cram.tasks", None)
    with pytest.warns(DeprecationWarning, match="cram.tasks is deprecated, use cram.trajectories"):
        tasks = importlib.import_module("cram.tasks")
    assert tasks.Task is cram.Trajectory and tasks.CatchingTask is cram.CatchingTask


def metrics_bits(result: cram.Results) -> bytes:
    return b"".join(np.asarray(result.metrics[m]).tobytes() for m in cram.METRICS)


def test_learner_task_argument_warns_and_runs_the_same():
    controller = cram.Neuroadaptive.paper("E")
    new = cram.Learner(cram.ElasticArm.paper(), trajectory=SHORT_MOVE, controller=controller).run(1)
    warning = "Learner: the argument `task` is deprecated, use `trajectory`"
    with pytest.warns(DeprecationWarning, match=warning):
        learner = cram.Learner(cram.ElasticArm.paper(), task=SHORT_MOVE, controller=controller)
    assert metrics_bits(learner.run(1)) == metrics_bits(new)
    with pytest.raises(TypeError, match="give `trajectory` only"):
        cram.Learner(trajectory=SHORT_MOVE, task=SHORT_MOVE)


def test_build_task_argument_warns_and_steps_the_same():
    config = cram.Neuroadaptive.paper("E")
    new = config.build(trajectory=SHORT_MOVE, period=1e-3)
    with pytest.warns(DeprecationWarning, match="build: the argument `task` is deprecated"):
        old = config.build(task=SHORT_MOVE, period=1e-3)
    x = new.initial_state()
    assert old.steps == new.steps == 1500
    assert np.array_equal(old.step(0.0, x), new.step(0.0, x))


def test_native_controller_task_argument_warns_and_steps_the_same():
    config = cram.Neuroadaptive.paper("E").config
    new = cram.Controller(config, trajectory=SHORT_MOVE.native, period=1e-3)
    warning = "Controller: the argument `task` is deprecated, use `trajectory`"
    with pytest.warns(DeprecationWarning, match=warning):
        old = cram.Controller(config, task=SHORT_MOVE.native, period=1e-3)
    x = new.initial_state()
    assert np.array_equal(old.step(0.0, x), new.step(0.0, x))
    with pytest.raises(TypeError, match="give `trajectory` only"):
        cram.Controller(config, SHORT_MOVE.native, task=SHORT_MOVE.native)
    with pytest.raises(TypeError, match="missing the argument `trajectory`"):
        cram.Controller(config)


def test_sampled_trajectory_dt_warns_and_samples_the_same():
    t = np.arange(0.0, 1.0, 0.01)
    theta = np.column_stack([0.1 * t, -0.1 * t])
    rate = np.column_stack([np.full_like(t, 0.1), np.full_like(t, -0.1)])
    accel = np.zeros_like(theta)
    new = cram.SampledTrajectory(sample_period=0.01, theta=theta, theta_dot=rate, theta_ddot=accel)
    with pytest.warns(DeprecationWarning, match="SampledTrajectory: the argument `dt` is deprecated"):
        old = cram.SampledTrajectory(dt=0.01, theta=theta, theta_dot=rate, theta_ddot=accel)
    times = np.linspace(0.0, 1.2, 37)
    assert old.config() == new.config()
    for a, b in zip(old.sample(times), new.sample(times)):
        assert np.array_equal(a, b)
    assert np.array_equal(
        cram.SampledTrajectory(0.01, theta, rate, accel).sample(times)[0], new.sample(times)[0]
    )
    with pytest.raises(TypeError, match="missing `theta_dot`, `theta_ddot`"):
        cram.SampledTrajectory(0.01, theta)


def test_env_task_argument_and_attribute_warn_and_are_the_trajectory():
    envs = pytest.importorskip("cram.envs")
    with pytest.warns(DeprecationWarning, match="ElasticArmCatchEnv: the argument `task`"):
        env = envs.ElasticArmCatchEnv(task=SHORT_MOVE)
    assert env.trajectory is SHORT_MOVE and env.steps == 1500
    with pytest.warns(DeprecationWarning, match="ElasticArmCatchEnv.task is deprecated"):
        assert env.task is SHORT_MOVE
