"""Experiment configs: fuzzed controller values, work budgets, errors that name the field (and in TOML
the line), units from the field docs."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cram
from conftest import (
    FUZZ,
    any_float,
    assert_clean_in_child,
    assert_defined_metrics,
    assert_finite_arrays,
    call_cleanly,
    junk,
    short_config,
    vectors,
)

# A short task (0.4 s) so that every fuzzed experiment runs a whole trial quickly.
FUZZ_TRAJECTORY = {
    "kind": "point_to_point",
    "start": [-0.9273, 1.8546],
    "goal": [-0.8, 1.7],
    "move_time": 0.3,
    "hold_time": 0.1,
    "blend": "septic",
}


CONTROLLER_FIELDS = {
    "beta": "scalar",
    "nu": "scalar",
    "eta": "scalar",
    "epsilon": "scalar",
    "lambda": 2,
    "g1": 2,
    "g2": 2,
    "g3": 2,
    "gamma": 3,
}


NETWORK_FIELDS = ["cell_theta", "cell_rate", "cell_accel", "sigma"]


def controller_values(moderate_only: bool) -> st.SearchStrategy:
    value = st.floats(1e-3, 1e3) if moderate_only else st.one_of(any_float, junk, st.integers(-3, 3))

    def field(name):
        n = CONTROLLER_FIELDS[name]
        if n == "scalar":
            return value
        return st.one_of(st.lists(value, min_size=n, max_size=n), *(() if moderate_only else (vectors(n),)))

    fields = st.fixed_dictionaries({}, optional={name: field(name) for name in CONTROLLER_FIELDS})
    network = st.fixed_dictionaries(
        {},
        optional={
            **{name: value for name in NETWORK_FIELDS},
            "layers": st.integers(1, 30) if moderate_only else st.one_of(st.integers(-2, 30), junk),
            "offsets": st.sampled_from(["uniform", "asymmetric"] if moderate_only else ["uniform", "x"]),
            "basis": st.sampled_from(["cram", "cmac"] if moderate_only else ["cmac", 3]),
        },
    )
    mods = st.fixed_dictionaries(
        {},
        optional={
            k: st.booleans() if moderate_only else st.one_of(st.booleans(), junk)
            for k in ("optimal_factor", "online_learning", "robust_term", "alpha_leakage")
        },
    )
    return st.tuples(fields, network, mods)


def _build_and_run(preset, fields, network, mods):
    controller = dict(fields)
    if network:
        controller["networks"] = [
            {**cram.ExperimentConfig.paper(preset)["controller"]["networks"][i], **network} for i in range(3)
        ]
    if mods:
        controller["modifications"] = mods
    config, exc = call_cleanly(
        cram.ExperimentConfig.paper(preset, trials=1, trajectory=FUZZ_TRAJECTORY).replace,
        controller=controller,
    )
    if config is None:
        return None, exc
    learner, exc = call_cleanly(config.learner)
    if learner is None:
        return None, exc
    result, exc = call_cleanly(learner.run, trials=1, keep=[1])
    return result, exc


PAPER_ARM_PARAMS = cram.ElasticArm.paper().params()


def edited_toml(old: str, new: str) -> tuple[str, int]:
    text = short_config().to_toml()
    lines = text.splitlines()
    index = next(i for i, line in enumerate(lines) if line.startswith(old))
    lines[index] = new
    return "\n".join(lines) + "\n", index + 1


@pytest.mark.fuzz
@pytest.mark.filterwarnings("ignore:Casting complex values to real")
@settings(FUZZ, max_examples=60)
@given(preset=st.sampled_from(["A", "C", "E"]), values=controller_values(moderate_only=False))
def test_fuzz_experiment_config(preset, values):
    result, exc = _build_and_run(preset, *values)
    if exc is not None:
        assert isinstance(exc, (ValueError, TypeError, OverflowError)), exc
    if result is not None:
        assert result.trials == 1
        assert result.status[0] in ("completed", "diverged", "failed")
        assert_defined_metrics(result)


@pytest.mark.fuzz
@pytest.mark.filterwarnings("ignore:Casting complex values to real")
@settings(FUZZ, max_examples=40)
@given(preset=st.sampled_from(["A", "B", "C", "D", "E"]), values=controller_values(moderate_only=True))
def test_fuzz_experiment_config_moderate(preset, values):
    result, exc = _build_and_run(preset, *values)
    assert exc is None, exc
    assert result.status[0] in ("completed", "diverged")
    if result.status[0] == "diverged":
        assert "t =" in result.messages[0]
    # a blown-up trial can leave inf/NaN weights (see test_diverged_weights_stay_finite) and
    # has no hold metrics if it stopped before the hold
    assert_defined_metrics(result)
    log = result.trial(1)
    assert len(log) == result.steps[0]
    assert_finite_arrays(log.arrays)


@pytest.mark.hardening
@pytest.mark.parametrize(
    "call, field",
    [
        (lambda: cram.ExperimentConfig.paper("E").replace(controller={"beta": math.nan}), "beta"),
        (lambda: cram.ExperimentConfig.paper("E").replace(controller={"beta": "fast"}), "beta"),
        (lambda: cram.CatchingTask.paper(speed=math.inf), "speed"),
        (lambda: cram.ElasticArm.from_params({**PAPER_ARM_PARAMS, "gravity": math.nan}), "gravity"),
    ],
    ids=["beta-nan", "beta-str", "speed-inf", "gravity-nan"],
)
def test_config_errors_name_the_field(call, field):
    """BUG repro: a non-finite or mistyped value in a config dict is rejected with the JSON
    parser's position ("expected value at line 1 column 658"), not the field's name."""
    with pytest.raises(cram.ConfigError) as info:
        call()
    assert field in str(info.value), str(info.value)


@pytest.mark.hardening
@pytest.mark.parametrize("period", [1e-300, 1e-12])
def test_tiny_control_period_fails_cleanly(period):
    """BUG repro: `trial.period` = 1e-300 panics ("capacity overflow") and 1e-12 aborts the
    interpreter ("memory allocation of 60400000000000 bytes failed") when the trial is logged."""
    assert_clean_in_child(
        f"""
        config = cram.ExperimentConfig.paper("E", trials=1).replace(trial={{"period": {period!r}}})
        config.learner().run(trials=1, keep=[1])
        """
    )


@pytest.mark.hardening
def test_trial_work_has_a_budget():
    """Was: `trial.substeps = 10**9` accepted (days a trial)."""
    with pytest.raises(cram.ConfigError, match="substeps"):
        cram.ExperimentConfig.paper("E", trial={"substeps": 10**9}).learner()
    with pytest.raises(cram.ConfigError, match="substeps"):
        cram.ExperimentConfig.paper("E", trial={"period": 1e-5, "substeps": 60000}).learner()


@pytest.mark.hardening
def test_period_longer_than_the_task_is_an_error():
    """Was: `completed`, with every metric 0.0."""
    with pytest.raises(cram.ConfigError, match="trial.period"):
        short_config(trial={"period": 10.0}).learner()


@pytest.mark.hardening
def test_nul_in_a_name_is_an_error():
    """Was: a results.npz whose entries were all named the same."""
    with pytest.raises(cram.ConfigError, match="name"):
        short_config(name="a\x00b").learner()


@pytest.mark.hardening
@pytest.mark.parametrize(
    "old, new, field",
    [
        ("beta = ", 'beta = "one"', "controller.beta"),
        ("sigma = ", "sigma = [1]", "controller.networks[0].sigma"),
        ("speed = ", 'speed = "x"', "trajectory.speed"),
        ("gravity = ", "gravity = true", "arm.gravity"),
    ],
)
def test_toml_errors_in_sections_name_the_line_and_the_field(old, new, field):
    """Was: reported at the section header, without the field."""
    text, line = edited_toml(old, new)
    with pytest.raises(cram.ConfigError) as info:
        cram.load_configs(text)
    assert f"line {line}" in str(info.value) and f"`{field}`" in str(info.value), str(info.value)


@pytest.mark.hardening
def test_toml_wrong_length_names_the_line_and_the_field():
    """Was: "invalid length 2, expected a matrix array" at the section header."""
    text = short_config().to_toml()
    two = "link_masses = [\n    1.0,\n    1.0,\n]"
    assert two in text
    text = text.replace(two, "link_masses = [1.0, 1.0, 1.0]")
    line = text[: text.index("link_masses")].count("\n") + 1
    with pytest.raises(cram.ConfigError) as info:
        cram.load_configs(text)
    assert f"line {line}" in str(info.value) and "`arm.link_masses`" in str(info.value), str(info.value)


@pytest.mark.hardening
def test_nan_in_toml_names_the_field():
    """Was: "invalid type: null"."""
    text, line = edited_toml("beta = ", "beta = nan")
    with pytest.raises(cram.ConfigError) as info:
        cram.load_configs(text)
    message = str(info.value)
    assert "null" not in message and "`controller.beta`" in message and f"line {line}" in message, message


def test_field_units_come_from_the_field_docs():
    from cram.config_file import field_unit

    config = cram.ExperimentConfig.paper("E").to_dict()
    assert field_unit(config, "trial.period") == "s"
    assert field_unit(config, "controller.g3") == "N·m·s/rad"  # from the table of gain units
    assert field_unit(config, "arm.stiffness") == "N·m/rad"
    assert field_unit(config, "arm.tip_masses.1") == "kg"
    assert field_unit(config, "trajectory.speed") == "m/s"
    assert field_unit(config, "controller.networks.*.cell_rate") == "rad/s"
    assert field_unit(config, "controller.networks.*.layers") is None  # a count
    assert field_unit(config, "controller.no_such_field") is None


def test_a_config_error_carries_the_fields_keys_and_its_line(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('name = "x"\n[controller]\nkind = "neuroadaptive"\nbeta = "big"\n', encoding="utf-8")
    with pytest.raises(cram.ConfigError) as info:
        cram.load_configs(path)
    e = info.value
    assert e.loc == ("controller", "beta") and e.line == 4
    # The message is the core's, made once: file, line, field, reason (no second prefix).
    assert str(e).startswith(f"{path}: line 4, column 8: `controller.beta`: ")
    assert str(e).count(str(path)) == 1
    with pytest.raises(cram.ConfigError) as info:
        cram.ExperimentConfig.paper("E").replace(**{"controller.networks": [{"layers": "many"}] * 3})
    assert info.value.loc == ("controller", "networks", 0, "layers") and info.value.line is None
    with pytest.raises(cram.ConfigError) as info:
        cram.ExperimentConfig.paper("E", trial={"period": -1.0})
    assert info.value.loc[:2] == ("trial", "period")
    assert cram.ConfigError("plain").loc == () and cram.ConfigError("plain").line is None


def test_presets_are_named_by_their_kind_and_the_old_names_warn():
    for preset in ("model_based", "motor_pd", "rigid_neuroadaptive", "joint_pd"):
        config = cram.ExperimentConfig.paper(preset)
        assert config.name == preset == config["controller"]["kind"]
    for old, new in (("pd", "motor_pd"), ("rigid", "rigid_neuroadaptive"), ("rigid_pd", "joint_pd")):
        with pytest.warns(DeprecationWarning, match=f"`{old}` is now `{new}`"):
            assert cram.ExperimentConfig.paper(old) == cram.ExperimentConfig.paper(new)
    assert dict(cram._cram.CONTROLLER_LABELS)["motor_pd"] == "PD"


def test_the_scheme_is_stored_in_the_config():
    for scheme in cram.SCHEMES:
        assert cram.ExperimentConfig.paper(scheme)["controller"]["scheme"] == scheme
    assert "scheme" not in cram.ExperimentConfig.paper("motor_pd")["controller"]
    custom = cram.Neuroadaptive.paper("E", modifications={"robust_term": False})
    assert "scheme" not in custom.config
    assert cram.Neuroadaptive.paper("E", beta=0.5).config["scheme"] == "E"


def test_metric_display_names_come_from_the_core():
    from cram.results import METRIC_NAMES

    assert METRIC_NAMES == {name: display for name, _, _, display in cram._cram.METRIC_FIELDS}
    assert METRIC_NAMES["rms_tip_error"] == "RMS tip error"
