"""Trajectories (catching task, point-to-point, sampled): fuzzed parameters give finite samples or a
clean error; messages name the argument."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import cram
from conftest import (
    FUZZ,
    any_float,
    assert_finite_arrays,
    call_cleanly,
    junk,
    matrices,
    scalars,
    vectors,
)

CATCHING_KEYS = ["start", "speed", "ramp_time", "stop_y", "stop_time", "hold_time", "lengths", "elbow_up"]


SAMPLE_TIMES = np.array([0.0, 0.1, 1.0, 5.0, 5.3, 5.5, 7.0, 1e3, 1e300, -1.0])


def _check_task(task) -> None:
    duration = task.duration
    assert math.isfinite(duration) and duration > 0
    th, thd, thdd = task.sample(SAMPLE_TIMES)
    assert th.shape == thd.shape == thdd.shape == (len(SAMPLE_TIMES), 2)
    assert_finite_arrays((th, thd, thdd))


@pytest.mark.fuzz
@pytest.mark.filterwarnings("ignore:Casting complex values to real")
@FUZZ
@given(
    overrides=st.dictionaries(
        st.sampled_from(CATCHING_KEYS + ["bogus"]),
        st.one_of(any_float, st.lists(any_float, min_size=2, max_size=2), vectors(2), junk),
        max_size=4,
    )
)
def test_fuzz_catching_task(overrides):
    task, _ = call_cleanly(cram.CatchingTask.paper, **overrides)
    if task is None:
        return
    th, thd, thdd = task.sample(SAMPLE_TIMES[:7])
    assert th.shape == (7, 2)
    call_cleanly(task.sample, SAMPLE_TIMES)


@pytest.mark.fuzz
@pytest.mark.filterwarnings("ignore:Casting complex values to real")
@FUZZ
@given(
    speed=st.floats(0.01, 1.0),
    ramp_time=st.floats(0.05, 2.0),
    stop_time=st.floats(0.05, 2.0),
    hold_time=st.floats(0.0, 5.0),
    stop_y=st.floats(0.3, 0.9),
    x=st.floats(0.5, 1.5),
)
def test_fuzz_catching_task_moderate_gives_finite_samples(speed, ramp_time, stop_time, hold_time, stop_y, x):
    kwargs = dict(
        speed=speed,
        ramp_time=ramp_time,
        stop_time=stop_time,
        hold_time=hold_time,
        stop_y=stop_y,
        start=[x, 0.0],
    )
    task, exc = call_cleanly(cram.CatchingTask.paper, **kwargs)
    if exc is not None:
        assert isinstance(exc, cram.ConfigError)  # e.g. the stop lies inside the ramp
        return
    _check_task(task)


@pytest.mark.fuzz
@pytest.mark.filterwarnings("ignore:Casting complex values to real")
@FUZZ
@given(
    start=vectors(2),
    goal=vectors(2),
    move_time=scalars,
    hold_time=scalars,
    blend=st.one_of(st.sampled_from(["quintic", "septic", "cubic", ""]), junk),
)
def test_fuzz_point_to_point(start, goal, move_time, hold_time, blend):
    task, _ = call_cleanly(cram.PointToPoint, start, goal, move_time, hold_time, blend)
    if task is not None:
        call_cleanly(task.sample, SAMPLE_TIMES)


@pytest.mark.fuzz
@pytest.mark.filterwarnings("ignore:Casting complex values to real")
@FUZZ
@given(
    start=st.lists(st.floats(-10, 10), min_size=2, max_size=2),
    goal=st.lists(st.floats(-10, 10), min_size=2, max_size=2),
    move_time=st.floats(1e-3, 1e3),
    hold_time=st.floats(0.0, 10.0),
    blend=st.sampled_from(["quintic", "septic"]),
)
def test_fuzz_point_to_point_moderate_gives_finite_samples(start, goal, move_time, hold_time, blend):
    task = cram.PointToPoint(start, goal, move_time, hold_time, blend)
    _check_task(task)
    th, thd, _ = task.sample([0.0, task.duration])
    np.testing.assert_allclose(th, [start, goal], atol=1e-9 * (1 + np.abs(goal).max()))
    np.testing.assert_array_equal(thd[0], [0.0, 0.0])


@pytest.mark.fuzz
@pytest.mark.filterwarnings("ignore:Casting complex values to real")
@FUZZ
@given(
    dt=scalars,
    theta=matrices(2),
    theta_dot=matrices(2),
    theta_ddot=matrices(2),
    hold_start=st.one_of(st.none(), scalars),
)
def test_fuzz_sampled_trajectory(dt, theta, theta_dot, theta_ddot, hold_start):
    task, _ = call_cleanly(cram.SampledTrajectory, dt, theta, theta_dot, theta_ddot, hold_start)
    if task is not None:
        call_cleanly(task.sample, SAMPLE_TIMES)


@pytest.mark.hardening
def test_tiny_stop_time_gives_finite_samples_or_an_error():
    """BUG repro: a catching task with stop_time = 1e-100 is accepted, but θ_d is NaN from the
    stop on (the degree-6 stop polynomial overflows)."""
    task, exc = call_cleanly(cram.CatchingTask.paper, stop_time=1e-100)
    if exc is None:
        theta, _, _ = task.sample([5.0, 5.3, 6.0])
        assert np.all(np.isfinite(theta)), theta


@pytest.mark.hardening
def test_tiny_move_time_gives_finite_samples_or_an_error():
    """BUG repro: PointToPoint(move_time=1e-300) is accepted, but θ̈_d mid-move is NaN."""
    task, exc = call_cleanly(cram.PointToPoint, [0.0, 0.0], [1.0, 1.0], 1e-300)
    if exc is None:
        samples = task.sample([0.0, 5e-301, 1e-300])
        assert_finite_arrays(samples)


def test_point_to_point_names_the_argument_and_its_shape():
    # Any joint count from 1 to 7; `goal` must match `start`.
    with pytest.raises(ValueError, match=r"`goal` must have shape \(2,\).*got \(1,\)"):
        cram.PointToPoint([0.3, 0.5], [0.0], move_time=1.0)
    with pytest.raises(ValueError, match=r"`start` must have shape \(N,\) with N from 1 to 7.*got \(8,\)"):
        cram.PointToPoint([0.0] * 8, [0.0] * 8, move_time=1.0)
    with pytest.raises(ValueError, match=r"`start` must have shape \(N,\).*got \(1, 2\)"):
        cram.PointToPoint([[0.3, 0.5]], [0.4, 0.6], move_time=1.0)
