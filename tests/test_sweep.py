"""Parameter sweeps (cram.sweeps, `cram sweep`, `cram plot-sweep`): paths and values checked
before anything runs, the same bits from every executor and from `cram run`, resume after
SIGKILL and Ctrl-C, failed and diverged points recorded, tables, arrays and plots.

Points are tiny (a short point-to-point move, a few trials: milliseconds each) so the whole
file, Dask's and Ray's start-up included, takes well under two minutes. Dask and Ray are
optional extras: without them their tests skip, except in CI (CI=true), where they fail.
"""

from __future__ import annotations

import csv
import io
import os
import re
import signal
import subprocess
import sys
import time
from concurrent.futures import Future, ProcessPoolExecutor, ThreadPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import numpy as np
import pytest

import cram
from cram import cli
from cram.errors import ConfigError
from cram.progress import SweepProgress
from cram.results import METRICS
from cram.sweeps import Sweep, SweepInterrupted, read_sweep, run_sweep
from cram.sweeps.executors import wrap_executor
from cram.sweeps.store import metric_column, read_point_result

IN_CI = os.environ.get("CI", "").lower() in ("1", "true", "yes")

#: A short task: a 1 s move and a 0.5 s hold (1500 control periods a trial).
BASE_TOML = """\
name = "tiny"
trials = 3

[trajectory]
kind = "point_to_point"
start = [0.3, 0.5]
goal = [0.4, 0.6]
move_time = 1.0
hold_time = 0.5
"""

#: ε = 0.001 diverges on this task (the joint rate leaves its bound in trial 1).
AXES = {"controller.epsilon": [0.001, 0.01, 0.1], "controller.networks.*.layers": [5, 10]}


def optional(module: str):
    """Import an optional extra; skip without it, except in CI, where it must be there."""
    if IN_CI:
        return __import__(module)
    return pytest.importorskip(module)


@pytest.fixture(scope="module")
def base() -> dict:
    return cram.ExperimentConfig.from_toml(BASE_TOML).to_dict()


@pytest.fixture(scope="module")
def tiny(base) -> Sweep:
    return Sweep(base, AXES)


def write_sweep_file(folder: Path, axes_toml: str, extra: str = "") -> Path:
    (folder / "tiny.toml").write_text(BASE_TOML, encoding="utf-8")
    path = folder / "sweep.toml"
    path.write_text(f'base = "tiny.toml"\n{extra}\n[axes]\n{axes_toml}', encoding="utf-8")
    return path


AXES_TOML = '"controller.epsilon" = [0.001, 0.01, 0.1]\n"controller.networks.*.layers" = [5, 10]\n'


def point_bits(record: dict) -> dict:
    """Everything of a point's result that must not depend on where it ran."""
    return {
        "status": record["status"],
        "message": record["message"],
        "trial_status": list(record["trial_status"]),
        **{
            m: (np.asarray(record["metrics"][m]).dtype.str, np.asarray(record["metrics"][m]).tobytes())
            for m in METRICS
        },
    }


def alone(config: dict) -> dict:
    """A point run the way `cram run` runs an experiment, in this process."""
    learner = cram.Learner.from_config(config)
    r = learner.run(config["trials"], keep=(1, 10, -1))
    return {m: (r.metrics[m].dtype.str, r.metrics[m].tobytes()) for m in METRICS}


# -- the sweep file and its checks -----------------------------------------------------------
def test_product_order_and_wildcard(tiny):
    assert len(tiny) == 6
    assert [p.values for p in tiny.points] == [(e, n) for e in (0.001, 0.01, 0.1) for n in (5, 10)]
    for p in tiny.points:
        assert p.config["controller"]["epsilon"] == p.values[0]
        assert [net["layers"] for net in p.config["controller"]["networks"]] == [p.values[1]] * 3
        assert p.config["trials"] == 3
    assert len({p.key for p in tiny.points}) == 6


