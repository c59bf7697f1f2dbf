"""The arms through the bindings: Table I figures, energy conservation, RK4 order,
kinematics, step/simulate agreement, input validation and parameter round trips."""

from __future__ import annotations

import math

import numpy as np
import pytest

import cram
from conftest import is_panic

X0 = np.array([0.3, 1.2, 0.5, -0.4, 0.4, 1.0, 0.1, 0.2])  # θ, θ̇, φ, φ̇: springs loaded, moving
THETA_START = np.array([-0.9273, 1.8546])  # the catching task's start (tip at (1.2, 0))


def rigid_state() -> np.ndarray:
    return np.array([0.3, 1.2, 0.5, -0.4])


# -- Table I figures -------------------------------------------------------------------------
def test_modes_at_zero_match_the_paper(paper_arm):
    freq, zeta = paper_arm.modes([0.0, 0.0])
    assert freq.shape == (2,) and zeta.shape == (2,)
    np.testing.assert_allclose(np.sort(freq), [0.8106, 1.0082], rtol=5e-3)
    np.testing.assert_allclose(zeta, [0.0015, 0.0015], rtol=2e-2)


def test_mass_matrix_at_zero(paper_arm):
    np.testing.assert_allclose(
        paper_arm.mass_matrix([0.0, 0.0]), [[8.6667, 2.8333], [2.8333, 1.3333]], atol=1e-4
    )


@pytest.mark.parametrize("arm", [cram.ElasticArm.paper(), cram.RigidArm.paper()], ids=["elastic", "rigid"])
def test_mass_matrix_symmetric_positive_definite(arm):
    rng = np.random.default_rng(1)
    for theta in rng.uniform(-math.pi, math.pi, size=(200, 2)):
        m = arm.mass_matrix(theta)
        assert m.shape == (2, 2)
        np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-14)
        assert np.linalg.eigvalsh(m).min() > 0.0, theta


def test_tip_at_catching_start(paper_arm):
    np.testing.assert_allclose(paper_arm.tip(THETA_START), [1.2, 0.0], atol=1e-4)


def test_tip_formula(paper_arm):
    th = np.array([0.4, -1.1])
    l1, l2 = paper_arm.params()["lengths"]
    want = [l1 * math.cos(th[0]) + l2 * math.cos(th.sum()), l1 * math.sin(th[0]) + l2 * math.sin(th.sum())]
    np.testing.assert_allclose(paper_arm.tip(th), want, rtol=1e-14, atol=1e-15)


@pytest.mark.parametrize("arm", [cram.ElasticArm.paper(), cram.RigidArm.paper()], ids=["elastic", "rigid"])
def test_jacobian_equals_finite_differences_of_tip(arm):
    rng = np.random.default_rng(2)
    eps = 1e-6
    for theta in rng.uniform(-math.pi, math.pi, size=(20, 2)):
        jac = arm.jacobian(theta)
        assert jac.shape == (2, 2)
        fd = np.empty((2, 2))
        for j in range(2):
            d = np.zeros(2)
            d[j] = eps
            fd[:, j] = (arm.tip(theta + d) - arm.tip(theta - d)) / (2 * eps)
        np.testing.assert_allclose(jac, fd, atol=1e-8)


# -- integration ------------------------------------------------------------------------------
def test_energy_conserved_without_damping_or_torque():
    arm = cram.ElasticArm(damping=[0.0, 0.0])
    h, steps = 1e-3, 100_000  # 100 s
    states = arm.simulate(X0, np.zeros((steps, 2)), h)
    assert states.shape == (steps + 1, 8)
    np.testing.assert_array_equal(states[0], X0)
    e = np.array([arm.energy(x) for x in states[::500]])
    assert e[0] > 0.1  # a non-trivial state: springs loaded and links moving
    drift = np.abs(e - e[0]).max() / e[0]
    assert drift < 1e-9, drift  # measured 2e-11
    # and it does move: the state after 100 s is far from the start
    assert np.abs(states[-1] - X0).max() > 0.1


def test_energy_conserved_with_gravity():
    arm = cram.ElasticArm(damping=[0.0, 0.0], gravity=9.81)
    states = arm.simulate(X0, np.zeros((20_000, 2)), 1e-3)
    e = np.array([arm.energy(x) for x in states[::200]])
    assert np.abs(e - e[0]).max() / abs(e[0]) < 1e-8  # measured 9e-10


def test_damping_dissipates_energy(paper_arm):
    states = paper_arm.simulate(X0, np.zeros((20_000, 2)), 1e-3)
    e = np.array([paper_arm.energy(x) for x in states[::1000]])
    assert np.all(np.diff(e) < 0)


