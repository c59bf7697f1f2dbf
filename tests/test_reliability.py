"""Reliability: bitwise checkpoint/resume, atomic and checked checkpoint files,
property-based input fuzzing of every native entry point, interrupts (Event and Ctrl-C),
threads, a long run, and how a diverging trial ends."""

from __future__ import annotations

import math
import os
import re
import signal
import struct
import subprocess
import sys
import textwrap
import threading

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import cram
from conftest import assert_defined_metrics, assert_finite_arrays, call_cleanly
from cram.results import LOG_FIELDS, METRICS

T_STEPS = 7550

# the fuzzers pass complex arrays on purpose; NumPy's cast warning is expected noise here
pytestmark = pytest.mark.filterwarnings("ignore:Casting complex values to real")


def paper_learner(scheme: str = "E", **overrides) -> cram.Learner:
    return cram.Learner(
        cram.ElasticArm.paper(), cram.CatchingTask.paper(), cram.ElasticController.paper(scheme, **overrides)
    )


def rigid_learner() -> cram.Learner:
    return cram.Learner(cram.RigidArm.paper(), cram.CatchingTask.paper(), cram.RigidController())


def assert_same_results(a: cram.Results, b: cram.Results, trials=None) -> None:
    sl = slice(None) if trials is None else slice(trials[0] - 1, trials[1])
    for m in METRICS:
        assert np.array_equal(getattr(a, m)[sl], getattr(b, m)[sl]), m
    assert a.status[sl] == b.status[sl]