def test_zip_index_and_generators(base):
    s = Sweep(
        base,
        {"arm.tip_masses.1": [0.5, 1.0, 1.5], "controller.epsilon": {"logspace": [-3, -1, 3]}},
        combine="zip",
        trials=2,
    )
    assert [p.values for p in s.points] == [(0.5, 0.001), (1.0, 0.01), (1.5, 0.1)]
    assert [p.config["arm"]["tip_masses"] for p in s.points] == [[2.0, 0.5], [2.0, 1.0], [2.0, 1.5]]
    assert all(p.config["trials"] == 2 for p in s.points)
    assert Sweep(base, {"trials": {"range": [1, 4]}}).axes[0].values == (1, 2, 3)
    assert Sweep(base, {"controller.beta": {"linspace": [0.5, 1.5, 3]}}).axes[0].values == (0.5, 1.0, 1.5)


@pytest.mark.parametrize(
    "axes, needles",
    [
        ({"controller.epsilonn": [0.1]}, ["'controller.epsilonn'", "controller has no field 'epsilonn'"]),
        ({"controller.networks.3.layers": [5]}, ["networks is a list of 3", "'3'"]),
        ({"controller.epsilon.x": [5]}, ["controller.epsilon is a value", "no field 'x'"]),
        ({"trial.bounds.*.y": [5]}, ["trial.bounds.max_joint_error is a value"]),
        ({"controller.epsilon": [0.01, -1.0]}, ["axis 'controller.epsilon' = -1.0", "epsilon", "> 0"]),
        ({"controller.networks.*.layers": [5, 0]}, ["axis 'controller.networks.*.layers' = 0", "layers"]),
        ({"controller.epsilon": []}, ["'controller.epsilon': no values"]),
        ({"controller.epsilon": [0.1, 0.1]}, ["listed twice"]),
        ({"controller.epsilon": [float("nan")]}, ["not finite"]),
        ({"controller.epsilon": {"logspace": [1, 2]}}, ["logspace takes [start, stop, count]"]),
        ({}, ["at least one axis"]),
    ],
)
def test_bad_paths_and_values_name_the_axis_and_field(base, axes, needles):
    with pytest.raises(ConfigError) as e:
        Sweep(base, axes)
    for needle in needles:
        assert needle in str(e.value)


def test_zip_needs_equal_lengths(base):
    with pytest.raises(ConfigError, match="controller.epsilon has 2, controller.beta has 3"):
        Sweep(base, {"controller.epsilon": [0.01, 0.1], "controller.beta": [1.0, 2.0, 3.0]}, combine="zip")


def test_values_valid_alone_but_not_together_name_the_point(base):
    # reserve_cells <= max_cells: each value passes with the other axis at its base value
    axes = {
        "controller.networks.0.max_cells": [1048576, 50000],
        "controller.networks.0.reserve_cells": [4096, 100000],
    }
    with pytest.raises(
        ConfigError, match=r"point 3 \(controller.networks.0.max_cells = 50000, .*reserve_cells = 100000\)"
    ):
        Sweep(base, axes)


def test_sweep_file_errors(tmp_path):
    path = write_sweep_file(tmp_path, AXES_TOML, extra="combin = 'zip'")
    with pytest.raises(ConfigError, match=r"sweep.toml: unknown key 'combin'"):
        Sweep.from_toml(path)
    (tmp_path / "s2.toml").write_text('base = "nope.toml"\n[axes]\n"trials" = [1]\n', encoding="utf-8")
    with pytest.raises(ConfigError, match="no experiment file"):
        Sweep.from_toml(tmp_path / "s2.toml")
    (tmp_path / "s3.toml").write_text('preset = "E"\n[axes]\n"trials" = [1, 2]\n', encoding="utf-8")
    s = Sweep.from_toml(tmp_path / "s3.toml")
    assert s.name == "s3" and [p.config["trials"] for p in s.points] == [1, 2]
    (tmp_path / "s4.toml").write_text(
        'trials = 2\n[base]\nname = "inline"\n[axes]\n"controller.beta" = [1.0]\n'
    )
    assert Sweep.from_toml(tmp_path / "s4.toml").points[0].config["name"] == "inline"


