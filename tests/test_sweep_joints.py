"""Sweeps over arms of other than two joints (1 and 3), on joint-space trajectories, through
the entry points users have: `cram.sweep` / `Sweep` + `run_sweep` from Python, and a sweep
file through `cram sweep` and `cram plot-sweep`. The swept values reach the experiment (its
config and its outcome), per-joint fields keep one value per joint, metrics are finite."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import cram
from cram import cli
from cram.results import METRICS
from cram.sweeps import Sweep, read_sweep, run_sweep

TRIALS = 2


def experiment_toml(lengths: list[float], controller: str = 'kind = "motor_pd"') -> str:
    """A short point-to-point move of every joint by 0.05 rad (0.4 s, a 0.05 s hold)."""
    n = len(lengths)
    start = np.linspace(-0.2, 0.2, n).round(3).tolist()
    goal = [round(s + 0.05, 3) for s in start]
    return (
        f'name = "n{n}"\ntrials = {TRIALS}\n\n[arm]\nkind = "elastic"\nlengths = {lengths}\n\n'
        f'[trajectory]\nkind = "point_to_point"\nstart = {start}\ngoal = {goal}\n'
        "move_time = 0.4\nhold_time = 0.05\n\n"
        f"[controller]\n{controller}\n"
    )


THREE = experiment_toml([0.5, 0.4, 0.3])
ONE = experiment_toml([0.6])


def base(text: str) -> dict:
    return cram.ExperimentConfig.from_toml(text).to_dict()


def assert_finite_completed(res: cram.SweepResults, points: int) -> None:
    assert len(res) == points and res.counts == {"completed": points}, res.messages
    for m in METRICS:
        values = res.metrics[m]
        assert values.shape == (points, TRIALS), (m, values.shape)
        if m not in ("residual_vibration", "hold_rms_tip_error", "saturated_fraction"):
            assert np.all(np.isfinite(values.astype(float))), (m, values)
    # The joint-space learning curve is there for every point and trial, and positive.
    assert np.all(res.metrics["rms_joint_error"] > 0)


def test_sweep_of_the_stiffness_of_a_three_joint_arm_from_python():
    stiffness = [5.0, 5000.0]
    sweep = Sweep(base(THREE), {"arm.stiffness.*": stiffness})
    assert len(sweep) == 2
    for point, k in zip(sweep.points, stiffness):
        # `*` sets every joint's value: the arm keeps three joints, each with the swept value.
        assert point.config["arm"]["stiffness"] == [k] * 3
        assert len(point.config["arm"]["lengths"]) == 3
        assert len(point.config["controller"]["kp"]) == 3
    res = run_sweep(sweep, ThreadPoolExecutor(2), progress=False)
    assert_finite_completed(res, 2)
    np.testing.assert_array_equal(res.axis("arm.stiffness.*"), stiffness)
    # The swept value reached the plant: the soft arm tracks the move worse than the stiff one.
    soft, stiff = res.metric("rms_joint_error", trial="last")
    assert soft > 1.1 * stiff, (soft, stiff)
    # Each point, run alone the way a sweep runs it, is a 3-joint experiment with these metrics.
    learner = cram.Learner.from_config(sweep.points[1].config)
    alone = learner.run(TRIALS, keep=[TRIALS])
    assert alone.trial(TRIALS).theta.shape[1] == 3 and alone.trial(TRIALS).torque.shape[1] == 3
    np.testing.assert_array_equal(alone.rms_joint_error, res.metrics["rms_joint_error"][1])


def test_sweep_of_one_joints_stiffness_leaves_the_others():
    sweep = Sweep(base(THREE), {"arm.stiffness.2": [60.0, 90.0]})
    first = sweep.base["arm"]["stiffness"]
    for point, k in zip(sweep.points, (60.0, 90.0)):
        assert point.config["arm"]["stiffness"] == [*first[:2], k]
    with pytest.raises(cram.ConfigError, match=r"arm.stiffness is a list of 3; '3' is not an index 0..2"):
        Sweep(base(THREE), {"arm.stiffness.3": [1.0]})


def test_sweep_of_a_gain_of_a_one_joint_arm_with_cram_sweep():
    gains = [1.0, 500.0]
    res = cram.sweep(base(ONE), {"controller.kp.0": gains}, executor=ThreadPoolExecutor(2), progress=False)
    assert_finite_completed(res, 2)
    assert [p.config["controller"]["kp"] for p in Sweep(base(ONE), {"controller.kp.0": gains}).points] == [
        [1.0],
        [500.0],
    ]
    low, high = res.metric("rms_joint_error", trial="last")
    # A stiffer position loop tracks the move better, and pushes harder.
    assert high < 0.97 * low, (low, high)
    peak_low, peak_high = res.metric("peak_torque", trial="last")
    assert peak_high > 1.5 * peak_low, (peak_low, peak_high)
    # A whole per-joint list is a value too; one of the wrong length is refused, naming the field.
    sweep = Sweep(base(ONE), {"controller.kp": [[10.0], [20.0]]})
    assert [p.config["controller"]["kp"] for p in sweep.points] == [[10.0], [20.0]]
    with pytest.raises(cram.ConfigError, match=r"controller.kp"):
        Sweep(base(ONE), {"controller.kp": [[10.0, 20.0]]})


def test_a_per_joint_list_as_an_axis_value_runs_and_plots_as_categories():
    gains = [[10.0, 5.0, 2.0], [40.0, 20.0, 8.0]]
    res = cram.sweep(base(THREE), {"controller.kp": gains}, executor=ThreadPoolExecutor(2), progress=False)
    assert_finite_completed(res, 2)
    assert res.axis("controller.kp").tolist() == ["[10.0, 5.0, 2.0]", "[40.0, 20.0, 8.0]"]
    low, high = res.metric("rms_joint_error", trial="last")
    assert high < low, (low, high)  # the stiffer position loop tracks better
    pytest.importorskip("matplotlib")
    from cram.sweeps import plot as sweep_plot

    fig = sweep_plot.metric_vs_axis(res, "controller.kp", "rms_joint_error")
    (ax,) = fig.axes
    assert [t.get_text() for t in ax.get_xticklabels()] == res.axis("controller.kp").tolist()
    assert ax.get_ylabel() == "RMS joint error [mrad]"


def test_sweep_file_of_a_three_joint_arm_through_the_command_line(tmp_path, capsys):
    (tmp_path / "three.toml").write_text(THREE, encoding="utf-8")
    sweep_file = tmp_path / "stiffness.toml"
    sweep_file.write_text(
        'base = "three.toml"\n\n[axes]\n"arm.stiffness.*" = [5.0, 5000.0]\n"trial.period" = [0.001, 0.002]\n',
        encoding="utf-8",
    )
    out = tmp_path / "out"
    code = cli.main(["sweep", str(sweep_file), "--out", str(out), "--jobs", "1", "--quiet"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    res = read_sweep(out)
    assert_finite_completed(res, 4)
    # The product, the last axis fastest: each point's config holds its values.
    assert res.axis("arm.stiffness.*").tolist() == [5.0, 5.0, 5000.0, 5000.0]
    assert res.axis("trial.period").tolist() == [0.001, 0.002, 0.001, 0.002]
    # A period of 2 ms runs half the control periods of 1 ms over the same move.
    steps = res.metric("steps", trial="last")
    assert steps[0] == 2 * steps[1] - 1 or steps[0] == 2 * steps[1], steps
    joint = res.metric("rms_joint_error", trial="last")
    assert joint[0] > joint[2] and joint[1] > joint[3], joint  # soft worse than stiff at each period
    pytest.importorskip("matplotlib")
    figure = tmp_path / "joint.png"
    code = cli.main(
        ["plot-sweep", str(out), "--x", "arm.stiffness.*", "--y", "rms_joint_error", "--by", "trial.period"]
        + ["--out", str(figure)]
    )
    assert code == 0, capsys.readouterr().err
    assert figure.is_file() and figure.stat().st_size > 5_000