def fnv1a64(data: bytes) -> int:
    h = 0xCBF29CE484222325
    for byte in data:
        h = ((h ^ byte) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


# == checkpoints ================================================================================
@pytest.mark.parametrize(
    "make, k",
    [
        (lambda: paper_learner("E"), 2),
        (lambda: paper_learner("C"), 1),
        (lambda: paper_learner("E", networks=[{"offsets": "asymmetric", "cell_theta": 0.4}] * 3), 1),
        (rigid_learner, 2),
    ],
    ids=["scheme-E", "scheme-C", "scheme-E-asymmetric", "rigid"],
)
def test_resume_is_bitwise_identical(tmp_path, make, k):
    reference = make().run(trials=k + 3, keep=[k + 3])

    first = make()
    first.run(trials=k, keep=[])
    ckpt = tmp_path / "learner.ckpt"
    first.save(ckpt)

    resumed = cram.Learner.load(ckpt)
    assert resumed.trials_run == k
    assert resumed.config() == first.config()
    assert resumed.history() == first.history()
    assert resumed.stored_cells == first.stored_cells
    assert resumed.weight_norm == first.weight_norm

    result = resumed.run(trials=3, keep=[k + 3])
    assert result.trials == k + 3
    assert_same_results(result, reference)  # trials 1..k from the checkpoint, k+1..k+3 run again
    for f in LOG_FIELDS:
        assert np.array_equal(result.trial(k + 3).arrays[f], reference.trial(k + 3).arrays[f]), f
    # the learner that saved is not disturbed by saving
    assert_same_results(first.run(trials=3), reference)


def test_checkpoint_bytes_are_deterministic(tmp_path):
    learner = paper_learner("E")
    learner.run(trials=1)
    learner.save(tmp_path / "a.ckpt")
    learner.save(tmp_path / "b.ckpt")
    cram.Learner.load(tmp_path / "a.ckpt").save(tmp_path / "c.ckpt")
    a = (tmp_path / "a.ckpt").read_bytes()
    assert a == (tmp_path / "b.ckpt").read_bytes() == (tmp_path / "c.ckpt").read_bytes()
    assert a[:8] == b"CRAMLRN\0"


def test_save_is_atomic(tmp_path):
    learner = paper_learner("E")
    learner.run(trials=1)
    ckpt = tmp_path / "learner.ckpt"
    learner.save(ckpt)
    old = ckpt.read_bytes()
    assert os.listdir(tmp_path) == ["learner.ckpt"]  # no temporary file left

    learner.run(trials=1)
    with pytest.raises(OSError):
        learner.save(tmp_path / "no-such-dir" / "learner.ckpt")
    assert ckpt.read_bytes() == old
    assert os.listdir(tmp_path) == ["learner.ckpt"]

    # a target that cannot be replaced (a non-empty directory): the rename fails, the temp goes
    blocked = tmp_path / "blocked"
    blocked.mkdir()
    (blocked / "x").write_text("x")
    with pytest.raises(OSError):
        learner.save(blocked)
    assert sorted(os.listdir(tmp_path)) == ["blocked", "learner.ckpt"]
    assert os.listdir(blocked) == ["x"]
    assert cram.Learner.load(ckpt).trials_run == 1

    # overwriting replaces the whole file
    learner.save(ckpt)
    assert cram.Learner.load(ckpt).trials_run == 2
    assert sorted(os.listdir(tmp_path)) == ["blocked", "learner.ckpt"]


@pytest.fixture(scope="module")
def checkpoint_bytes(tmp_path_factory) -> bytes:
    learner = paper_learner("E")
    learner.run(trials=1)
    path = tmp_path_factory.mktemp("ckpt") / "learner.ckpt"
    learner.save(path)
    return path.read_bytes()


def _load(tmp_path, data: bytes) -> cram.Learner:
    path = tmp_path / "damaged.ckpt"
    path.write_bytes(data)
    return cram.Learner.load(path)


@pytest.mark.parametrize("keep", [12, 19, 20, 100, 0.5, -8, -1])
def test_truncated_checkpoint_raises(tmp_path, checkpoint_bytes, keep):
    data = checkpoint_bytes
    n = int(len(data) * keep) if isinstance(keep, float) else (len(data) + keep if keep < 0 else keep)
    with pytest.raises(cram.CheckpointError, match="truncated") as info:
        _load(tmp_path, data[:n])
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("keep", [0, 3, 7])
def test_checkpoint_shorter_than_the_magic_raises(tmp_path, checkpoint_bytes, keep):
    with pytest.raises(cram.CheckpointError):
        _load(tmp_path, checkpoint_bytes[:keep])


@pytest.mark.parametrize("where", [0.25, 0.5, 0.75, -9, -1])
def test_corrupted_checkpoint_raises(tmp_path, checkpoint_bytes, where):
    data = bytearray(checkpoint_bytes)
    i = len(data) + where if isinstance(where, int) else int(len(data) * where)
    data[i] ^= 0x01
    with pytest.raises(cram.CheckpointError, match="corrupt|checksum"):
        _load(tmp_path, bytes(data))


def test_future_version_checkpoint_raises(tmp_path, checkpoint_bytes):
    data = checkpoint_bytes
    assert struct.unpack("<I", data[8:12])[0] >= 1
    with pytest.raises(cram.CheckpointError, match=r"version 99") as info:
        _load(tmp_path, data[:8] + struct.pack("<I", 99) + data[12:])
    assert "not supported" in str(info.value) or "supported" in str(info.value)


def test_foreign_file_raises(tmp_path, checkpoint_bytes):
    with pytest.raises(cram.CheckpointError, match="magic"):
        _load(tmp_path, b"PK\x03\x04" + checkpoint_bytes[4:])
    net = cram.Cram(6, 4, 2, [3, 3, 0.2, 0.2, 1, 1])
    net.save(tmp_path / "net.cram")
    with pytest.raises(cram.CheckpointError, match="magic|not a"):
        cram.Learner.load(tmp_path / "net.cram")
    with pytest.raises(OSError):
        cram.Learner.load(tmp_path / "missing.ckpt")


def test_corrupted_payload_with_valid_checksum_never_panics(tmp_path, checkpoint_bytes):
    """A payload damaged *and* re-checksummed (a buggy writer, not bit rot) either fails to load
    with a CheckpointError or loads a learner that runs a trial without panicking."""
    data = checkpoint_bytes
    (length,) = struct.unpack("<Q", data[12:20])
    payload = data[20 : 20 + length]
    assert fnv1a64(payload) == struct.unpack("<Q", data[-8:])[0]
    rng = np.random.default_rng(11)
    loaded = 0
    for _ in range(40):
        damaged = bytearray(payload)
        damaged[int(rng.integers(len(damaged)))] ^= int(rng.integers(1, 256))
        framed = data[:20] + bytes(damaged) + struct.pack("<Q", fnv1a64(bytes(damaged)))
        learner, exc = call_cleanly(_load, tmp_path, framed, allowed=(cram.CheckpointError,))
        if exc is not None:
            continue
        loaded += 1
        result, exc = call_cleanly(learner.run, trials=1, allowed=(cram.CramError,))
        if result is not None:
            assert_defined_metrics(result)
    # most damage is caught by decoding and validation (measured 288 of 300)
    assert loaded < 20


# == property-based fuzzing ==================================================================
SPECIAL = [0.0, -0.0, math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, 1e-300, 1e300, 2.0**63]
any_float = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from(SPECIAL))
junk = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(2**70), 2**70),
    st.text(max_size=5),
    st.binary(max_size=5),
    st.complex_numbers(max_magnitude=10),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
    st.lists(st.text(max_size=2), max_size=4),
)