def test_cli_dry_run_lists_points_and_runs_nothing(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = write_sweep_file(tmp_path, AXES_TOML)
    assert cli.main(["sweep", str(path), "--dry-run", "--trials", "4"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert "6 points" in out[0] and "4 trials" in out[0]
    assert out[1].split() == ["point", "key", "controller.epsilon", "controller.networks.*.layers"]
    assert [line.split()[2:] for line in out[2:]] == [
        [e, n] for e in ("0.001", "0.01", "0.1") for n in ("5", "10")
    ]
    assert not (tmp_path / "sweep-results").exists()


@pytest.mark.parametrize(
    "axes_toml, needle",
    [
        ('"controller.gain" = [1.0]\n', "axis 'controller.gain': controller has no field 'gain'"),
        ('"trial.period" = [0.001, -1.0]\n', "axis 'trial.period' = -1.0"),
        ('"controller.epsilon" = 0.1\n', "expected a list of values"),
    ],
)
def test_cli_errors_exit_2_with_one_line_before_running(tmp_path, capsys, axes_toml, needle):
    path = write_sweep_file(tmp_path, axes_toml)
    out = tmp_path / "out"
    assert cli.main(["sweep", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"cram: error: {path}: ") and needle in err, err
    assert not out.exists()


def test_cli_usage_errors(tmp_path, capsys):
    path = write_sweep_file(tmp_path, AXES_TOML)
    assert cli.main(["sweep", str(tmp_path / "missing.toml")]) == 2
    assert cli.main(["sweep", str(path), "--executor", "slurm"]) == 2
    assert cli.main(["sweep", str(path), "--address", "tcp://127.0.0.1:1", "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert "no such sweep file" in err and "invalid choice: 'slurm'" in err and "--address is for" in err


# -- running: the same bits everywhere -------------------------------------------------------
def test_local_sweep_equals_cram_run_of_each_point(tmp_path, capsys, monkeypatch):
    path = write_sweep_file(tmp_path, AXES_TOML)
    out = tmp_path / "out"
    assert cli.main(["sweep", str(path), "--out", str(out), "--jobs", "2", "--quiet"]) == 0
    capsys.readouterr()
    sweep = Sweep.from_toml(path)
    results = read_sweep(out)
    assert results.status == ["diverged", "diverged"] + ["completed"] * 4
    assert re.match(r"trial [12]: joint rate", results.messages[0]), results.messages[0]
    for p in sweep.points[::3]:  # one diverged and one completed point, through `cram run` itself
        run_out = tmp_path / f"run-{p.index}"
        assert (
            cli.main(
                ["run", str(out / "points" / f"{p.key}.toml"), "--out", str(run_out), "--no-plots", "--quiet"]
            )
            == 0
        )
        capsys.readouterr()
        ran = cram.report.read_results_npz(run_out / "results.npz")[p.config["name"]]
        mine = read_point_result(out, p)
        assert mine is not None
        for m in METRICS:
            assert ran.metrics[m].dtype == mine["metrics"][m].dtype
            assert ran.metrics[m].tobytes() == mine["metrics"][m].tobytes(), m
        assert ran.status == mine["trial_status"]


@pytest.fixture(scope="module")
def reference(tiny) -> dict:
    """Every point of the tiny sweep run alone in this process."""
    return {p.key: alone(p.config) for p in tiny.points}


def assert_same_bits(results_folder: Path, sweep: Sweep, reference: dict, first: dict | None = None) -> dict:
    bits = {}
    for p in sweep.points:
        record = read_point_result(results_folder, p)
        assert record is not None, p
        b = point_bits(record)
        assert {m: b[m] for m in METRICS} == reference[p.key], (p.index, record["worker"])
        bits[p.key] = b
    if first is not None:
        assert bits == first
    return bits


@pytest.fixture(scope="module")
def local_bits(tiny, reference, tmp_path_factory):
    out = tmp_path_factory.mktemp("local")
    run_sweep(tiny, "local", out=out, jobs=2, progress=False)
    return assert_same_bits(out, tiny, reference)


def test_user_executors_give_the_same_bits(tiny, base, reference, local_bits, tmp_path):
    with ProcessPoolExecutor(2) as pool:
        run_sweep(tiny, pool, out=tmp_path / "pool", progress=False)
    assert_same_bits(tmp_path / "pool", tiny, reference, local_bits)
    with ThreadPoolExecutor(2) as threads:  # trials release the GIL: threads work too
        res = cram.sweep(base, AXES, executor=threads, out=tmp_path / "threads")
    assert_same_bits(tmp_path / "threads", tiny, reference, local_bits)
    assert res.status == read_sweep(tmp_path / "pool").status


def test_dask_local_cluster_gives_the_same_bits(tiny, reference, local_bits, tmp_path):
    distributed = optional("distributed")
    started = time.perf_counter()
    res = run_sweep(tiny, "dask", out=tmp_path / "dask", jobs=2, progress=False)
    workers = {read_point_result(tmp_path / "dask", p)["worker"] for p in tiny.points}
    assert 1 <= len(workers) <= 2 and all(int(w.rsplit(":", 1)[1]) != os.getpid() for w in workers)
    assert_same_bits(tmp_path / "dask", tiny, reference, local_bits)
    assert res.status[0] == "diverged"
    # A user's own cluster, through its client's executor: its threads are counted
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    )
    with cluster, distributed.Client(cluster) as client:
        executor = client.get_executor()
        assert wrap_executor(executor).workers == 2
        run_sweep(tiny, executor, out=tmp_path / "client", progress=False)
    assert_same_bits(tmp_path / "client", tiny, reference, local_bits)
    print(f"dask sweeps: {time.perf_counter() - started:.1f} s")


def test_local_ray_gives_the_same_bits(tiny, reference, local_bits, tmp_path):
    ray = optional("ray")
    from cram.sweeps import RayExecutor

    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    started = time.perf_counter()
    executor = RayExecutor(num_cpus=2)  # starts a local Ray of two CPUs
    try:
        assert wrap_executor(executor).workers == 2
        cram.sweep(tiny.base, AXES, executor, out=tmp_path / "adapter")
        # `--executor ray` finds this Ray running: it uses it and leaves it running
        run_sweep(tiny, "ray", out=tmp_path / "ray", progress=False)
        assert ray.is_initialized()
    finally:
        executor.shutdown()
    assert not ray.is_initialized()  # the adapter stops the Ray it started
    for folder in ("adapter", "ray"):
        workers = {read_point_result(tmp_path / folder, p)["worker"] for p in tiny.points}
        assert all(int(w.rsplit(":", 1)[1]) != os.getpid() for w in workers)
        assert_same_bits(tmp_path / folder, tiny, reference, local_bits)
    print(f"ray sweeps: {time.perf_counter() - started:.1f} s")


@pytest.mark.parametrize("executor, module", [("dask", "distributed"), ("ray", "ray")])
def test_a_missing_extra_is_a_one_line_error(tmp_path, capsys, monkeypatch, executor, module):
    monkeypatch.setitem(sys.modules, module, None)  # `import module` now raises ImportError
    path = write_sweep_file(tmp_path, AXES_TOML)
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "out"), "--executor", executor]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"pip install 'cram-control[{executor}]'" in err, err
    assert not (tmp_path / "out" / "points").exists()  # nothing written


def test_core_package_imports_neither_dask_nor_ray():
    code = (
        "import sys, cram, cram.cli, cram.sweeps, cram.cli.sweep; cram.cli.build_parser(); "
        "print(sorted(m for m in ('dask', 'distributed', 'ray') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


# -- results that survive --------------------------------------------------------------------
def slow_sweep_file(folder: Path) -> Path:
    """12 points of 30 trials (~0.1-0.3 s each on one worker): time to kill part way."""
    return write_sweep_file(folder, '"controller.epsilon" = {logspace = [-2, -1, 12]}\n', extra="trials = 30")


def start(args: list[str]) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "cram", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # a shell's background job ignores SIGINT, and Python then never raises KeyboardInterrupt
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


def wait_for_points(out: Path, at_least: int, proc: subprocess.Popen, timeout: float = 60) -> int:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        n = len(list((out / "points").glob("*.npz"))) if (out / "points").is_dir() else 0
        if n >= at_least:
            return n
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.01)
    raise AssertionError(f"fewer than {at_least} points finished in {timeout} s")


def children(pid: int) -> list[int]:
    """The child processes of ``pid``, whichever of its threads started them."""
    out: list[int] = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            out += [int(c) for c in (task / "children").read_text().split()]
        except OSError:
            pass
    return out


def alive(pid: int) -> bool:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    return "\nState:\tZ" not in status


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> str:
    folder = tmp_path_factory.mktemp("whole")
    path = slow_sweep_file(folder)
    assert cli.main(["sweep", str(path), "--out", str(folder / "out"), "--jobs", "2", "--quiet"]) == 0
    return (folder / "out" / "sweep.csv").read_text(encoding="utf-8")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_resume_after_sigkill_gives_the_uninterrupted_table(tmp_path, uninterrupted):
    path = slow_sweep_file(tmp_path)
    out = tmp_path / "out"
    proc = start(["sweep", str(path), "--out", str(out), "--jobs", "1", "--quiet"])
    try:
        wait_for_points(out, 2, proc)
        workers = children(proc.pid)
        proc.send_signal(signal.SIGKILL)
        proc.wait(30)
    finally:
        proc.kill()
    finished = {p: p.stat().st_mtime_ns for p in (out / "points").glob("*.npz")}
    assert 2 <= len(finished) < 12, len(finished)
    assert not (out / "sweep.csv").exists()  # killed: no table, only the finished points
    deadline = time.monotonic() + 15
    while any(alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert workers and not any(alive(w) for w in workers), "the workers outlived their sweep"
    rerun = subprocess.run(
        [sys.executable, "-m", "cram", "sweep", str(path), "--out", str(out), "--jobs", "2", "--progress"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert rerun.returncode == 0, rerun.stderr
    # the bar starts from the finished points, with no rate yet (they are not in it)
    assert f"| {len(finished)}/12 [00:00<?, ?point/s]" in rerun.stderr, rerun.stderr
    assert {p: p.stat().st_mtime_ns for p in finished} == finished  # they were not run again
    assert (out / "sweep.csv").read_text(encoding="utf-8") == uninterrupted


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_ctrl_c_or_sigterm_keeps_every_finished_point(tmp_path, uninterrupted, signum):
    """Ctrl-C, or the SIGTERM a batch scheduler sends at a job's time limit."""
    path = slow_sweep_file(tmp_path)
    out = tmp_path / "out"
    proc = start(["sweep", str(path), "--out", str(out), "--jobs", "1"])
    try:
        wait_for_points(out, 1, proc)
        proc.send_signal(signum)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr and "the same command resumes" in stderr and "Traceback" not in stderr
    results = read_sweep(out)
    done = [s for s in results.status if s != "pending"]
    files = list((out / "points").glob("*.npz"))
    assert 1 <= len(done) == len(files) < 12
    assert results.counts["pending"] == 12 - len(done)
    assert cli.main(["sweep", str(path), "--out", str(out), "--quiet"]) == 0
    assert (out / "sweep.csv").read_text(encoding="utf-8") == uninterrupted


def test_failed_and_diverged_points_are_recorded_and_the_rest_run(base, tmp_path, capsys):
    # max_cells = 16 fills the networks in trial 1 ("failed"); ε = 0.001 diverges
    small = cram.ExperimentConfig(base).to_dict()
    for net in small["controller"]["networks"]:
        net["reserve_cells"] = 16
    cram.ExperimentConfig(small).save(tmp_path / "small.toml")
    path = tmp_path / "sweep.toml"
    path.write_text(
        'base = "small.toml"\n[axes]\n"controller.networks.*.max_cells" = [16, 100000]\n'
        '"controller.epsilon" = [0.001, 0.01]\n',
        encoding="utf-8",
    )
    out = tmp_path / "out"
    assert cli.main(["sweep", str(path), "--out", str(out), "--jobs", "2", "--quiet"]) == 1
    assert "2 points failed" in capsys.readouterr().err
    res = read_sweep(out)
    assert res.status == ["failed", "failed", "diverged", "completed"]
    assert "CRAM memory full" in res.messages[0] and res.messages[0].startswith("trial 1: ")
    assert res.trials_run.tolist() == [1, 1, 1, 3]
    mtimes = {p: p.stat().st_mtime_ns for p in (out / "points").glob("*.npz")}
    assert len(mtimes) == 4  # failed points are results too: a rerun does not repeat them
    assert cli.main(["sweep", str(path), "--out", str(out), "--quiet"]) == 1
    assert {p: p.stat().st_mtime_ns for p in mtimes} == mtimes
    assert cli.main(["sweep", str(path), "--out", str(out), "--quiet", "--retry-failed"]) == 1
    assert sum(p.stat().st_mtime_ns != mtimes[p] for p in mtimes) == 2


def test_a_point_that_raises_is_failed_with_its_message(base):
    s = Sweep(base, {"controller.epsilon": [0.01, 0.1]})
    # A validated config cannot fail to build; spoil one after validation to make it raise.
    s.points[0].config["controller"]["networks"][0]["layers"] = -5
    res = run_sweep(s, ThreadPoolExecutor(1), progress=False)
    assert res.status == ["failed", "completed"]
    assert res.messages[0].split(":")[0] in ("ConfigError", "OverflowError", "ValueError", "TypeError")
    assert res.trials_run.tolist() == [0, 3]


def test_a_point_the_executor_lost_is_not_written_and_runs_again(base, tmp_path):
    s = Sweep(base, {"controller.epsilon": [0.01, 0.1]})

    class LosesTheFirst(ThreadPoolExecutor):
        def submit(self, fn, /, *args, **kwargs):
            if args[0]["controller"]["epsilon"] == 0.01:
                future: Future = Future()
                future.set_exception(BrokenProcessPool("a worker died"))
                return future
            return super().submit(fn, *args, **kwargs)

    with LosesTheFirst(1) as pool:
        res = run_sweep(s, pool, out=tmp_path, progress=False)
    assert res.status == ["failed", "completed"]
    assert res.messages[0] == "the executor lost the point: BrokenProcessPool: a worker died"
    assert read_point_result(tmp_path, s.points[0]) is None  # not a result: a rerun tries again
    assert run_sweep(s, ThreadPoolExecutor(1), out=tmp_path, progress=False).status == ["completed"] * 2


# -- tables and arrays -----------------------------------------------------------------------
def test_table_and_arrays(tiny, tmp_path):
    res = run_sweep(tiny, ThreadPoolExecutor(2), out=tmp_path, progress=False)
    with (tmp_path / "sweep.csv").open(newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 6
    columns = list(rows[0])
    assert columns[:7] == [
        "point",
        "key",
        "controller.epsilon",
        "controller.networks.*.layers",
        "status",
        "message",
        "trials_run",
    ]
    assert metric_column("rms_tip_error", 1) == "rms_tip_error@1 [m]" and "rms_tip_error@last [m]" in columns
    assert "stored_cells@10 [cells]" in columns and "weight_norm@last" in columns
    assert len(columns) == 7 + 3 * len(METRICS)
    npz = np.load(tmp_path / "sweep.npz")
    assert npz["metric/rms_tip_error"].shape == (6, 3)
    for i, row in enumerate(rows):
        n = int(row["trials_run"])
        assert float(row["controller.epsilon"]) == tiny.points[i].values[0]
        assert row["rms_tip_error@10 [m]"] == ""  # 3 trials: no tenth
        for m in METRICS:  # NaN (an undefined metric) reads back as NaN
            assert np.array_equal(float(row[metric_column(m, 1)]), npz[f"metric/{m}"][i, 0], equal_nan=True)
            last = float(row[metric_column(m, "last")])
            assert np.array_equal(last, npz[f"metric/{m}"][i, n - 1], equal_nan=True)
        if row["status"] == "diverged":
            assert n < 3 and npz["trial_status"][i, n - 1] == "diverged"
            assert np.isnan(npz["metric/rms_tip_error"][i, n:]).all()
            assert (npz["metric/steps"][i, n:] == -1).all()
    assert np.isfinite(npz["elapsed_s"]).all() and (npz["elapsed_s"] > 0).all()
    again = read_sweep(tmp_path)
    assert again.csv_text() == res.csv_text() == (tmp_path / "sweep.csv").read_text(encoding="utf-8")
    assert np.array_equal(again.metric("rms_tip_error", 1), res.metric("rms_tip_error", 1), equal_nan=True)


def test_interrupt_in_python_returns_what_finished(tiny, tmp_path):
    class StopAfterTwo(ThreadPoolExecutor):
        calls = 0

        def submit(self, fn, /, *args, **kwargs):
            type(self).calls += 1
            if type(self).calls > 2:
                raise KeyboardInterrupt
            return super().submit(fn, *args, **kwargs)

    with StopAfterTwo(1) as pool, pytest.raises(SweepInterrupted) as e:
        run_sweep(tiny, pool, out=tmp_path, progress=False)
    res = e.value.results
    assert res.interrupted and res.counts.get("pending", 0) >= 4
    assert read_sweep(tmp_path).status == res.status


# -- progress --------------------------------------------------------------------------------
def test_progress_line():
    stream = io.StringIO()
    board = SweepProgress(10, done=2, stream=stream)
    assert "| 2/10 [00:00<?, ?point/s]" in board.line()  # no rate before this run's first point
    board.bar.start_t -= 4.0  # four seconds in
    board.update(done=4, running=2, failed=1)
    line = board.line()
    # 2 points of this run in 4 s, 6 left: 12 s (the 2 found finished are not in the rate)
    assert line.startswith("points:  40%|") and "| 4/10 [00:04<00:12, " in line, line
    assert line.endswith(" 2.00s/point, 2 running, 1 failed]"), line  # 0.5 point/s, inverted
    board.close()
    assert stream.getvalue().endswith(" 0 running, 1 failed]\n"), stream.getvalue()


def test_quiet_silences_the_bar(tmp_path, capsys):
    path = write_sweep_file(tmp_path, '"controller.epsilon" = [0.01, 0.1]\n')
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "a"), "--quiet", "--jobs", "1"]) == 0
    assert capsys.readouterr().err == ""
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "b"), "--jobs", "1"]) == 0
    captured = capsys.readouterr()
    assert captured.err == ""  # stderr is not a terminal: no bar unless asked
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "b2"), "--jobs", "1", "--progress"]) == 0
    captured = capsys.readouterr()
    assert "points: 100%|" in captured.err and "| 2/2 [" in captured.err
    assert "sweep sweep: 2 points: 2 completed" in captured.out
    many = write_sweep_file(tmp_path, '"controller.epsilon" = {logspace = [-4, -3.5, 12]}\n')
    assert cli.main(["sweep", str(many), "--out", str(tmp_path / "c"), "--jobs", "2"]) == 0
    out = capsys.readouterr().out
    assert out.count(" diverged: trial ") == 10 and "… and 2 more (see sweep.csv)" in out