def _ratios(errors):
    return [errors[i] / errors[i + 1] for i in range(len(errors) - 1)]


def test_rk4_fourth_order_when_h_halves(paper_arm):
    u = np.array([0.5, -0.3])
    duration = 2.0

    def final(h):
        return paper_arm.simulate(X0, np.tile(u, (int(round(duration / h)), 1)), h)[-1]

    ref = final(0.0005)
    errors = [np.linalg.norm(final(h) - ref) for h in (0.1, 0.05, 0.025)]
    for r in _ratios(errors):
        assert 13.0 < r < 19.0, (errors, _ratios(errors))  # measured 15.0, 15.9


def test_rk4_fourth_order_with_substeps_and_zero_order_hold(paper_arm):
    rng = np.random.default_rng(0)
    torques = rng.uniform(-2, 2, size=(40, 2))  # held over each 50 ms control period
    ref = paper_arm.simulate(X0, torques, 0.05, substeps=256)[-1]
    errors = [np.linalg.norm(paper_arm.simulate(X0, torques, 0.05, substeps=s)[-1] - ref) for s in (2, 4, 8)]
    for r in _ratios(errors):
        assert 13.0 < r < 19.0, (errors, _ratios(errors))  # measured 17.1, 16.6


@pytest.mark.parametrize(
    "arm, x0",
    [(cram.ElasticArm.paper(), X0), (cram.RigidArm.paper(), rigid_state())],
    ids=["elastic", "rigid"],
)
@pytest.mark.parametrize("substeps", [1, 3])
def test_simulate_equals_repeated_step_bitwise(arm, x0, substeps):
    rng = np.random.default_rng(3)
    torques = rng.normal(size=(300, 2))
    states = arm.simulate(x0, torques, 1e-3, substeps=substeps)
    assert states.shape == (301, len(x0))
    x = np.array(x0, dtype=float)
    stepped = [x]
    for u in torques:
        x = arm.step(x, u, 1e-3, substeps=substeps)
        stepped.append(x)
    assert np.array_equal(states, np.array(stepped))


def test_derivative_shapes(paper_arm):
    assert paper_arm.derivative(X0, [0.1, 0.2]).shape == (8,)
    assert cram.RigidArm.paper().derivative(rigid_state(), [0.1, 0.2]).shape == (4,)


def test_derivative_kinematics(paper_arm):
    # d/dt θ = θ̇ and d/dt φ = φ̇ exactly; the motor is driven by the torque
    d = paper_arm.derivative(X0, [0.0, 0.0])
    np.testing.assert_array_equal(d[0:2], X0[2:4])
    np.testing.assert_array_equal(d[4:6], X0[6:8])
    du = paper_arm.derivative(X0, [1.0, 0.0]) - d
    j1 = paper_arm.params()["motor_inertias"][0]
    np.testing.assert_allclose(du[6], 1.0 / j1, rtol=1e-12)
    assert du[7] == 0.0 and np.all(du[:6] == 0.0)


def test_rigid_derivative_matches_dynamics():
    arm = cram.RigidArm.paper()
    x = np.array([0.3, 1.2, 0.0, 0.0])  # at rest: (M(θ) + J) θ̈ = u
    u = np.array([1.0, -0.5])
    d = arm.derivative(x, u)
    np.testing.assert_array_equal(d[:2], [0.0, 0.0])
    # the rigid arm's mass matrix is the link inertia plus the reflected motor inertia J
    m_plus_j = arm.mass_matrix(x[:2])
    link = cram.ElasticArm.paper().mass_matrix(x[:2])
    np.testing.assert_allclose(m_plus_j, link + np.diag([0.4, 0.2]), rtol=1e-14)
    np.testing.assert_allclose(m_plus_j @ d[2:], u, rtol=1e-12, atol=1e-14)


# -- bad input ---------------------------------------------------------------------------------
def _raises_value_error_naming(fn, name):
    try:
        fn()
    except BaseException as exc:
        assert not is_panic(exc), f"Rust panic: {exc!r}"
        assert isinstance(exc, ValueError), f"{type(exc).__name__}: {exc}"
        assert name in str(exc), f"message does not name `{name}`: {exc}"
        return exc
    pytest.fail(f"no error raised, `{name}` should have been rejected")


