"""Fault tests: what each surface does when the machine misbehaves — a worker killed mid-sweep,
an address-space limit, a torn file, a full disk, closed streams, non-finite numbers in saved
state. Each test is cheap (seconds), so CI runs them all."""

from __future__ import annotations

import errno
import os
import random
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import cram
from cram import _files, cli
from cram.sweeps import Sweep, read_sweep, run_sweep
from cram.sweeps.executors import Backend, LocalPool, WorkerDied
from cram.sweeps.runner import SweepWriteError

LINUX = sys.platform.startswith("linux")

#: A short task: a 1 s move and a 0.5 s hold.
BASE_TOML = """\
name = "tiny"
trials = 2

[trajectory]
kind = "point_to_point"
start = [0.3, 0.5]
goal = [0.4, 0.6]
move_time = 1.0
hold_time = 0.5
"""


@pytest.fixture(scope="module")
def base() -> dict:
    return cram.ExperimentConfig.from_toml(BASE_TOML).to_dict()


def run_cram(*args: str, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "cram", *args], capture_output=True, text=True, timeout=120, **kwargs
    )


# == a dead worker is a failed (or rerun) point, never a dead sweep ============================
def _die() -> None:
    os.kill(os.getpid(), signal.SIGKILL)


def _square(x: int) -> int:
    return x * x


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


def twelve_points(folder: Path) -> Sweep:
    """12 points of 8 trials each (~0.1 s a point): time to kill a worker part way."""
    (folder / "tiny.toml").write_text(BASE_TOML, encoding="utf-8")
    text = 'base = "tiny.toml"\ntrials = 8\n[axes]\n"controller.epsilon" = {logspace = [-2, -1, 12]}\n'
    (folder / "sweep.toml").write_text(text, encoding="utf-8")
    return Sweep.from_toml(folder / "sweep.toml")


@pytest.fixture(scope="module")
def undisturbed(tmp_path_factory) -> str:
    folder = tmp_path_factory.mktemp("undisturbed")
    run_sweep(twelve_points(folder), "local", jobs=2, out=folder / "out", progress=False)
    return (folder / "out" / "sweep.csv").read_text(encoding="utf-8")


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


def test_an_executor_that_refuses_work_fails_the_points_and_keeps_the_table(base, tmp_path):
    s = Sweep(base, {"controller.epsilon": [0.01, 0.1]})

    class Broken(ThreadPoolExecutor):
        def submit(self, fn, /, *args, **kwargs):
            raise RuntimeError("cannot schedule new futures after shutdown")

    with Broken(1) as pool:
        res = run_sweep(s, pool, out=tmp_path, progress=False)
    assert res.status == ["failed", "failed"]
    assert (tmp_path / "sweep.csv").is_file() and read_sweep(tmp_path).status == ["failed", "failed"]