# -- plots -----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def seeded(base, tmp_path_factory):
    """ε × layers with a third axis (the payload) to average over, like seeds."""
    pytest.importorskip("matplotlib")
    out = tmp_path_factory.mktemp("seeded")
    s = Sweep(base, {**AXES, "arm.tip_masses.1": [0.8, 1.0, 1.2]})
    return run_sweep(s, ThreadPoolExecutor(2), out=out, progress=False)


def test_metric_against_an_axis_with_lines_and_bands(seeded):
    from matplotlib.figure import Figure

    from cram.sweeps import plot

    fig = Figure()
    ax = fig.add_subplot()
    assert (
        plot.metric_vs_axis(seeded, "controller.epsilon", lines="controller.networks.*.layers", ax=ax) is fig
    )
    lines = [line for line in ax.get_lines() if line.get_label() in ("5", "10")]
    assert [line.get_label() for line in lines] == ["5", "10"]
    eps, layers = seeded.axis("controller.epsilon"), seeded.axis("controller.networks.*.layers")
    y = seeded.metric("rms_tip_error") * 1e3
    completed = np.array(seeded.status) == "completed"
    for line, n in zip(lines, (5, 10)):
        x_shown = list(line.get_xdata())
        assert x_shown == [0.01, 0.1]  # ε = 0.001 diverged everywhere: not on the line
        for xv, yv in zip(x_shown, line.get_ydata()):
            sample = y[completed & (eps == xv) & (layers == n)]
            assert sample.size >= 2 and yv == pytest.approx(sample.mean())
    assert len(ax.collections) == 2  # a band per line, over the three payloads
    crosses = [line for line in ax.get_lines() if line.get_marker() == "x" and len(line.get_xdata())]
    assert sum(len(c.get_xdata()) for c in crosses) == (~completed).sum() >= 6
    assert ax.get_xscale() == "log" and "mean over arm.tip_masses.1" in ax.get_title()


