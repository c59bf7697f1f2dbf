"""Sweep executors: a dead worker fails (or reruns) its point, never the sweep; an executor that
refuses work; a dead cluster address; SIGTERM under Ray."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import Future, ThreadPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import pytest

from conftest import LINUX, run_cram, short_move_toml
from cram.sweeps import Sweep, read_sweep, run_sweep
from cram.sweeps.executors import Backend, LocalPool, WorkerDied
from cram.sweeps.store import read_point_result


def _die() -> None:
    os.kill(os.getpid(), signal.SIGKILL)


def _square(x: int) -> int:
    return x * x


def twelve_points(folder: Path) -> Sweep:
    """12 points of 8 trials each (~0.1 s a point): time to kill a worker part way."""
    (folder / "tiny.toml").write_text(short_move_toml(trials=2), encoding="utf-8")
    text = 'base = "tiny.toml"\ntrials = 8\n[axes]\n"controller.epsilon" = {logspace = [-2, -1, 12]}\n'
    (folder / "sweep.toml").write_text(text, encoding="utf-8")
    return Sweep.from_toml(folder / "sweep.toml")


@pytest.fixture(scope="module")
def undisturbed(tmp_path_factory) -> str:
    folder = tmp_path_factory.mktemp("undisturbed")
    run_sweep(twelve_points(folder), "local", jobs=2, out=folder / "out", progress=False)
    return (folder / "out" / "sweep.csv").read_text(encoding="utf-8")


def _sweep_files(folder: Path, trials: int = 1, points: int = 2) -> Path:
    (folder / "tiny.toml").write_text(short_move_toml(trials=2), encoding="utf-8")
    path = folder / "sweep.toml"
    axis = f'"controller.epsilon" = {{logspace = [-2, -1, {points}]}}'
    path.write_text(f'base = "tiny.toml"\ntrials = {trials}\n[axes]\n{axis}\n', encoding="utf-8")
    return path


@pytest.mark.hardening
def test_a_killed_worker_fails_only_the_call_it_ran():
    pool = LocalPool(2)
    try:
        doomed = pool.submit(_die)
        others = [pool.submit(_square, k) for k in range(6)]
        with pytest.raises(WorkerDied, match="killed by signal 9"):
            doomed.result(60)
        assert [f.result(60) for f in others] == [k * k for k in range(6)]
        assert pool.submit(_square, 7).result(60) == 49  # a new worker took the dead one's place
    finally:
        pool.shutdown()


@pytest.mark.hardening
@pytest.mark.skipif(not LINUX, reason="kills a process by its id")
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_sweep_with_a_worker_killed_at_random_completes_its_table(tmp_path, undisturbed, seed):
    rng = random.Random(seed)
    sweep, out = twelve_points(tmp_path), tmp_path / "out"
    pool = LocalPool(2)
    backend = Backend(pool, lambda: 2, lambda abandon: pool.shutdown(), "local (2)")
    killed: list[int] = []

    def kill_one() -> None:
        # after 1 to 8 finished points, a random one of the workers running a point
        target = rng.randint(1, 8)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            running = pool.running_pids
            if len(list((out / "points").glob("*.npz"))) >= target and running:
                pid = rng.choice(running)
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
                return
            time.sleep(0.005)

    killer = threading.Thread(target=kill_one)
    killer.start()
    try:
        results = run_sweep(sweep, backend, out=out, progress=False)
    finally:
        killer.join()
        pool.shutdown()
    assert killed, "no worker was killed"
    assert pool.lost >= 1  # it was running a point, which ran again
    assert results.status == ["completed"] * 12
    # every point, the killed one too (run again), bitwise the undisturbed run's
    assert (out / "sweep.csv").read_text(encoding="utf-8") == undisturbed


@pytest.mark.hardening
def test_a_point_that_keeps_losing_its_worker_is_failed_and_the_rest_run(base):
    s = Sweep(base, {"controller.epsilon": [0.01, 0.1]})
    tries = []

    class KillsTheFirst(ThreadPoolExecutor):
        def submit(self, fn, /, *args, **kwargs):
            if args[0]["controller"]["epsilon"] == 0.01:
                tries.append(1)
                future: Future = Future()
                future.set_exception(
                    WorkerDied("worker process 1 was killed by signal 9 while running this point")
                )
                return future
            return super().submit(fn, *args, **kwargs)

    with KillsTheFirst(1) as pool:
        res = run_sweep(s, pool, progress=False)
    assert res.status == ["failed", "completed"] and len(tries) == 2  # run once more, then failed
    assert "killed by signal 9" in res.messages[0]


@pytest.mark.hardening
def test_an_executor_that_refuses_work_fails_the_points_and_keeps_the_table(base, tmp_path):
    s = Sweep(base, {"controller.epsilon": [0.01, 0.1]})

    class Broken(ThreadPoolExecutor):
        def submit(self, fn, /, *args, **kwargs):
            raise RuntimeError("cannot schedule new futures after shutdown")

    with Broken(1) as pool:
        res = run_sweep(s, pool, out=tmp_path, progress=False)
    assert res.status == ["failed", "failed"]
    assert (tmp_path / "sweep.csv").is_file() and read_sweep(tmp_path).status == ["failed", "failed"]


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


@pytest.mark.hardening
@pytest.mark.parametrize("executor, module", [("ray", "ray"), ("dask", "distributed")])
def test_a_dead_cluster_address_fails_at_once_with_one_line(tmp_path, executor, module):
    pytest.importorskip(module)
    path = _sweep_files(tmp_path)
    started = time.monotonic()
    r = run_cram(
        "sweep", str(path), "--executor", executor, "--address", "127.0.0.1:1", "--out", str(tmp_path / "o")
    )
    assert time.monotonic() - started < 60
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert r.stderr.startswith("cram: error: cannot reach") and "127.0.0.1:1" in r.stderr, r.stderr
    assert not (tmp_path / "o" / "points").exists()


@pytest.mark.hardening
@pytest.mark.slow
@pytest.mark.skipif(not LINUX, reason="signals a child process")
def test_sigterm_under_ray_keeps_the_table(tmp_path):
    pytest.importorskip("ray")
    path, out = _sweep_files(tmp_path, trials=20, points=12), tmp_path / "out"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "cram",
            "sweep",
            str(path),
            "--executor",
            "ray",
            "--jobs",
            "2",
            "--out",
            str(out),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 240  # a local Ray starts in seconds to a minute
        while len(list((out / "points").glob("*.npz"))) < 1:
            assert time.monotonic() < deadline and proc.poll() is None, proc.communicate()
            time.sleep(0.2)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    table = read_sweep(out)
    assert len(table) == 12 and table.counts.get("completed", 0) >= 1, table.counts