# == a full disk ================================================================================
def test_a_full_disk_names_the_file_keeps_the_finished_points_and_exits_2(tmp_path, capsys, monkeypatch):
    from cram.sweeps import runner

    (tmp_path / "tiny.toml").write_text(BASE_TOML, encoding="utf-8")
    sweep_file = tmp_path / "sweep.toml"
    sweep_file.write_text(
        'base = "tiny.toml"\ntrials = 1\n[axes]\n"controller.epsilon" = [0.01, 0.02, 0.05, 0.1]\n',
        encoding="utf-8",
    )
    real = runner.write_point_result
    calls = []

    def fills_up(out, point, record):
        calls.append(point.key)
        if len(calls) >= 2:
            path = out / "points" / f"{point.key}.npz"
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        return real(out, point, record)

    monkeypatch.setattr(runner, "write_point_result", fills_up)
    out = tmp_path / "out"
    code = cli.main(["sweep", str(sweep_file), "--out", str(out), "--jobs", "2", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and "No space left on device" in err and f"{out / 'points'}" in err, err
    table = read_sweep(out)  # the table was still written, with every point that finished
    assert table.counts.get("completed", 0) >= 2 and len(table) == 4
    with pytest.raises(SweepWriteError):
        run_sweep(Sweep.from_toml(sweep_file), ThreadPoolExecutor(1), out=tmp_path / "again", progress=False)


# == torn files count as not done ===============================================================
def test_a_torn_point_file_is_run_again_and_a_torn_table_is_one_line(tmp_path, capsys):
    (tmp_path / "tiny.toml").write_text(BASE_TOML, encoding="utf-8")
    sweep_file = tmp_path / "sweep.toml"
    sweep_file.write_text('base = "tiny.toml"\ntrials = 1\n[axes]\n"controller.epsilon" = [0.01, 0.1]\n')
    out = tmp_path / "out"
    assert cli.main(["sweep", str(sweep_file), "--out", str(out), "--jobs", "1", "--quiet"]) == 0
    points = sorted((out / "points").glob("*.npz"))
    whole = points[0].read_bytes()
    points[0].write_bytes(whole[: len(whole) // 2])  # torn
    flipped = bytearray(points[1].read_bytes())
    flipped[len(flipped) // 2] ^= 0xFF  # one bit-flipped byte inside the compressed data
    points[1].write_bytes(bytes(flipped))
    capsys.readouterr()
    assert cli.main(["sweep", str(sweep_file), "--out", str(out), "--dry-run"]) == 0
    listing = capsys.readouterr().out
    assert listing.count("to run") >= 1, listing
    assert cli.main(["sweep", str(sweep_file), "--out", str(out), "--jobs", "1", "--quiet"]) == 0
    assert read_sweep(out).status == ["completed", "completed"]
    (out / "sweep.npz").write_bytes((out / "sweep.npz").read_bytes()[:100])
    capsys.readouterr()
    assert cli.main(["plot-sweep", str(out), "--x", "controller.epsilon"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "sweep.npz" in err and "torn or damaged" in err, err


# == files are written with the process umask ====================================================
@pytest.mark.skipif(os.name != "posix", reason="POSIX modes")
def test_every_file_a_sweep_writes_follows_the_umask(base, tmp_path):
    old = os.umask(0o022)
    try:
        run_sweep(Sweep(base, {"controller.epsilon": [0.1]}, trials=1), ThreadPoolExecutor(1), out=tmp_path)
        _files.write_text(tmp_path / "note.txt", "x")
    finally:
        os.umask(old)
    files = [p for p in tmp_path.rglob("*") if p.is_file()]
    assert len(files) >= 5
    assert {oct(p.stat().st_mode & 0o777) for p in files} == {"0o644"}, files


# == closed streams and narrow encodings ==========================================================
@pytest.mark.skipif(os.name != "posix", reason="closes a file descriptor in the child")
@pytest.mark.parametrize("fd", [1, 2])
def test_a_closed_stream_stops_no_command(tmp_path, fd):
    (tmp_path / "tiny.toml").write_text(BASE_TOML.replace("trials = 2", "trials = 1"), encoding="utf-8")
    sweep = tmp_path / "sweep.toml"
    sweep.write_text('base = "tiny.toml"\n[axes]\n"controller.epsilon" = [0.1]\n', encoding="utf-8")
    closed = dict(preexec_fn=lambda: os.close(fd))
    for args, code in [
        (["config", "E"], 0),
        (["run", str(tmp_path / "tiny.toml"), "--out", str(tmp_path / "run"), "--no-plots"], 0),
        (["sweep", str(sweep), "--out", str(tmp_path / "sweep"), "--jobs", "1"], 0),
        (["run", str(tmp_path / "missing.toml")], 2),
    ]:
        r = run_cram(*args, **closed)
        assert r.returncode == code, (args, r.stdout, r.stderr)
        assert "Traceback" not in r.stdout + r.stderr, (args, r.stderr)
    assert (tmp_path / "run" / "summary.csv").is_file() and (tmp_path / "sweep" / "sweep.csv").is_file()


def test_an_ascii_terminal_gets_escapes_not_a_crash():
    env = {**os.environ, "PYTHONIOENCODING": "ascii"}
    for args in (["info"], ["config", "E"]):
        r = run_cram(*args, env=env)
        assert r.returncode == 0 and "UnicodeEncodeError" not in r.stderr, (args, r.stderr)
    assert (
        "\\u" in run_cram("config", "E", env=env).stdout or "\\x" in run_cram("config", "E", env=env).stdout
    )


# == non-finite numbers save and load bit for bit ===============================================
#: Bounds that let a blow-up reach the floats' limits before the trial stops.
WIDE_BOUNDS = {"max_joint_error": 1e300, "max_rate": 1e300, "max_torque": 1e300}


def blowing_up(preset: str, gain: float) -> cram.ExperimentConfig:
    c = cram.ExperimentConfig.paper(preset, trials=1)
    controller = dict(c["controller"])
    if preset == "pd":
        controller.update(kp=[gain, gain], kd=[gain, gain])
    else:
        controller.update(beta=gain, g3=[2e4, 2e4])
    return c.replace(controller=controller, trial={**c["trial"], "bounds": WIDE_BOUNDS})


def history_bits(history: list[dict]) -> list[dict]:
    bits = lambda v: np.float64(v).tobytes() if isinstance(v, float) else v  # noqa: E731
    return [{k: bits(v) for k, v in m.items()} for m in history]


def test_a_checkpoint_with_non_finite_history_loads_bit_for_bit(tmp_path):
    # The torque's square overflows: rms_torque = inf; diverged before the hold: hold metrics NaN.
    learner = blowing_up("pd", 1e80).learner()
    learner.run(1)
    history = learner.history()
    assert history[0]["rms_torque"] == np.inf and np.isnan(history[0]["residual_vibration"])
    learner.save(tmp_path / "ck.cram")
    loaded = cram.Learner.load(tmp_path / "ck.cram")
    assert history_bits(loaded.history()) == history_bits(history)
    loaded.save(tmp_path / "again.cram")
    assert (tmp_path / "again.cram").read_bytes() == (tmp_path / "ck.cram").read_bytes()


# == undefined metrics are NaN, and one place tells diverged from failed ========================
def test_undefined_metrics_are_nan_never_a_perfect_score():
    ctl = cram.ElasticController.paper("E").build(cram.CatchingTask.paper(stop_y=0.1, hold_time=0.3))
    before = ctl.metrics()
    assert before["steps"] == 0
    undefined = ("rms_tip_error", "peak_torque", "residual_vibration", "rms_torque", "saturated_fraction")
    assert all(np.isnan(before[m]) for m in undefined), before


@pytest.mark.parametrize("preset, gain", [("pd", 1e8), ("A", 1e8), ("E", 1e6)])
def test_a_blown_up_state_is_diverged_under_every_controller(preset, gain):
    result = blowing_up(preset, gain).learner().run(1)
    assert result.status == ["diverged"], result.messages
    assert "t = " in result.messages[0]


# == memory: never an abort under an address-space limit ========================================
LIMIT = 2 << 30

MEMORY_CASES = {
    "task.sample": "cram.CatchingTask.paper().sample(np.zeros(40_000_000))",
    "arm.simulate": "cram.ElasticArm.paper().simulate(np.zeros(8), np.zeros((30_000_000, 2)), 1e-3)",
}

#: Inputs that once allocated gigabytes up front and now allocate nothing: they just run.
MEMORY_RUNS = {
    "env period": (
        "from cram.envs import ElasticArmCatchEnv as E\nenv = E(period=1e-6)\nenv.reset()\nenv.step([0, 1])"
    ),
}


def _limited(code: str) -> subprocess.CompletedProcess:
    import resource

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (LIMIT, LIMIT))

    return subprocess.run(
        [sys.executable, "-c", f"import numpy as np, cram\n{code}"],
        capture_output=True,
        text=True,
        timeout=120,
        preexec_fn=limit,
    )


@pytest.mark.skipif(not LINUX, reason="RLIMIT_AS as Linux applies it")
@pytest.mark.parametrize("case", sorted(MEMORY_CASES))
def test_under_a_2_gib_address_space_limit_the_api_raises_instead_of_aborting(case):
    r = _limited(MEMORY_CASES[case])
    assert r.returncode not in (-signal.SIGABRT, 134), r.stderr[-2000:]
    assert r.returncode == 1, (r.returncode, r.stderr[-2000:])
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith(("MemoryError", "cram._cram.ConfigError", "ValueError")), last
    assert "budget" in last or "MemoryError" in last or "at most" in last, last


@pytest.mark.skipif(not LINUX, reason="RLIMIT_AS as Linux applies it")
@pytest.mark.parametrize("case", sorted(MEMORY_RUNS))
def test_under_a_2_gib_address_space_limit_what_needs_little_runs(case):
    r = _limited(MEMORY_RUNS[case])
    assert r.returncode == 0, (r.returncode, r.stderr[-2000:])


@pytest.mark.skipif(not LINUX, reason="RLIMIT_AS as Linux applies it")
def test_under_a_2_gib_address_space_limit_cram_run_refuses_huge_and_endless_files(tmp_path):
    big = tmp_path / "big.toml"
    with open(big, "wb") as f:
        f.truncate(600 << 20)  # sparse: no disk used
    for target in (big, Path("/dev/zero")):
        code = f"import sys; from cram import cli; sys.exit(cli.main(['run', {str(target)!r}]))"
        r = _limited(code)
        assert r.returncode == 2, (target, r.returncode, r.stderr[-2000:])
        assert r.stderr.count("\n") == 1 and "longer than" in r.stderr, r.stderr


# == the Gymnasium environment ===================================================================
def test_the_env_refuses_what_it_cannot_run():
    gymnasium = pytest.importorskip("gymnasium")
    from cram.envs import ENV_ID, ElasticArmCatchEnv

    with pytest.raises(ValueError, match="render"):
        gymnasium.make(ENV_ID, render_mode="human")
    with pytest.raises(TypeError, match="ElasticArm"):
        ElasticArmCatchEnv(arm=cram.RigidArm.paper())
    with pytest.raises(ValueError, match="period"):
        ElasticArmCatchEnv(period=1e-7)  # 5.5e7 periods: refused before anything is allocated
    env = ElasticArmCatchEnv()
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0.0]))
    obs2, reward, terminated, truncated, _ = env.step(np.zeros(2))  # the NaN changed nothing
    assert np.isfinite(reward) and not terminated and not truncated
    # a diverged episode is over: the next step is an error, not a NaN reward
    while not terminated:
        _, reward, terminated, truncated, _ = env.step(np.ones(2))
        assert np.isfinite(reward) and not truncated
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2))


# == sweep axes: checked in linear time, capped, never overlapping ===============================
def test_a_huge_axis_is_refused_before_any_value_is_made(base):
    from cram.sweeps.spec import MAX_POINTS

    with pytest.raises(cram.ConfigError, match="more than the"):
        Sweep(base, {"controller.epsilon": {"range": [0, 1_000_000]}})
    with pytest.raises(cram.ConfigError, match="more than the"):
        Sweep(base, {"controller.epsilon": {"linspace": [0.1, 1.0, 10**9]}})
    with pytest.raises(cram.ConfigError, match="points, more than"):
        Sweep(base, {"controller.epsilon": {"linspace": [0.01, 0.1, 200]}, "trials": list(range(1, 201))})
    assert MAX_POINTS >= 1000


@pytest.mark.parametrize(
    "axes",
    [
        {"controller.epsilon": [0.01, 0.1], "controller": "BASE"},
        {"arm.tip_masses.1": [1.0, 2.0], "arm.tip_masses.*": [0.5, 1.5]},
        {"controller.networks.*.layers": [5, 10], "controller.networks.0.layers": [7, 8]},
    ],
)
def test_overlapping_axes_are_refused_naming_both(base, axes):
    axes = {k: [base["controller"]] if v == "BASE" else v for k, v in axes.items()}
    with pytest.raises(cram.ConfigError, match="overlap") as e:
        Sweep(base, axes)
    first, second = list(axes)
    assert repr(first) in str(e.value) and repr(second) in str(e.value)


def test_zipped_axes_may_repeat_values_but_not_points(base):
    s = Sweep(base, {"controller.epsilon": [0.01, 0.01, 0.1], "controller.beta": [0.5, 1, 1]}, combine="zip")
    assert [p.values for p in s.points] == [(0.01, 0.5), (0.01, 1), (0.1, 1)]
    assert len({p.key for p in s.points}) == 3
    with pytest.raises(cram.ConfigError, match="the same"):
        Sweep(base, {"controller.epsilon": [0.01, 0.01], "controller.beta": [1, 1]}, combine="zip")
    with pytest.raises(cram.ConfigError, match="listed twice"):
        Sweep(base, {"controller.epsilon": [0.01, 0.01]})


def test_a_logspace_past_the_floats_names_its_axis(base):
    with pytest.raises(cram.ConfigError, match="'controller.epsilon'.*logspace"):
        Sweep(base, {"controller.epsilon": {"logspace": [0, 400, 3]}})


# == cluster executors: a dead address fails fast; SIGTERM keeps the table ======================
def _sweep_files(folder: Path, trials: int = 1, points: int = 2) -> Path:
    (folder / "tiny.toml").write_text(BASE_TOML, encoding="utf-8")
    path = folder / "sweep.toml"
    axis = f'"controller.epsilon" = {{logspace = [-2, -1, {points}]}}'
    path.write_text(f'base = "tiny.toml"\ntrials = {trials}\n[axes]\n{axis}\n', encoding="utf-8")
    return path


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


# == two threads ==================================================================================
def test_a_controller_saved_in_one_thread_steps_in_another(tmp_path):
    ctl = cram.ElasticController.paper("E").build(cram.CatchingTask.paper(stop_y=0.1, hold_time=0.3))
    arm = cram.ElasticArm.paper()
    errors: list[BaseException] = []
    stop = threading.Event()

    def saver() -> None:
        try:
            while not stop.is_set():
                ctl.save(tmp_path / "ctl.cram")  # writes with the GIL released
        except BaseException as e:  # noqa: BLE001 - reported below
            errors.append(e)

    thread = threading.Thread(target=saver)
    thread.start()
    try:
        x = ctl.initial_state()
        for k in range(400):
            x = arm.step(x, ctl.step(k * ctl.period, x), ctl.period)
    except RuntimeError as e:
        errors.append(e)
    finally:
        stop.set()
        thread.join()
    assert not errors, errors
    assert cram.Controller.load(tmp_path / "ctl.cram").stored_cells <= ctl.stored_cells


# == no stale results, plain messages ============================================================
def test_a_run_leaves_no_figure_of_an_earlier_run(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    from cram._render import RUN_FIGURES

    config = tmp_path / "tiny.toml"
    config.write_text(BASE_TOML.replace("trials = 2", "trials = 1"), encoding="utf-8")
    out = tmp_path / "out"
    assert cli.main(["run", str(config), "--out", str(out), "--quiet"]) == 0
    figures = {p.name for p in out.glob("*.png")}
    assert figures and figures <= set(RUN_FIGURES)  # every figure a run writes is listed
    assert cli.main(["run", str(config), "--out", str(out), "--quiet", "--no-plots"]) == 0
    assert not list(out.glob("*.png"))


def test_messages_name_the_file_and_print_what_was_written(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    (tmp_path / "z.toml").write_text('preset = "Z"\n[axes]\n"controller.epsilon" = [0.01, 0.1]\n')
    assert cli.main(["sweep", str(tmp_path / "z.toml"), "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert "z.toml" in err and "unknown preset" in err, err
    (tmp_path / "tiny.toml").write_text(BASE_TOML.replace("trials = 2", "trials = 1"), encoding="utf-8")
    name = 'name = "a\\u001b[31mred\\r\\nline"\n'
    path = tmp_path / "s.toml"
    path.write_text(f'{name}base = "tiny.toml"\n[axes]\n"controller.epsilon" = [0.01, 0.1]\n')
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "o"), "--jobs", "1"]) == 0
    shown = capsys.readouterr().out
    assert "\x1b" not in shown and "\r" not in shown and "a\\x1b[31mred\\r\\nline" in shown, shown
    assert (
        cli.main(
            ["plot-sweep", str(tmp_path / "o"), "--x", "controller.epsilon", "--out", str(tmp_path / "fig")]
        )
        == 0
    )
    assert capsys.readouterr().out.strip() == f"wrote: {tmp_path / 'fig.png'}"
    assert (tmp_path / "fig.png").is_file()