def test_bands_over_noise_seeds(base, tmp_path):
    """A seed axis repeats each point over noise streams: the seeds differ, the same seed
    gives the same bits, and the plot's band spans them."""
    from matplotlib.figure import Figure

    from cram.sweeps import plot

    noisy = cram.ExperimentConfig(base).to_dict()
    noisy["trial"]["sensors"]["noise"]["theta"] = 1e-4  # rad on the link angles
    axes = {"controller.epsilon": [0.01, 0.1], "trial.sensors.seed": {"range": [0, 3]}}
    res = run_sweep(Sweep(noisy, axes), ThreadPoolExecutor(2), out=tmp_path, progress=False)
    assert res.status == ["completed"] * 6
    error = res.metric("rms_tip_error")
    assert len(set(error[:3].tolist())) == 3  # three seeds, three noise streams
    again = run_sweep(Sweep(noisy, axes), ThreadPoolExecutor(1), progress=False)
    assert again.metrics["rms_tip_error"].tobytes() == res.metrics["rms_tip_error"].tobytes()
    fig = Figure()
    ax = fig.add_subplot()
    plot.metric_vs_axis(res, "controller.epsilon", ax=ax)
    (line,) = [line for line in ax.get_lines() if len(line.get_xdata()) == 2]
    assert list(line.get_ydata()) == pytest.approx([error[:3].mean() * 1e3, error[3:].mean() * 1e3])
    (band,) = ax.collections
    low, high = band.get_paths()[0].vertices[:, 1].min(), band.get_paths()[0].vertices[:, 1].max()
    assert low == pytest.approx(error.min() * 1e3) and high == pytest.approx(error.max() * 1e3)
    assert "mean over trial.sensors.seed" in ax.get_title()


