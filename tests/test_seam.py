"""The seam between core, binding and Python: names defined once in the core, typed result
attributes, the binding's own exceptions, and a learner built from native objects."""

from __future__ import annotations

import numpy as np
import pytest

import cram
from cram import _cram
from cram.results import LOG_FIELDS, METRICS, Results, TrialLog


def same_metrics(a: dict, b: dict) -> bool:
    """Equal metric dicts, NaN (an undefined metric) equal to NaN."""

    def nan(v: object) -> bool:
        return isinstance(v, float) and bool(np.isnan(v))

    return a.keys() == b.keys() and all(a[k] == b[k] or (nan(a[k]) and nan(b[k])) for k in a)


def test_metric_names_come_from_the_core_and_each_is_a_typed_attribute():
    assert METRICS == tuple(name for name, _, _, _ in _cram.METRIC_FIELDS)
    properties = {n for n, v in vars(Results).items() if isinstance(v, property)}
    assert set(METRICS) <= properties
    assert "__getattr__" not in vars(Results) and "__getattr__" not in vars(TrialLog)
    log_properties = {n for n, v in vars(TrialLog).items() if isinstance(v, property)}
    assert set(LOG_FIELDS) <= log_properties


def test_a_trials_metrics_and_log_have_the_names_python_lists():
    learner = cram.Learner(cram.ElasticArm.paper(), cram.CatchingTask.paper(stop_y=0.1, hold_time=0.3))
    metrics, log = learner.run_trial(log=True)
    assert set(METRICS) <= set(metrics)
    assert log is not None and set(log.arrays) == set(LOG_FIELDS)
    result = learner.results()
    assert result.rms_tip_error[0] == metrics["rms_tip_error"]
    assert result.steps.dtype.kind == "i" and result.steps[0] == len(log.t) == metrics["steps"]


def test_schemes_and_presets_come_from_the_core():
    assert cram.SCHEMES == _cram.SCHEMES
    assert set(cram.SCHEMES) <= set(_cram.PRESETS)
    for label in cram.SCHEMES:
        assert cram.Neuroadaptive.paper(label).config["kind"] == "neuroadaptive"
    with pytest.raises(ValueError, match="unknown preset"):
        _cram.default_config("nonsense")


def test_the_exceptions_are_the_bindings_own_and_re_exported():
    assert cram.ConfigError is _cram.ConfigError and cram.errors.ConfigError is _cram.ConfigError
    assert issubclass(cram.ConfigError, cram.CramError) and issubclass(cram.ConfigError, ValueError)
    assert issubclass(cram.CapacityError, RuntimeError) and issubclass(cram.CheckpointError, ValueError)
    with pytest.raises(cram.ConfigError, match="lengths"):
        cram.ElasticArm(lengths=[1.0, -1.0])
    with pytest.raises(cram.ConfigError, match="`controller.beta`") as info:
        cram.Neuroadaptive.paper("E", beta="fast").build()
    assert info.value.loc == ("controller", "beta")
    with pytest.raises(cram.ConfigError, match="`controller.g`"):
        # Three different gains on the paper's two-link arm (one value would fit any arm).
        cram.Learner(controller=cram.RigidNeuroadaptive(g=[1.0, 2.0, 3.0]))


def test_a_learner_takes_over_a_native_controllers_memory():
    arm, task = cram.ElasticArm.paper(), cram.CatchingTask.paper(stop_y=0.1, hold_time=0.3)
    ctl = cram.Neuroadaptive.paper("E").build(task)
    for _ in range(2):
        ctl.reset()
        x = ctl.initial_state()
        for k in range(ctl.steps):
            x = arm.step(x, ctl.step(k * ctl.period, x), ctl.period)
    learner = cram.Learner(arm, task, ctl)
    assert learner.stored_cells == ctl.stored_cells and learner.name == "E"
    metrics, _ = learner.run_trial()
    ctl.reset()
    x = ctl.initial_state()
    for k in range(ctl.steps):
        x = arm.step(x, ctl.step(k * ctl.period, x), ctl.period)
    assert same_metrics(ctl.metrics(), metrics)
    with pytest.raises(cram.ConfigError, match="rigid"):
        cram.Learner(cram.RigidArm.paper(), task, ctl)
