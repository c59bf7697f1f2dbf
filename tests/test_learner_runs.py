"""A learner's run: long runs stay bounded, divergence ends a trial with a readable message and finite
logs, undefined metrics are NaN, a run that stops early says so."""

from __future__ import annotations

import io
import math
import re

import numpy as np
import pytest

import cram
from conftest import SHORT_MOVE, assert_finite_arrays, blowing_up, paper_learner
from cram.progress import Progress

T_STEPS = 7550


@pytest.fixture(scope="module")
def long_run() -> tuple[cram.Learner, cram.Results]:
    learner = paper_learner("E")
    return learner, learner.run(trials=200, keep=[])


UNSTABLE = {"beta": 1e6, "g3": [2e4, 2e4]}


@pytest.mark.soak
def test_long_run_stays_bounded(long_run):
    learner, result = long_run
    assert result.status == ["completed"] * 200
    # measured over 200 trials: peak weight norm 275 (at trial 200; 283 at trial 208 of a
    # 1000-trial run, ≈ 230 from trial 300 on), 1016 stored cells (1042 after 1000 trials)
    assert result.weight_norm.max() < 400.0, result.weight_norm.max()
    assert result.stored_cells.max() < 1200, result.stored_cells.max()
    assert np.all(np.isfinite(result.weight_norm))
    assert np.all(np.diff(result.stored_cells) >= 0)
    assert learner.stored_cells == result.stored_cells[-1]


@pytest.mark.soak
def test_long_run_learning_curve_does_not_drift_up(long_run):
    _, result = long_run
    e = result.rms_tip_error
    early, late = e[50:100].mean(), e[150:200].mean()
    assert late <= 1.2 * early, (early, late)  # measured late/early = 0.91
    assert e[150:200].max() < e[0]  # every late trial beats the first (measured 0.0026 vs 0.0040)


@pytest.mark.hardening
def test_divergence_is_reported_with_signal_bound_and_time():
    learner = paper_learner("A", **UNSTABLE)
    result = learner.run(trials=3, keep=[1])
    assert result.status == ["diverged"]  # the run stops at the diverged trial
    assert result.diverged and not result.interrupted
    message = result.messages[0]
    assert message and ("left the bound" in message or "non-finite" in message), message
    match = re.search(r"t = ([0-9.eE+-]+)", message)
    assert match, message
    log = result.trial(1)
    assert 0 < len(log) < T_STEPS
    assert result.steps[0] == len(log)
    for f, v in log.arrays.items():
        assert np.all(np.isfinite(v)), f
    t_fail = float(match[1])
    assert log.t[-1] <= t_fail <= log.t[-1] + 2e-3, (t_fail, log.t[-1])
    # Diverged long before the hold phase: its hold metrics are undefined (NaN), the rest finite.
    hold = ("residual_vibration", "hold_rms_tip_error")
    assert t_fail < cram.CatchingTask.paper().hold_start
    assert all(np.isnan(result.metrics[m][0]) for m in hold)
    assert_finite_arrays({m: v for m, v in result.metrics.items() if m not in hold})


@pytest.mark.hardening
def test_divergence_does_not_stop_the_run_when_asked():
    result = paper_learner("A", **UNSTABLE).run(trials=2, stop_on_divergence=False)
    assert result.status == ["diverged", "diverged"]


@pytest.mark.hardening
@pytest.mark.parametrize("overrides", [{"nu": 1e200}, {"beta": 1e308}, {"g1": [1e308, 1e308]}])
def test_diverged_log_is_finite(overrides):
    """BUG repro (nu = 1e200): the kept log of a diverged trial holds inf in `r_norm`."""
    result = paper_learner("E", **overrides).run(trials=1, keep=[1])
    assert result.status == ["diverged"]
    for f, v in result.trial(1).arrays.items():
        assert np.all(np.isfinite(v)), f


@pytest.mark.hardening
@pytest.mark.parametrize("overrides", [{"nu": 1e200}, {"beta": 1e308}])
def test_diverged_weights_stay_finite(overrides):
    """BUG repro: a trial that blows up leaves NaN (scheme E, nu = 1e200) or inf weights in the
    network, so every later trial diverges at t = 0."""
    learner = paper_learner("E", **overrides)
    result = learner.run(trials=1)
    assert result.status == ["diverged"]
    assert math.isfinite(learner.weight_norm), learner.weight_norm


@pytest.mark.hardening
def test_divergence_message_is_readable():
    """BUG repro: the offending value is printed in fixed point, so a 1e300 torque makes a
    300-digit message."""
    result = paper_learner("E", g1=[1e308, 1e308]).run(trials=1)
    message = result.messages[0]
    assert "left the bound" in message or "non-finite" in message
    assert len(message) < 200, message


@pytest.mark.hardening
def test_undefined_metrics_are_nan_never_a_perfect_score():
    ctl = cram.Neuroadaptive.paper("E").build(cram.CatchingTask.paper(stop_y=0.1, hold_time=0.3))
    before = ctl.metrics()
    assert before["steps"] == 0
    undefined = ("rms_tip_error", "peak_torque", "residual_vibration", "rms_torque", "saturated_fraction")
    assert all(np.isnan(before[m]) for m in undefined), before


@pytest.mark.hardening
@pytest.mark.parametrize("preset, gain", [("motor_pd", 1e8), ("A", 1e8), ("E", 1e6)])
def test_a_blown_up_state_is_diverged_under_every_controller(preset, gain):
    result = blowing_up(preset, gain).learner().run(1)
    assert result.status == ["diverged"], result.messages
    assert "t = " in result.messages[0]


def test_a_run_that_stops_early_says_so_in_its_result_and_progress_line():
    learner = cram.Learner(
        cram.ElasticArm.paper(),
        SHORT_MOVE,
        cram.Neuroadaptive.paper("E"),
        trial={"bounds": {"max_joint_error": 1e-4}},
    )
    stream = io.StringIO()
    board = Progress({"E": 20}, stream=stream)
    result = learner.run(trials=20, progress=board)
    board.close()
    assert result.status == ["diverged"]
    assert result.stopped_early.startswith("ran 1 of the 20 trials asked for: trial 1 diverged: joint error")
    assert "stopped early" in repr(result)
    last = stream.getvalue().rstrip("\n").split("\r")[-1]
    assert last.startswith("E:   5%|") and "| 1/20 [" in last, last
    assert last.endswith(", stopped: trial 1 diverged]"), last
    whole = cram.Learner(cram.ElasticArm.paper(), SHORT_MOVE).run(trials=1)
    assert whole.stopped_early is None and "stopped" not in repr(whole)