_A = cram.ElasticArm.paper()
_R = cram.RigidArm.paper()
_BAD_INPUT = {
    "state-length-7": (lambda: _A.step(np.zeros(7), [0, 0], 1e-3), "state"),
    "state-2d": (lambda: _A.step(np.zeros((2, 8)), [0, 0], 1e-3), "state"),
    "torque-length-3": (lambda: _A.step(X0, [0, 0, 0], 1e-3), "torque"),
    "torques-T-by-3": (lambda: _A.simulate(X0, np.zeros((5, 3)), 1e-3), "torques"),
    "torques-1d": (lambda: _A.simulate(X0, np.zeros(4), 1e-3), "torques"),
    "state0-length-7": (lambda: _A.simulate(np.zeros(7), np.zeros((5, 2)), 1e-3), "state0"),
    "rigid-state-length-8": (lambda: _R.step(X0, [0, 0], 1e-3), "state"),
    "state-nan": (lambda: _A.step(np.r_[np.nan, X0[1:]], [0, 0], 1e-3), "state"),
    "state-inf": (lambda: _A.derivative(np.r_[X0[:7], np.inf], [0, 0]), "state"),
    "torque-nan": (lambda: _A.step(X0, [0, np.nan], 1e-3), "torque"),
    "torque-inf": (lambda: _A.derivative(X0, [-np.inf, 0]), "torque"),
    "torques-nan": (lambda: _A.simulate(X0, np.full((3, 2), np.nan), 1e-3), "torques"),
    "state0-inf": (lambda: _A.simulate(np.r_[np.inf, X0[1:]], np.zeros((3, 2)), 1e-3), "state0"),
    "h-zero": (lambda: _A.step(X0, [0, 0], 0.0), "h"),
    "h-negative": (lambda: _A.simulate(X0, np.zeros((3, 2)), -1e-3), "h"),
    "h-nan": (lambda: _A.step(X0, [0, 0], math.nan), "h"),
    "h-inf": (lambda: _A.step(X0, [0, 0], math.inf), "h"),
    "rigid-h-zero": (lambda: _R.step(rigid_state(), [0, 0], 0.0), "h"),
    "substeps-zero": (lambda: _A.step(X0, [0, 0], 1e-3, substeps=0), "substeps"),
    "theta-nan": (lambda: _A.mass_matrix([np.nan, 0.0]), "theta"),
    "theta-length-3": (lambda: _A.tip([0.0, 0.0, 0.0]), "theta"),
    "jacobian-inf": (lambda: _R.jacobian([np.inf, 0.0]), "theta"),
    "modes-inf": (lambda: _A.modes([0.0, np.inf]), "theta"),
    "energy-length-4": (lambda: _A.energy(np.zeros(4)), "state"),
    "energy-nan": (lambda: _R.energy([0, 0, np.nan, 0]), "state"),
    "state-string": (lambda: _A.step("abcdefgh", [0, 0], 1e-3), "state"),
}


@pytest.mark.parametrize("case", list(_BAD_INPUT), ids=list(_BAD_INPUT))
def test_bad_input_raises_value_error_naming_the_argument(case):
    fn, name = _BAD_INPUT[case]
    _raises_value_error_naming(fn, name)


_BAD_PARAMS = [
    (cram.ElasticArm, "link_masses", [0.0, 1.0]),
    (cram.ElasticArm, "link_masses", [1.0, -1.0]),
    (cram.ElasticArm, "lengths", [1.0, 0.0]),
    (cram.ElasticArm, "lengths", [-1.0, 1.0]),
    (cram.ElasticArm, "motor_inertias", [0.0, 0.2]),
    (cram.ElasticArm, "stiffness", [10.0, 0.0]),
    (cram.ElasticArm, "stiffness", [-10.0, 5.0]),
    (cram.ElasticArm, "damping", [-1e-3, 0.0]),
    (cram.ElasticArm, "tip_masses", [-1.0, 0.0]),
    (cram.ElasticArm, "link_masses", [math.nan, 1.0]),
    (cram.ElasticArm, "stiffness", [math.inf, 1.0]),
    (cram.ElasticArm, "gravity", math.nan),
    (cram.ElasticArm, "link_masses", [[1.0, 1.0]]),
    (cram.RigidArm, "link_masses", [0.0, 1.0]),
    (cram.RigidArm, "lengths", [1.0, -2.0]),
    (cram.RigidArm, "motor_inertias", [-0.4, 0.2]),
    (cram.RigidArm, "gravity", math.inf),
]


@pytest.mark.parametrize(
    "cls, field, value", _BAD_PARAMS, ids=[f"{c.__name__}-{f}-{v}" for c, f, v in _BAD_PARAMS]
)
def test_bad_parameter_raises_naming_it(cls, field, value):
    exc = _raises_value_error_naming(lambda: cls(**{field: value}), field)
    # out-of-range values are ConfigErrors, which are ValueErrors and CramErrors
    if isinstance(exc, cram.ConfigError):
        assert isinstance(exc, ValueError) and isinstance(exc, cram.CramError)


