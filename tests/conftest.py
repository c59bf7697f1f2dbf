"""Shared fixtures of the Python test suite: the paper's arm, task and controller, and a
checker for "fails cleanly" (a Python exception of an allowed type, never a Rust panic)."""

from __future__ import annotations

import numpy as np
import pytest

import cram

#: Exceptions the native layer may raise on bad input (cram's errors are ValueErrors).
CLEAN_ERRORS = (ValueError, TypeError, OverflowError, cram.CramError)


def is_panic(exc: BaseException) -> bool:
    """Whether `exc` is PyO3's `pyo3_runtime.PanicException` (a BaseException: a Rust panic
    that crossed the boundary)."""
    return type(exc).__name__ == "PanicException" or type(exc).__module__ == "pyo3_runtime"


def call_cleanly(fn, *args, allowed=CLEAN_ERRORS, **kwargs):
    """Call `fn`; return `(value, None)` or `(None, exc)` when it raised one of `allowed`.
    Any other exception, and above all a Rust panic, fails the test."""
    try:
        return fn(*args, **kwargs), None
    except BaseException as exc:  # noqa: BLE001 - PanicException derives from BaseException
        if is_panic(exc):
            pytest.fail(f"Rust panic crossed into Python: {exc!r}")
        if isinstance(exc, (KeyboardInterrupt, SystemExit)):
            raise
        if not isinstance(exc, allowed):
            pytest.fail(f"unexpected {type(exc).__module__}.{type(exc).__qualname__}: {exc}")
        return None, exc


def assert_finite_arrays(value) -> None:
    """Every array or float in `value` (nested tuples/lists/dicts) is finite."""
    if isinstance(value, dict):
        for v in value.values():
            assert_finite_arrays(v)
    elif isinstance(value, (tuple, list)):
        for v in value:
            assert_finite_arrays(v)
    elif isinstance(value, (np.ndarray, float, np.floating)):
        arr = np.asarray(value)
        if arr.dtype.kind == "f":
            assert np.all(np.isfinite(arr)), f"non-finite output: {arr}"


#: Metrics over the final hold phase: undefined (NaN) for a trial that stopped before it.
HOLD_METRICS = ("residual_vibration", "hold_rms_tip_error")


def assert_defined_metrics(result) -> None:
    """The metrics of a `cram.Results` are finite wherever they are defined, and NaN
    exactly where not: every metric of a trial with no period, the torque increment of a
    one-period trial; a stopped trial's hold metrics may be either (NaN if it stopped before
    its hold) and its weight norm is the network's, whatever it became."""
    for i, status in enumerate(result.status):
        steps = int(result.steps[i])
        for m, values in result.metrics.items():
            v = np.asarray(values[i])
            if v.dtype.kind != "f":
                continue
            if steps == 0:
                assert np.isnan(v), (m, status, v)
            elif m == "rms_torque_increment" and steps == 1:
                assert np.isnan(v), (m, v)
            elif status != "completed" and (m in HOLD_METRICS or m == "weight_norm"):
                continue
            else:
                assert np.isfinite(v), f"trial {i + 1} ({status}): {m} = {v}"


@pytest.fixture(scope="session")
def paper_arm() -> cram.ElasticArm:
    return cram.ElasticArm.paper()


@pytest.fixture(scope="session")
def paper_task() -> cram.CatchingTask:
    return cram.CatchingTask.paper()


@pytest.fixture
def checked():
    """The `call_cleanly` helper, as a fixture."""
    return call_cleanly


def paper_learner(scheme: str = "E", **overrides) -> cram.Learner:
    """A learner of the paper's experiment with scheme `scheme` (or a baseline name)."""
    arm = cram.ElasticArm.paper()
    task = cram.CatchingTask.paper()
    if scheme == "model_based":
        controller: cram.ControllerConfig = cram.ModelBased(**overrides)
    elif scheme == "pd":
        controller = cram.MotorPD(**overrides)
    else:
        controller = cram.ElasticController.paper(scheme, **overrides)
    return cram.Learner(arm, task, controller)


@pytest.fixture
def make_learner():
    """`make_learner(scheme, **controller_overrides)` → a fresh paper learner."""
    return paper_learner