def vectors(n: int) -> st.SearchStrategy:
    """Anything a caller might pass where an (n,) float vector is expected."""
    return st.one_of(
        st.lists(any_float, min_size=n, max_size=n),  # right length, wild values
        st.lists(any_float, min_size=0, max_size=n + 3),  # wrong length
        hnp.arrays(
            np.float64, hnp.array_shapes(min_dims=0, max_dims=3, max_side=n + 1), elements=any_float
        ),  # wrong shapes
        hnp.arrays(np.float64, n, elements=any_float),
        hnp.arrays(st.sampled_from([np.int64, np.float32, np.bool_, np.complex128]), n),
        junk,
    )


def matrices(cols: int) -> st.SearchStrategy:
    return st.one_of(
        hnp.arrays(np.float64, st.tuples(st.integers(0, 6), st.just(cols)), elements=any_float),
        hnp.arrays(np.float64, hnp.array_shapes(min_dims=1, max_dims=3, max_side=4), elements=any_float),
        st.lists(st.lists(any_float, min_size=cols, max_size=cols), max_size=4),
        junk,
    )


scalars = st.one_of(any_float, junk, st.integers(-5, 5))
#: Derandomized (the same examples every run) and without an example database in the tree.
FUZZ = settings(
    max_examples=150,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
ARM = cram.ElasticArm.paper()
RIGID = cram.RigidArm.paper()


def _angle_sum_finite(theta) -> bool:
    try:
        with np.errstate(all="ignore"):
            return bool(np.all(np.isfinite(np.sum(np.asarray(theta, dtype=float)))))
    except (TypeError, ValueError):
        return True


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


@FUZZ
@given(state=vectors(8), torques=matrices(2), h=scalars, substeps=st.one_of(st.integers(-3, 5), junk))
def test_fuzz_arm_simulate(state, torques, h, substeps):
    out, _ = call_cleanly(ARM.simulate, state, torques, h, substeps)
    if out is not None:
        assert out.shape == (len(np.asarray(torques)) + 1, 8)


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


def run_isolated(code: str, timeout: float = 10.0) -> tuple[str, str]:
    """Run `code` in a child interpreter, so that a hang or an abort cannot take the suite with
    it. The code's outcome is printed as "OK" or "RAISED <module>.<name>: <message>". Returns
    ("OK" / "RAISED …" / "HANG" / "CRASH rc=…", stderr tail)."""
    wrapped = "import cram, numpy as np\ntry:\n" + textwrap.indent(textwrap.dedent(code), "    ")
    wrapped += (
        "\n    print('OK', flush=True)\nexcept BaseException as e:\n"
        # A cram error that is also a ValueError (ConfigError, CheckpointError) counts as one.
        "    clean = (ValueError, OverflowError, MemoryError)\n"
        "    base = next((b for b in clean if isinstance(e, b)), type(e))\n"
        "    name = base.__module__ + '.' + base.__name__ + ':'\n"
        "    print('RAISED', name, type(e).__name__, str(e)[:200], flush=True)\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", wrapped], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        return "HANG", ""
    if proc.returncode != 0:
        return f"CRASH rc={proc.returncode}", err[:300]
    return out.strip().splitlines()[-1], err[:300]


CLEAN_IN_CHILD = (
    "OK",
    "RAISED builtins.ValueError",
    "RAISED builtins.OverflowError",
    "RAISED builtins.MemoryError",
)


def assert_clean_in_child(code: str, timeout: float = 10.0) -> None:
    outcome, err = run_isolated(code, timeout)
    assert outcome.startswith(CLEAN_IN_CHILD), f"{outcome} {err}"


def test_isolated_runner_reports_outcomes():
    assert run_isolated("cram.Cram(6, 4, 2, [1.0] * 6)")[0] == "OK"
    assert run_isolated("cram.Cram(6, 4, 2, [1.0] * 5)")[0].startswith(
        "RAISED builtins.ValueError: ConfigError"
    )
    assert run_isolated("import os; os.abort()")[0].startswith("CRASH")


def test_modes_returns_for_huge_angles():
    """BUG repro: `modes([1e308, 1e308])` never returns (the eigen-solver loops on the NaN mass
    matrix, holding the GIL, so Ctrl-C does not stop it either)."""
    assert_clean_in_child("cram.ElasticArm.paper().modes([1e308, 1e308])")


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


def test_huge_reserve_cells_fails_cleanly():
    """BUG repro: a valid-looking `reserve_cells` (≤ max_cells) aborts the interpreter
    ("memory allocation of 206158430112 bytes failed") instead of raising MemoryError or a
    ConfigError."""
    assert_clean_in_child(
        "cram.Cram(6, 4, 2, [3, 3, 0.2, 0.2, 1, 1], max_cells=4294967294, reserve_cells=4294967294)"
    )


NET = cram.Cram(6, 4, 2, [3.0, 3.0, 0.2, 0.2, 1.0, 1.0])
NET.learn(np.zeros(6), np.zeros(4), [1.0, -1.0], 0.5)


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


def test_cram_weight_norm_finite_for_huge_weights():
    """BUG repro: weight_norm sums squares naively and overflows to inf for weights ~1e300."""
    net = cram.Cram(6, 4, 2, [3.0, 3.0, 0.2, 0.2, 1.0, 1.0])
    net.learn(np.zeros(6), np.zeros(4), [1e300, -1e300], 1.0)
    assert np.all(np.isfinite(net.predict(np.zeros(6), np.zeros(4))))
    assert math.isfinite(net.weight_norm), net.weight_norm


CATCHING_KEYS = ["start", "speed", "ramp_time", "stop_y", "stop_time", "hold_time", "lengths", "elbow_up"]
SAMPLE_TIMES = np.array([0.0, 0.1, 1.0, 5.0, 5.3, 5.5, 7.0, 1e3, 1e300, -1.0])


def _check_task(task) -> None:
    duration = task.duration
    assert math.isfinite(duration) and duration > 0
    th, thd, thdd = task.sample(SAMPLE_TIMES)
    assert th.shape == thd.shape == thdd.shape == (len(SAMPLE_TIMES), 2)
    assert_finite_arrays((th, thd, thdd))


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


def test_tiny_stop_time_gives_finite_samples_or_an_error():
    """BUG repro: a catching task with stop_time = 1e-100 is accepted, but θ_d is NaN from the
    stop on (the degree-6 stop polynomial overflows)."""
    task, exc = call_cleanly(cram.CatchingTask.paper, stop_time=1e-100)
    if exc is None:
        theta, _, _ = task.sample([5.0, 5.3, 6.0])
        assert np.all(np.isfinite(theta)), theta


def test_tiny_move_time_gives_finite_samples_or_an_error():
    """BUG repro: PointToPoint(move_time=1e-300) is accepted, but θ̈_d mid-move is NaN."""
    task, exc = call_cleanly(cram.PointToPoint, [0.0, 0.0], [1.0, 1.0], 1e-300)
    if exc is None:
        samples = task.sample([0.0, 5e-301, 1e-300])
        assert_finite_arrays(samples)


# A short task (0.4 s) so that every fuzzed experiment runs a whole trial quickly.
SHORT_TASK = {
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
        cram.ExperimentConfig.paper(preset, trials=1, trajectory=SHORT_TASK).replace, controller=controller
    )
    if config is None:
        return None, exc
    learner, exc = call_cleanly(config.learner)
    if learner is None:
        return None, exc
    result, exc = call_cleanly(learner.run, trials=1, keep=[1])
    return result, exc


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


PAPER_ARM_PARAMS = cram.ElasticArm.paper().params()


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


# == interrupts =================================================================================
def test_stop_event_interrupts_a_run():
    learner = paper_learner("E")
    stop = threading.Event()
    box: dict[str, cram.Results] = {}
    worker = threading.Thread(target=lambda: box.update(result=learner.run(trials=1000, stop=stop, keep=[1])))
    worker.daemon = True
    worker.start()
    threading.Event().wait(0.3)
    stop.set()
    # the run ends after the trial in progress (20–70 ms); a second leaves a wide margin
    worker.join(timeout=1.0)
    assert not worker.is_alive(), "run(stop=event) did not return within 1 s of the event"
    result = box["result"]
    assert result.interrupted
    assert 1 <= len(result.status) < 1000
    assert len(result.status) == learner.trials_run
    assert result.status == ["completed"] * learner.trials_run
    assert 1 in result.logs  # kept logs of finished trials survive
    # the stopped learner carries on where it stopped
    more = learner.run(trials=1)
    assert more.trials == learner.trials_run == len(result.status) + 1 and not more.interrupted


def test_stop_event_set_before_the_run():
    stop = threading.Event()
    stop.set()
    learner = paper_learner("E")
    result = learner.run(trials=5, stop=stop)
    assert result.interrupted and result.trials == 0 and learner.trials_run == 0


def sigint_script(before_run: str) -> str:
    """A child that builds a scheme-E learner, runs `before_run`, then 1000 trials, and prints
    how many it finished and whether it was interrupted. It takes Ctrl-C as an interactive
    Python does, also when started from a shell that ignores SIGINT for its background jobs
    (the child would inherit that, and the test would be about the shell, not cram)."""
    return textwrap.dedent(
        """
        import os, signal, threading
        signal.signal(signal.SIGINT, signal.default_int_handler)
        import cram
        learner = cram.Learner(cram.ElasticArm.paper(), cram.CatchingTask.paper(),
                               cram.ElasticController.paper("E"))
        {}
        result = learner.run(trials=1000)
        print("trials", len(result.status), learner.trials_run, result.interrupted, flush=True)
        """
    ).format(before_run)


SIGINT_SCRIPT = sigint_script('print("started", flush=True)')


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to a child process")
def test_ctrl_c_returns_partial_results():
    proc = subprocess.Popen(
        [sys.executable, "-c", SIGINT_SCRIPT],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout.readline().strip() == "started"
        threading.Event().wait(1.0)
        assert proc.poll() is None, "the run ended before Ctrl-C"
        proc.send_signal(signal.SIGINT)
        # Only a guard against a hang (a lost Ctrl-C lets the 1000 trials run on far past it),
        # not a speed target.
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
    assert 0 < interrupted_trials(out, err) < 1000


def interrupted_trials(out: str, err: str) -> int:
    match = re.search(r"trials (\d+) (\d+) (True|False)", out)
    assert match, (out, err)
    n, run, interrupted = int(match[1]), int(match[2]), match[3]
    assert n == run and interrupted == "True", (out, err)
    return n


# 10 ms on, the run is in its first trial (7550 control steps, in Rust).
FIRST_TRIAL_SIGINT_SCRIPT = sigint_script(
    "threading.Timer(0.01, os.kill, (os.getpid(), signal.SIGINT)).start()"
)


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT")
def test_ctrl_c_in_the_first_trial_returns_partial_results():
    # The first trial's log is the first array the binding makes. A Ctrl-C that lands in that
    # trial is raised as soon as Python code runs again; were NumPy's array API loaded only then
    # (its loading runs Python code), that would be inside the binding, and end in a panic.
    proc = subprocess.run(
        [sys.executable, "-c", FIRST_TRIAL_SIGINT_SCRIPT], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 0, proc.stderr
    assert "panic" not in proc.stderr.lower(), proc.stderr
    # Not `<= 1`: a timer held up on a loaded host can land later, which tests less, not wrongly.
    assert 0 <= interrupted_trials(proc.stdout, proc.stderr) < 1000


# == threads ====================================================================================
def test_learners_in_threads_match_sequential_runs():
    schemes = ["C", "D", "E"]
    sequential = {s: paper_learner(s).run(trials=3, keep=[3]) for s in schemes}
    threaded: dict[str, cram.Results] = {}
    errors = []
    barrier = threading.Barrier(len(schemes))

    def run(s):
        try:
            learner = paper_learner(s)
            barrier.wait()
            threaded[s] = learner.run(trials=3, keep=[3])
        except BaseException as exc:  # surfaces in the main thread below
            errors.append(exc)

    threads = [threading.Thread(target=run, args=(s,)) for s in schemes]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    for s in schemes:
        assert_same_results(threaded[s], sequential[s])
        for f in LOG_FIELDS:
            assert np.array_equal(threaded[s].trial(3).arrays[f], sequential[s].trial(3).arrays[f]), (s, f)
    # and the schemes differ from one another (the comparison is not vacuous)
    assert len({float(sequential[s].rms_tip_error[0]) for s in schemes}) == 3


def test_concurrent_saves_to_one_path(tmp_path):
    """BUG repro: two threads saving checkpoints to the same path collide on the temporary file
    (its name is `.{name}.tmp-{pid}`, the same for every thread), so saves fail with
    "No such file or directory" and a half-written file can be renamed into place."""
    learners = [paper_learner("E"), rigid_learner()]
    for k, learner in enumerate(learners):
        learner.run(trials=k + 1)
    target = tmp_path / "shared.ckpt"
    errors: list[BaseException] = []

    def save(learner):
        for _ in range(30):
            try:
                learner.save(target)
            except BaseException as exc:
                errors.append(exc)

    threads = [threading.Thread(target=save, args=(lr,)) for lr in learners]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert cram.Learner.load(target).trials_run in (1, 2)
    assert os.listdir(tmp_path) == ["shared.ckpt"]
    assert not errors, f"{len(errors)} of 60 saves failed, e.g. {errors[0]!r}"


def test_one_learner_shared_by_two_threads_fails_cleanly():
    learner = paper_learner("E")
    outcomes: list[object] = []
    barrier = threading.Barrier(2)

    def run():
        barrier.wait()
        try:
            outcomes.append(learner.run(trials=2).trials)
        except BaseException as exc:
            outcomes.append(exc)

    threads = [threading.Thread(target=run) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for o in outcomes:
        if isinstance(o, BaseException):
            assert isinstance(o, cram.BusyError) and "busy" in str(o), repr(o)
    done = [o for o in outcomes if isinstance(o, int)]
    assert done, outcomes
    assert learner.trials_run == max(done) and learner.trials_run in (2, 4)


def test_run_experiments_in_parallel_matches_sequential():
    configs = [cram.ExperimentConfig.paper(s, trials=2) for s in ("D", "E")]
    parallel = cram.run_experiments(configs, jobs=2, progress=False, keep=())
    for c in configs:
        alone = c.learner().run(trials=2, keep=())
        assert_same_results(parallel[c.name], alone)


# == long runs ==================================================================================
@pytest.fixture(scope="module")
def long_run() -> tuple[cram.Learner, cram.Results]:
    learner = paper_learner("E")
    return learner, learner.run(trials=200, keep=[])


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


def test_long_run_learning_curve_does_not_drift_up(long_run):
    _, result = long_run
    e = result.rms_tip_error
    early, late = e[50:100].mean(), e[150:200].mean()
    assert late <= 1.2 * early, (early, late)  # measured late/early = 0.91
    assert e[150:200].max() < e[0]  # every late trial beats the first (measured 0.0026 vs 0.0040)


# == divergence =================================================================================
UNSTABLE = {"beta": 1e6, "g3": [2e4, 2e4]}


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


def test_divergence_does_not_stop_the_run_when_asked():
    result = paper_learner("A", **UNSTABLE).run(trials=2, stop_on_divergence=False)
    assert result.status == ["diverged", "diverged"]


@pytest.mark.parametrize("overrides", [{"nu": 1e200}, {"beta": 1e308}, {"g1": [1e308, 1e308]}])
def test_diverged_log_is_finite(overrides):
    """BUG repro (nu = 1e200): the kept log of a diverged trial holds inf in `r_norm`."""
    result = paper_learner("E", **overrides).run(trials=1, keep=[1])
    assert result.status == ["diverged"]
    for f, v in result.trial(1).arrays.items():
        assert np.all(np.isfinite(v)), f


@pytest.mark.parametrize("overrides", [{"nu": 1e200}, {"beta": 1e308}])
def test_diverged_weights_stay_finite(overrides):
    """BUG repro: a trial that blows up leaves NaN (scheme E, nu = 1e200) or inf weights in the
    network, so every later trial diverges at t = 0."""
    learner = paper_learner("E", **overrides)
    result = learner.run(trials=1)
    assert result.status == ["diverged"]
    assert math.isfinite(learner.weight_norm), learner.weight_norm


def test_checkpoint_after_divergence_loads(tmp_path):
    """BUG repro: the checkpoint of a learner whose trial diverged (metrics or weights inf/NaN)
    saves, but does not load: "payload does not decode: invalid type: null, expected f64"."""
    learner = paper_learner("E", nu=1e200)
    learner.run(trials=1)
    learner.save(tmp_path / "diverged.ckpt")
    resumed = cram.Learner.load(tmp_path / "diverged.ckpt")
    assert resumed.trials_run == 1
    assert resumed.history()[0]["status"] == "diverged"


def test_divergence_message_is_readable():
    """BUG repro: the offending value is printed in fixed point, so a 1e300 torque makes a
    300-digit message."""
    result = paper_learner("E", g1=[1e308, 1e308]).run(trials=1)
    message = result.messages[0]
    assert "left the bound" in message or "non-finite" in message
    assert len(message) < 200, message