def test_config_error_is_a_value_error():
    assert issubclass(cram.ConfigError, ValueError)
    with pytest.raises(cram.ConfigError, match="stiffness"):
        cram.ElasticArm(stiffness=[0.0, 5.0])


@pytest.mark.parametrize(
    "call",
    [
        lambda: _A.step(X0, [0, 0], "abc"),
        lambda: _A.step(X0, ["a", "b"], 1e-3),
        lambda: _A.simulate(X0, "torques", 1e-3),
        lambda: _A.simulate(X0, [["a", "b"]], 1e-3),
        lambda: _A.tip("ab"),
        lambda: _A.mass_matrix(None),
        lambda: _A.step(X0, [0, 0], 1e-3, substeps="2"),
        lambda: cram.ElasticArm(link_masses="ab"),
        lambda: cram.ElasticArm(gravity="g"),
        lambda: cram.RigidArm(lengths=["x", "y"]),
        lambda: cram.ElasticArm.from_params({"kind": "elastic", "stiffness": "stiff"}),
    ],
)
def test_non_numeric_input_raises_value_or_type_error(call):
    try:
        call()
    except BaseException as exc:
        assert not is_panic(exc), f"Rust panic: {exc!r}"
        assert isinstance(exc, (ValueError, TypeError)), f"{type(exc).__name__}: {exc}"
    else:
        pytest.fail("non-numeric input was accepted")


def test_negative_substeps_do_not_panic():
    try:
        _A.step(X0, [0, 0], 1e-3, substeps=-1)
    except BaseException as exc:
        assert not is_panic(exc)
        assert isinstance(exc, (ValueError, OverflowError)), exc
    else:
        pytest.fail("substeps=-1 was accepted")


def test_empty_torque_sequence_returns_the_start_state(paper_arm):
    states = paper_arm.simulate(X0, np.zeros((0, 2)), 1e-3)
    assert states.shape == (1, 8)
    np.testing.assert_array_equal(states[0], X0)


# -- parameters ---------------------------------------------------------------------------------
ELASTIC_KWARGS = {
    "link_masses": [1.5, 0.7],
    "tip_masses": [0.5, 0.0],
    "lengths": [0.8, 1.3],
    "motor_inertias": [0.3, 0.25],
    "stiffness": [20.0, 7.5],
    "damping": [0.01, 0.0],
    "gravity": 9.81,
}


def test_elastic_arm_kwargs_round_trip_through_params():
    arm = cram.ElasticArm(**ELASTIC_KWARGS)
    params = arm.params()
    for key, value in ELASTIC_KWARGS.items():
        assert params[key] == value, key
    again = cram.ElasticArm.from_params(params)
    assert again.params() == params
    theta = np.array([0.2, -0.7])
    assert np.array_equal(again.mass_matrix(theta), arm.mass_matrix(theta))
    assert np.array_equal(again.derivative(X0, [0.3, 0.1]), arm.derivative(X0, [0.3, 0.1]))
    assert np.array_equal(again.modes(theta)[0], arm.modes(theta)[0])
    assert again.energy(X0) == arm.energy(X0)


def test_parameters_change_the_dynamics():
    base = cram.ElasticArm.paper()
    stiffer = cram.ElasticArm(stiffness=[40.0, 20.0])
    f0, _ = base.modes([0.0, 0.0])
    f1, _ = stiffer.modes([0.0, 0.0])
    # the only potential energy is the springs': 4 × K doubles every elastic frequency
    # (up to the tiny shift of the fixed damping)
    np.testing.assert_allclose(f1, 2 * f0, rtol=1e-5)


def test_paper_arm_params_are_table_one(paper_arm):
    p = paper_arm.params()
    assert p["link_masses"] == [1.0, 1.0]
    assert p["tip_masses"] == [2.0, 1.0]
    assert p["lengths"] == [1.0, 1.0]
    assert p["motor_inertias"] == [0.4, 0.2]
    assert p["stiffness"] == [10.0, 5.0]
    np.testing.assert_allclose(p["damping"], [0.00627658, 0.002175])
    assert p["gravity"] == 0.0
    assert cram.ElasticArm().params() == p  # the defaults are Table I


def test_rigid_arm_round_trip():
    arm = cram.RigidArm(link_masses=[2.0, 1.0], lengths=[0.5, 0.5], gravity=1.0)
    again = cram.RigidArm.from_params(arm.params())
    assert again.params() == arm.params()
    x = rigid_state()
    assert np.array_equal(again.derivative(x, [1.0, 2.0]), arm.derivative(x, [1.0, 2.0]))


def test_from_params_rejects_the_wrong_kind():
    with pytest.raises(ValueError):
        cram.RigidArm.from_params(cram.ElasticArm.paper().params())
