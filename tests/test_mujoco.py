"""The arm built in MuJoCo (cram.mujoco) and the cram controller on it (examples/mujoco_arm.py)
agree with cram's own plant and loop. Runs where MuJoCo is installed (the `mujoco` extra)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

import cram

pytest.importorskip("mujoco")

from cram.mujoco import MujocoArm, mjcf  # noqa: E402

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "mujoco_arm.py"


def load_example():
    spec = importlib.util.spec_from_file_location("mujoco_arm", EXAMPLE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_mujoco_open_loop_matches_cram_rk4():
    plant = cram.ElasticArm.paper()
    arm = MujocoArm(plant.params(), 1e-3)
    x = np.array([0.3, 0.9, 0.0, 0.0, 0.25, 0.95, 0.0, 0.0])
    arm.reset(x)
    for k in range(500):
        u = np.array([np.sin(0.01 * k), 0.5 * np.cos(0.02 * k)])
        arm.step(u)
        x = plant.step(x, u, 1e-3)
    np.testing.assert_allclose(arm.state(), x, rtol=0, atol=1e-9)


# C and F, not E: E's robust term amplifies last-bit differences between the two integrators
# (the scheme is chaotic; about 1e-6 after one trial), which would measure E rather than the model.
@pytest.mark.parametrize("scheme", ["C", "F"])
def test_trial_one_on_mujoco_agrees_with_crams_loop(scheme):
    example = load_example()
    plant = cram.ElasticArm.paper()
    task = cram.CatchingTask.paper()
    config = cram.Neuroadaptive.paper(scheme)
    ctl = config.build(task, period=1e-3, arm=plant)
    (mujoco_trial,) = example.run(ctl, MujocoArm(plant.params(), 1e-3), trials=1)
    own = cram.Learner(plant, task, config).run(1, keep=())
    assert mujoco_trial["status"] == "completed"
    assert mujoco_trial["steps"] == own.steps[0] == 7550
    ours = float(own.rms_tip_error[0])
    assert abs(mujoco_trial["rms_tip_error"] - ours) <= 1e-12 * ours
    assert mujoco_trial["rms_tip_error"] != ours  # a different integrator: not the same bits


def test_simulate_is_the_steps_and_gravity_is_refused():
    plant = cram.ElasticArm.paper()
    arm = MujocoArm(plant.params(), 1e-3)
    x = np.array([0.3, 0.9, 0.0, 0.0, 0.25, 0.95, 0.0, 0.0])
    torques = np.array([[1.0, -0.5], [0.2, 0.3], [0.0, 0.0]])
    states = arm.simulate(x, torques)
    arm.reset(x)
    for k, u in enumerate(torques):
        arm.step(u)
        assert np.array_equal(arm.state(), states[k + 1])
    assert states.shape == (4, 8) and np.array_equal(states[0], x)
    with pytest.raises(ValueError, match="horizontal plane"):
        mjcf({**plant.params(), "gravity": 9.81}, 1e-3)
