"""The CRAM network under any input: fuzzed predict and learn, sizes checked as the memory they imply,
overflowing rates, negative sizes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import cram
from conftest import (
    FUZZ,
    assert_clean_in_child,
    assert_finite_arrays,
    call_cleanly,
    matrices,
    outcome,
    scalars,
    vectors,
)

NET = cram.Cram(6, 4, 2, [3.0, 3.0, 0.2, 0.2, 1.0, 1.0])


@pytest.mark.hardening
def test_huge_reserve_cells_fails_cleanly():
    """BUG repro: a valid-looking `reserve_cells` (≤ max_cells) aborts the interpreter
    ("memory allocation of 206158430112 bytes failed") instead of raising MemoryError or a
    ConfigError."""
    assert_clean_in_child(
        "cram.Cram(6, 4, 2, [3, 3, 0.2, 0.2, 1, 1], max_cells=4294967294, reserve_cells=4294967294)"
    )


@pytest.mark.fuzz
@pytest.mark.filterwarnings("ignore:Casting complex values to real")
@FUZZ
@given(index=st.one_of(vectors(6), matrices(6)), state=st.one_of(vectors(4), matrices(4), st.none()))
def test_fuzz_cram_predict(index, state):
    before = NET.stored_cells
    out, _ = call_cleanly(NET.predict, index, state)
    if out is not None:
        assert_finite_arrays(out)
    out, _ = call_cleanly(NET.basis, index, state)
    if out is not None:
        assert_finite_arrays(out)
    assert NET.stored_cells == before


@pytest.mark.fuzz
@pytest.mark.filterwarnings("ignore:Casting complex values to real")
@FUZZ
@given(
    index=st.one_of(vectors(6), matrices(6)),
    state=st.one_of(vectors(4), matrices(4), st.none()),
    target=st.one_of(vectors(2), matrices(2)),
    rate=scalars,
)
def test_fuzz_cram_learn(index, state, target, rate):
    net = cram.Cram(6, 4, 2, [3.0, 3.0, 0.2, 0.2, 1.0, 1.0], reserve_cells=64)
    call_cleanly(net.learn, index, state, target, rate)
    out, _ = call_cleanly(net.predict, np.zeros(6), np.zeros(4))
    assert out is not None
    assert_finite_arrays(out)


@pytest.mark.fuzz
@pytest.mark.filterwarnings("ignore:Casting complex values to real")
@FUZZ
@given(
    index=hnp.arrays(np.float64, st.tuples(st.integers(1, 8), st.just(6)), elements=st.floats(-1e6, 1e6)),
    state=st.floats(-1e6, 1e6),
    target=st.floats(-1e6, 1e6),
    rate=st.floats(0.0, 1.0),
    offsets=st.sampled_from(["uniform", "asymmetric"]),
    basis=st.sampled_from(["cram", "cmac"]),
)
def test_fuzz_cram_moderate_inputs_give_finite_output(index, state, target, rate, offsets, basis):
    net = cram.Cram(6, 4, 2, [3.0, 3.0, 0.2, 0.2, 1.0, 1.0], offsets=offsets, basis=basis, reserve_cells=64)
    n = len(index)
    states = np.full((n, 4), state)
    out = net.learn(index, states, np.full((n, 2), target), rate)
    assert out.shape == (n, 2) and np.all(np.isfinite(out))
    pred = net.predict(index, states)
    assert pred.shape == (n, 2) and np.all(np.isfinite(pred))
    assert np.all(np.isfinite(net.predict(index, -states)))
    assert math.isfinite(net.weight_norm)
    cells, b = net.basis(index[0], states[0])
    assert np.all(cells >= 0) and math.isclose(b.sum(), 1.0, rel_tol=1e-9)


@pytest.mark.hardening
def test_cram_weight_norm_finite_for_huge_weights():
    """BUG repro: weight_norm sums squares naively and overflows to inf for weights ~1e300."""
    net = cram.Cram(6, 4, 2, [3.0, 3.0, 0.2, 0.2, 1.0, 1.0])
    net.learn(np.zeros(6), np.zeros(4), [1e300, -1e300], 1.0)
    assert np.all(np.isfinite(net.predict(np.zeros(6), np.zeros(4))))
    assert math.isfinite(net.weight_norm), net.weight_norm


@pytest.mark.hardening
def test_huge_outputs_give_a_clean_error_not_an_abort():
    """Was: `memory allocation of … bytes failed`, SIGABRT."""
    result = outcome("cram.Cram(2, 2, 10**6, [1, 1])")
    assert result.startswith("RAISED ValueError ConfigError"), result
    assert "max_cells" in result and "outputs" in result and "budget" in result, result


@pytest.mark.hardening
def test_sizes_are_checked_together():
    # Each size alone is plausible; together they are not.
    with pytest.raises(cram.ConfigError, match="budget"):
        cram.Cram(6, 400, 400, [1.0] * 6, max_cells=1 << 22)
    cram.Cram(6, 4, 2, [1.0] * 6, max_cells=1 << 22)  # the same cells, small: fine


@pytest.mark.hardening
def test_learn_with_an_overflowing_rate_is_an_error():
    """Was: the update skipped without a word."""
    net = cram.Cram(6, 4, 2, [3.0, 3.0, 0.2, 0.2, 1.0, 1.0])
    with pytest.raises(ValueError, match="rate"):
        net.learn(np.zeros(6), np.zeros(4), [1e300, 1.0], 1e300)
    net.learn(np.zeros(6), np.zeros(4), [1.0, 1.0], 0.5)
    assert net.weight_norm > 0


@pytest.mark.hardening
@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: cram.Cram(6, 4, 2, [1.0] * 6, layers=-1), "layers"),
        (lambda: cram.Cram(6, 4, -2, [1.0] * 6), "outputs"),
        (lambda: cram.Cram(6, 4, 2, [1.0] * 6, max_cells=-5), "max_cells"),
        (lambda: cram.ElasticArm.paper().step(np.zeros(8), np.zeros(2), 1e-3, substeps=-1), "substeps"),
        (
            lambda: cram.RigidArm.paper().simulate(np.zeros(4), np.zeros((2, 2)), 1e-3, substeps=-3),
            "substeps",
        ),
    ],
)
def test_negative_sizes_name_the_argument(call, name):
    """Was: a bare OverflowError ("can't convert negative int to unsigned")."""
    with pytest.raises(ValueError, match=f"`{name}`"):
        call()