def test_heatmap_cells_are_means(seeded):
    from matplotlib.figure import Figure

    from cram.sweeps import plot

    fig = Figure()
    ax = fig.add_subplot()
    plot.heatmap(seeded, "controller.epsilon", "controller.networks.*.layers", "rms_torque", ax=ax)
    grid = ax.get_images()[0].get_array()
    assert grid.shape == (2, 3)
    assert grid.mask[:, 0].all()  # the diverged column is blank
    eps, layers = seeded.axis("controller.epsilon"), seeded.axis("controller.networks.*.layers")
    torque = seeded.metric("rms_torque")
    completed = np.array(seeded.status) == "completed"
    for i, n in enumerate((5, 10)):
        for j, e in enumerate((0.01, 0.1), start=1):
            assert grid[i, j] == pytest.approx(torque[completed & (eps == e) & (layers == n)].mean())


def test_plot_sweep_command(seeded, capsys):
    pytest.importorskip("matplotlib")
    from matplotlib.image import imread

    folder = seeded.folder
    args = ["plot-sweep", str(folder), "--x", "controller.epsilon"]
    assert cli.main([*args, "--by", "controller.networks.*.layers", "--y", "peak_torque"]) == 0
    assert cli.main([*args, "--y", "controller.networks.*.layers", "--out", str(folder / "h.png")]) == 0
    written = [Path(line.split(": ", 1)[1]) for line in capsys.readouterr().out.splitlines()]
    assert written[0].name == "peak_torque-vs-controller-epsilon-by-controller-networks-layers-trial-last.png"
    for path in written:
        assert imread(path).shape[2] in (3, 4)
    assert cli.main([*args, "--y", "nonsense"]) == 2
    assert cli.main(["plot-sweep", str(folder), "--x", "controller.nope"]) == 2
    assert cli.main(["plot-sweep", str(folder / "missing"), "--x", "controller.epsilon"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 3 and "neither a metric" in err[0] and "not an axis of this sweep" in err[1]


def test_sweep_help(capsys):
    assert cli.main(["sweep", "--help"]) == 0
    out = capsys.readouterr().out
    for option in ("--executor", "--jobs", "--address", "--dry-run", "--quiet", "--retry-failed", "--trials"):
        assert option in out
    assert cli.main(["plot-sweep", "--help"]) == 0
    assert "--by" in capsys.readouterr().out
