"""Shared fixtures and helpers of the Python test suite: the paper's arm, task and controller,
a checker for "fails cleanly" (a Python exception of an allowed type, never a Rust panic), a
short point-to-point experiment and sweeps of it, fuzzing strategies, and child-process runners."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import textwrap
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import cram
from cram.results import METRICS
from cram.sweeps import Sweep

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
    elif scheme == "motor_pd":
        controller = cram.MotorPd(**overrides)
    else:
        controller = cram.Neuroadaptive.paper(scheme, **overrides)
    return cram.Learner(arm, task, controller)


@pytest.fixture
def make_learner():
    """`make_learner(scheme, **controller_overrides)` → a fresh paper learner."""
    return paper_learner


# -- a short point-to-point experiment, and sweeps of it --------------------------------------
#: A short trajectory: a 1 s move and a 0.5 s hold (1500 control periods a trial).
SHORT_MOVE = cram.PointToPoint([0.3, 0.5], [0.4, 0.6], move_time=1.0, hold_time=0.5)


def short_move_toml(name: str = "tiny", trials: int = 3) -> str:
    """An experiment on `SHORT_MOVE` as a TOML file's text (every other field the default)."""
    return f"""\
name = "{name}"
trials = {trials}

[trajectory]
kind = "point_to_point"
start = [0.3, 0.5]
goal = [0.4, 0.6]
move_time = 1.0
hold_time = 0.5
"""


SHORT_MOVE_TOML = short_move_toml()

IN_CI = os.environ.get("CI", "").lower() in ("1", "true", "yes")

#: ε = 0.001 diverges on this task (the joint rate leaves its bound in trial 1).
AXES = {"controller.epsilon": [0.001, 0.01, 0.1], "controller.networks.*.layers": [5, 10]}
AXES_TOML = '"controller.epsilon" = [0.001, 0.01, 0.1]\n"controller.networks.*.layers" = [5, 10]\n'


def optional(module: str):
    """Import an optional extra; skip without it, except in CI, where it must be there."""
    if IN_CI:
        return __import__(module)
    return pytest.importorskip(module)


@pytest.fixture(scope="module")
def base() -> dict:
    """The short-move experiment (3 trials) as a config dict: the base of the sweep tests."""
    return cram.ExperimentConfig.from_toml(SHORT_MOVE_TOML).to_dict()


@pytest.fixture(scope="module")
def tiny(base) -> Sweep:
    """Six points (ε × layers) over `base`."""
    return Sweep(base, AXES)


def write_sweep_file(folder: Path, axes_toml: str, extra: str = "") -> Path:
    """A sweep file over the short-move experiment (written beside it as tiny.toml)."""
    (folder / "tiny.toml").write_text(SHORT_MOVE_TOML, encoding="utf-8")
    path = folder / "sweep.toml"
    path.write_text(f'base = "tiny.toml"\n{extra}\n[axes]\n{axes_toml}', encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def short_result() -> cram.Results:
    """Two trials of scheme E on `SHORT_MOVE`, the log of the second kept."""
    return cram.Learner(cram.ElasticArm.paper(), SHORT_MOVE, cram.Neuroadaptive.paper("E")).run(
        trials=2, keep=[2]
    )


@pytest.fixture(scope="module")
def sweep_results(tmp_path_factory: pytest.TempPathFactory) -> cram.SweepResults:
    """A sweep of the short-move experiment over two control periods."""
    out = tmp_path_factory.mktemp("sweep") / "eps"
    base = cram.ExperimentConfig.from_toml(short_move_toml("short", 2))
    with ThreadPoolExecutor(2) as pool:
        return cram.sweep(base, {"trial.period": [1e-3, 2e-3]}, pool, out=out)


def in_threads(target, args_list) -> None:
    """Run ``target(*args)`` for each ``args`` of ``args_list``, each in its own thread, all at
    once, and wait for every one."""
    threads = [threading.Thread(target=target, args=args) for args in args_list]
    for t in threads:
        t.start()
    for t in threads:
        t.join()


def run_cram(*args: str, timeout: float = 300, **kwargs) -> subprocess.CompletedProcess:
    """Run the `cram` command in a child process, its output captured as text."""
    return subprocess.run(
        [sys.executable, "-m", "cram", *args], capture_output=True, text=True, timeout=timeout, **kwargs
    )


# -- fuzzing, isolation and short experiments, shared by the unit files ------------------------


def assert_same_results(a: cram.Results, b: cram.Results, trials=None) -> None:
    sl = slice(None) if trials is None else slice(trials[0] - 1, trials[1])
    for m in METRICS:
        assert np.array_equal(getattr(a, m)[sl], getattr(b, m)[sl]), m
    assert a.status[sl] == b.status[sl]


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


# The catching task with a short final hold: trials of 5650 periods, about 20 ms.
SHORT_TASK = {"hold_time": 0.1}


# PD on the paper's task at the most substeps a period takes: minutes per trial, so a test
# that ends quickly shows that the trial was stopped, not finished.
LONG_TRIAL = {"substeps": 65536}


def short_config(name: str = "short", preset: str = "E", **overrides) -> cram.ExperimentConfig:
    return cram.ExperimentConfig.paper(
        preset, **{"name": name, "trials": 1, "trajectory": SHORT_TASK, **overrides}
    )


def outcome(code: str, timeout: float = 30.0) -> str:
    """'OK', 'RAISED <ValueError|TypeError|…> <message>', 'CRASH rc=…' or 'HANG'."""
    wrapped = "import cram, numpy as np\ntry:\n" + textwrap.indent(textwrap.dedent(code), "    ")
    wrapped += (
        "\n    print('OK')\nexcept BaseException as e:\n"
        "    base = next((b for b in (ValueError, TypeError) if isinstance(e, b)), type(e))\n"
        "    print('RAISED', base.__name__, type(e).__name__, str(e).replace(chr(10), ' ')[:400])\n"
    )
    try:
        proc = subprocess.run(
            [sys.executable, "-c", wrapped], capture_output=True, text=True, timeout=timeout
        )
    except subprocess.TimeoutExpired:
        return "HANG"
    if proc.returncode != 0:
        return f"CRASH rc={proc.returncode} {proc.stderr[-300:]}"
    return proc.stdout.strip().splitlines()[-1]


LINUX = sys.platform.startswith("linux")


#: Bounds that let a blow-up reach the floats' limits before the trial stops.
WIDE_BOUNDS = {"max_joint_error": 1e300, "max_rate": 1e300, "max_torque": 1e300}


def blowing_up(preset: str, gain: float) -> cram.ExperimentConfig:
    c = cram.ExperimentConfig.paper(preset, trials=1)
    controller = dict(c["controller"])
    if preset == "motor_pd":
        controller.update(kp=[gain, gain], kd=[gain, gain])
    else:
        controller.update(beta=gain, g3=[2e4, 2e4])
    return c.replace(controller=controller, trial={**c["trial"], "bounds": WIDE_BOUNDS})
