"""The arms' entry points under any input: fuzzed states, torques and steps, huge values, work budgets,
complex arrays, parameters that rebuild the arm."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import cram
from conftest import (
    FUZZ,
    assert_clean_in_child,
    call_cleanly,
    junk,
    matrices,
    outcome,
    run_isolated,
    scalars,
    vectors,
)

ARM = cram.ElasticArm.paper()


RIGID = cram.RigidArm.paper()


def _angle_sum_finite(theta) -> bool:
    try:
        with np.errstate(all="ignore"):
            return bool(np.all(np.isfinite(np.sum(np.asarray(theta, dtype=float)))))
    except (TypeError, ValueError):
        return True


@pytest.mark.fuzz
@pytest.mark.filterwarnings("ignore:Casting complex values to real")
@FUZZ
@given(arm=st.sampled_from([ARM, RIGID]), state=vectors(8), torque=vectors(2), h=scalars)
@example(arm=ARM, state=[0.0] * 8, torque=[0.0, 0.0], h=1e-3)
def test_fuzz_arm_step_and_derivative(arm, state, torque, h):
    if arm is RIGID and isinstance(state, list) and len(state) == 8:
        state = state[:4]
    out, _ = call_cleanly(arm.derivative, state, torque)
    if out is not None:
        assert out.shape == ((8,) if arm is ARM else (4,))
    call_cleanly(arm.step, state, torque, h)
    call_cleanly(arm.energy, state)
    call_cleanly(arm.tip, torque)
    call_cleanly(arm.jacobian, torque)
    call_cleanly(arm.mass_matrix, torque)
    if arm is ARM and _angle_sum_finite(torque):
        # (θ1 + θ2 overflowing to ±inf makes `modes` hang: see test_modes_returns_for_huge_angles)
        call_cleanly(arm.modes, torque)


@pytest.mark.fuzz
@pytest.mark.filterwarnings("ignore:Casting complex values to real")
@FUZZ
@given(state=vectors(8), torques=matrices(2), h=scalars, substeps=st.one_of(st.integers(-3, 5), junk))
def test_fuzz_arm_simulate(state, torques, h, substeps):
    out, _ = call_cleanly(ARM.simulate, state, torques, h, substeps)
    if out is not None:
        assert out.shape == (len(np.asarray(torques)) + 1, 8)


@pytest.mark.fuzz
@pytest.mark.filterwarnings("ignore:Casting complex values to real")
@FUZZ
@given(
    state=hnp.arrays(np.float64, 8, elements=st.floats(-10.0, 10.0)),
    torques=hnp.arrays(np.float64, st.tuples(st.integers(0, 20), st.just(2)), elements=st.floats(-1e3, 1e3)),
    h=st.floats(1e-6, 0.01),
    substeps=st.integers(1, 4),
)
def test_fuzz_arm_moderate_inputs_give_finite_states(state, torques, h, substeps):
    # (a step far too long for the dynamics, e.g. h = 0.06 s at 24 rad/s, legitimately blows
    # RK4 up; this domain stays within 0.1 rad of motion per step)
    states, exc = call_cleanly(ARM.simulate, state, torques, h, substeps)
    assert exc is None, exc
    assert states.shape == (len(torques) + 1, 8)
    assert np.all(np.isfinite(states))
    d = ARM.derivative(state, torques[0] if len(torques) else [0.0, 0.0])
    assert np.all(np.isfinite(d))
    assert math.isfinite(ARM.energy(state))
    r = RIGID.step(state[:4], [1.0, -1.0], h, substeps)
    assert np.all(np.isfinite(r))


@pytest.mark.hardening
def test_arm_huge_finite_state_gives_finite_output_or_an_error():
    """BUG repro: finite but huge inputs come back as NaN/inf instead of an error."""
    failures = []
    for name, call in [
        ("step(state=1e300)", lambda: ARM.step([1e300] * 8, [0.0, 0.0], 1e-3)),
        ("derivative(state=1e300)", lambda: ARM.derivative([1e300] * 8, [0.0, 0.0])),
        ("step(torque=1e308)", lambda: ARM.step([0.0] * 8, [1e308, 1e308], 1e-3)),
        ("step(h=1e300)", lambda: ARM.step([0.0] * 8, [1.0, 1.0], 1e300)),
        ("energy(state=1e200)", lambda: ARM.energy([0, 0, 1e200, 1e200, 0, 0, 0, 0])),
        ("rigid step(state=1e300)", lambda: RIGID.step([1e300] * 4, [0.0, 0.0], 1e-3)),
        # θ1 + θ2 overflows although M(θ) and the tip depend on θ2 and on angles mod 2π only
        ("mass_matrix(theta=[1e308, 1e308])", lambda: ARM.mass_matrix([1e308, 1e308])),
        ("tip(theta=[1e308, 1e308])", lambda: ARM.tip([1e308, 1e308])),
        ("jacobian(theta=[1e308, 1e308])", lambda: ARM.jacobian([1e308, 1e308])),
    ]:
        out, exc = call_cleanly(call)
        if exc is None and not np.all(np.isfinite(out)):
            failures.append(f"{name} returned {np.asarray(out).ravel()[:3]}")
    assert not failures, "; ".join(failures)


@pytest.mark.hardening
def test_isolated_runner_reports_outcomes():
    assert run_isolated("cram.Cram(6, 4, 2, [1.0] * 6)")[0] == "OK"
    assert run_isolated("cram.Cram(6, 4, 2, [1.0] * 5)")[0].startswith(
        "RAISED builtins.ValueError: ConfigError"
    )
    assert run_isolated("import os; os.abort()")[0].startswith("CRASH")


@pytest.mark.hardening
def test_modes_returns_for_huge_angles():
    """BUG repro: `modes([1e308, 1e308])` never returns (the eigen-solver loops on the NaN mass
    matrix, holding the GIL, so Ctrl-C does not stop it either)."""
    assert_clean_in_child("cram.ElasticArm.paper().modes([1e308, 1e308])")


@pytest.mark.hardening
def test_arm_step_substeps_have_a_budget():
    """Was: `arm.step(..., substeps=10**9)` held the GIL for a minute."""
    result = outcome(
        "cram.ElasticArm.paper().step(np.zeros(8), np.zeros(2), 1e-3, substeps=10**9)", timeout=20
    )
    assert result.startswith("RAISED ValueError") and "substeps" in result, result


@pytest.mark.hardening
def test_simulate_work_has_a_budget():
    code = "cram.ElasticArm.paper().simulate(np.zeros(8), np.zeros((100_000, 2)), 1e-3, substeps=60_000)"
    result = outcome(code, timeout=20)
    assert result.startswith("RAISED ValueError") and "substeps" in result, result


@pytest.mark.hardening
@pytest.mark.parametrize("cls, other", [(cram.ElasticArm, "rigid"), (cram.RigidArm, "elastic")])
def test_from_params_checks_the_kind(cls, other):
    """Was: any `kind` accepted."""
    params = cls.paper().params()
    assert cls.from_params(params).params() == params
    params["kind"] = other
    with pytest.raises(cram.ConfigError, match="kind"):
        cls.from_params(params)


@pytest.mark.hardening
def test_complex_arrays_are_refused():
    """Was: the imaginary part dropped with only a warning."""
    arm = cram.ElasticArm.paper()
    with pytest.raises(ValueError, match="torque.*real"):
        arm.step(np.zeros(8), np.array([1 + 1j, 0]), 1e-3)
    with pytest.raises(ValueError, match="torques.*real"):
        arm.simulate(np.zeros(8), np.zeros((3, 2), dtype=complex), 1e-3)
    with pytest.raises(ValueError, match="state.*real"):
        arm.step([0j] * 8, [0.0, 0.0], 1e-3)


def test_an_arm_rebuilds_from_its_params():
    elastic = cram.ElasticArm(stiffness=[9.0, 4.0])
    assert cram.ElasticArm(**elastic.params()).params() == elastic.params()
    rigid = cram.RigidArm(lengths=[1.0, 0.8])
    assert cram.RigidArm(**rigid.params()).params() == rigid.params()
    with pytest.raises(cram.ConfigError, match='`kind` must be "elastic"'):
        cram.ElasticArm(**rigid.params())
