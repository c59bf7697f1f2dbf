"""Running sweeps: the same bits from every executor and from `cram run`, resume after SIGKILL, Ctrl-C
and SIGTERM keep finished points, failed and diverged points, scripts without a main guard. Dask and
Ray are optional extras: without them their tests skip, except in CI (CI=true), where they fail."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import cram
from conftest import AXES, AXES_TOML, optional, write_sweep_file
from cram import cli
from cram.results import METRICS
from cram.sweeps import Sweep, SweepInterrupted, read_sweep, run_sweep
from cram.sweeps.executors import wrap_executor
from cram.sweeps.store import read_point_result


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


def test_a_sweep_script_without_the_main_guard_stops_with_one_line(tmp_path: Path):
    script = tmp_path / "unguarded.py"
    script.write_text(
        "import cram\n"
        "base = cram.ExperimentConfig.paper('E')\n"
        "cram.sweep(base, {'controller.epsilon': [0.01, 0.1]}, trials=1, jobs=2)\n"
        "print('not reached')\n",
        encoding="utf-8",
    )
    done = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=120, cwd=tmp_path
    )
    assert done.returncode != 0 and "not reached" not in done.stdout
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert "unguarded.py, line 3" in lines[0] and 'if __name__ == "__main__":' in lines[0]


def test_the_main_guard_check_accepts_a_guarded_call(tmp_path: Path):
    script = tmp_path / "guarded.py"
    script.write_text(
        "from cram.sweeps.processes import unguarded_main_line\n"
        "def main():\n"
        "    return unguarded_main_line()\n"
        "print('top', unguarded_main_line() is not None)\n"
        "if __name__ == '__main__':\n"
        "    print('guarded', main())\n",
        encoding="utf-8",
    )
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=60)
    assert done.stdout.split() == ["top", "True", "guarded", "None"], done.stdout + done.stderr
