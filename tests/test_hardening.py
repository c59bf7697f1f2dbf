"""Hardening: no input aborts the process, panics, hangs past Ctrl-C or loses results.

Each test pins one class of failure: sizes checked as the memory and work they imply
together, checkpoints rebuilt from their config, long native work that hears Ctrl-C, CLI errors
on one line, atomic result files, stale temporary files, a busy learner, silent nonsense made
errors, messages that name the field and the line. The fuzzers of crafted files are in
``test_fuzz_files.py``.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import cram
from cram.progress import Progress

sys.path.insert(0, str(Path(__file__).parent))
from filecraft import frame_checkpoint, read_checkpoint_json  # noqa: E402

# The catching task with a short final hold: trials of 5650 periods, about 20 ms.
SHORT_TASK = {"hold_time": 0.1}
# PD on the paper's task at the most substeps a period takes: minutes per trial, so a test
# that ends quickly shows that the trial was stopped, not finished.
LONG_TRIAL = {"substeps": 65536}


def short_config(name: str = "short", preset: str = "E", **overrides) -> cram.ExperimentConfig:
    return cram.ExperimentConfig.paper(
        preset, **{"name": name, "trials": 1, "trajectory": SHORT_TASK, **overrides}
    )


def child(code: str, timeout: float = 60.0, **kwargs) -> subprocess.CompletedProcess:
    """Run `code` in a fresh interpreter (an abort or a hang cannot take the suite with it)."""
    script = "import signal; signal.signal(signal.SIGINT, signal.default_int_handler)\n" + textwrap.dedent(
        code
    )
    return subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=timeout, **kwargs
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


# == 1. sizes: one budget for memory and work ===================================================
def test_huge_outputs_give_a_clean_error_not_an_abort():
    """Was: `memory allocation of … bytes failed`, SIGABRT."""
    result = outcome("cram.Cram(2, 2, 10**6, [1, 1])")
    assert result.startswith("RAISED ValueError ConfigError"), result
    assert "max_cells" in result and "outputs" in result and "budget" in result, result


def test_sizes_are_checked_together():
    # Each size alone is plausible; together they are not.
    with pytest.raises(cram.ConfigError, match="budget"):
        cram.Cram(6, 400, 400, [1.0] * 6, max_cells=1 << 22)
    cram.Cram(6, 4, 2, [1.0] * 6, max_cells=1 << 22)  # the same cells, small: fine


def test_trial_work_has_a_budget():
    """Was: `trial.substeps = 10**9` accepted (days a trial)."""
    with pytest.raises(cram.ConfigError, match="substeps"):
        cram.ExperimentConfig.paper("E", trial={"substeps": 10**9}).learner()
    with pytest.raises(cram.ConfigError, match="substeps"):
        cram.ExperimentConfig.paper("E", trial={"period": 1e-5, "substeps": 60000}).learner()


def test_arm_step_substeps_have_a_budget():
    """Was: `arm.step(..., substeps=10**9)` held the GIL for a minute."""
    result = outcome(
        "cram.ElasticArm.paper().step(np.zeros(8), np.zeros(2), 1e-3, substeps=10**9)", timeout=20
    )
    assert result.startswith("RAISED ValueError") and "substeps" in result, result


def test_simulate_work_has_a_budget():
    code = "cram.ElasticArm.paper().simulate(np.zeros(8), np.zeros((100_000, 2)), 1e-3, substeps=60_000)"
    result = outcome(code, timeout=20)
    assert result.startswith("RAISED ValueError") and "substeps" in result, result


# == 2. checkpoints: rebuilt from their config ==================================================
@pytest.fixture(scope="module")
def small_checkpoint(tmp_path_factory) -> Path:
    learner = short_config(trials=2).learner()
    learner.run(trials=2)
    path = tmp_path_factory.mktemp("ckpt") / "small.ckpt"
    learner.save(path)
    return path


def tampered(tmp_path: Path, source: Path, edit) -> Path:
    doc = read_checkpoint_json(source.read_bytes())
    edit(doc)
    out = tmp_path / "tampered.ckpt"
    out.write_bytes(frame_checkpoint(doc))
    return out


def neuro(doc):
    return doc["state"]["Elastic"]["Neuroadaptive"]


@pytest.mark.parametrize(
    "edit, field",
    [
        (lambda d: neuro(d)["config"].__setitem__("beta", 7.0), "beta"),
        (lambda d: neuro(d)["config"]["g1"].__setitem__(0, 9.0), "g1"),
        (lambda d: neuro(d)["networks"][0]["config"].__setitem__("layers", 7), "layers"),
        (lambda d: neuro(d)["networks"][1]["config"].__setitem__("sigma", 0.5), "sigma"),
        (lambda d: neuro(d)["networks"][2]["config"].__setitem__("outputs", 10**6), "outputs"),
        (lambda d: neuro(d)["sites"]["gamma1"].__setitem__("cells", [10**9] * 3), None),
    ],
    ids=["gain", "gain-vector", "network-layers", "network-sigma", "network-outputs-huge", "sites"],
)
def test_checkpoint_state_is_checked_against_its_config(tmp_path, small_checkpoint, edit, field):
    """Was: a checkpoint whose stored controller disagreed with its config loaded, and ran with
    other gains than `config()` reports, or aborted on the sizes it asked for."""
    # The crafting round-trips: only the edit makes the file bad.
    untouched = cram.Learner.load(tampered(tmp_path, small_checkpoint, lambda doc: None))
    assert untouched.trials_run == 2
    assert untouched.run_trial()[0] == cram.Learner.load(small_checkpoint).run_trial()[0]
    path = tampered(tmp_path, small_checkpoint, edit)
    code = f"""
        learner = cram.Learner.load({str(path)!r})
        learner.run_trial()
        print("loaded", learner.config()["controller"]["beta"])
    """
    result = outcome(code)
    if field is None:  # derived data: rebuilt, so the file loads and runs
        assert result == "OK", result
    else:
        assert result.startswith("RAISED ValueError CheckpointError"), result
        assert field in result, result


# == 3. long native work hears Ctrl-C ===========================================================
def test_ctrl_c_stops_a_trial_in_progress():
    """Was: Ctrl-C waited for the end of the trial (here minutes)."""
    code = f"""
        import os, threading, time, cram
        config = cram.ExperimentConfig.paper("pd", trials=3, trial={LONG_TRIAL!r})
        learner = config.learner()
        threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGINT)).start()
        t0 = time.monotonic()
        result = learner.run(trials=3)
        print("stopped", result.interrupted, result.trials, learner.trials_run, learner.history())
    """
    proc = child(code, timeout=30)
    assert proc.returncode == 0, proc.stderr
    assert "stopped True 0 0 []" in proc.stdout, proc.stdout


def test_stop_event_stops_a_trial_in_another_thread_and_keeps_the_learner():
    learner = cram.ExperimentConfig.paper("pd", trial=LONG_TRIAL).learner()
    stop = threading.Event()
    out: list = []
    worker = threading.Thread(target=lambda: out.append(learner.run_trial(stop=stop)))
    worker.start()
    time.sleep(0.3)
    assert worker.is_alive()
    stop.set()
    worker.join(timeout=20)  # a hang guard, not a speed target
    assert not worker.is_alive(), "the trial did not stop"
    metrics, log = out[0]
    assert metrics["status"] == "interrupted" and log is None
    assert learner.trials_run == 0 and learner.history() == []


def test_ctrl_c_stops_a_long_simulation():
    """Was: `simulate` ran to its end, deaf to Ctrl-C."""
    code = """
        import os, threading, numpy as np, cram
        arm = cram.ElasticArm.paper()
        threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT)).start()
        try:
            arm.simulate(np.zeros(8), np.zeros((1_000_000, 2)), 1e-3, substeps=1000)
            print("finished")
        except KeyboardInterrupt:
            print("interrupted")
    """
    proc = child(code, timeout=30)
    assert proc.stdout.strip() == "interrupted", (proc.stdout, proc.stderr)


def test_a_trial_stopped_midway_leaves_the_learner_as_before(tmp_path):
    """Was: a stop waited for the end of the trial, which then counted."""
    learner = short_config(trial={"substeps": 4096}).learner()  # seconds a trial
    learner.save(tmp_path / "before.ckpt")
    stop = threading.Event()
    threading.Timer(0.3, stop.set).start()
    result = learner.run(trials=1, stop=stop)
    assert result.interrupted and result.trials == 0 and learner.trials_run == 0
    learner.save(tmp_path / "after.ckpt")
    # Nothing of the stopped trial stays: a resumed run is the run never interrupted.
    assert (tmp_path / "after.ckpt").read_bytes() == (tmp_path / "before.ckpt").read_bytes()


def test_interrupted_run_keeps_the_log_of_its_last_finished_trial():
    """Was: after a stop, `keep=-1` named a trial that never ran, and the figures of the last
    trial were silently skipped."""
    learner = short_config().learner()
    stop = threading.Event()

    class StopAfterThree(Progress):
        def update(self, name, done, value=None):
            if done == 3:
                stop.set()

    result = learner.run(trials=10, keep=(1, -1), stop=stop, progress=StopAfterThree({}, enabled=False))
    assert result.interrupted and result.trials == 3
    assert sorted(result.logs) == [1, 3]
    assert result.trial(-1).trial == 3


def write_config(path: Path, config: cram.ExperimentConfig) -> Path:
    path.write_text(config.to_toml(), encoding="utf-8")
    return path


def cram_cli(*args: str, timeout: float = 120, **kwargs) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "cram", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kwargs,
    )


def restore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to a child process")
def test_cram_run_ctrl_c_stops_trials_in_progress(tmp_path):
    """Was: `cram run` ignored Ctrl-C until every running trial finished."""
    cfg = write_config(tmp_path / "long.toml", cram.ExperimentConfig.paper("pd", trials=2, trial=LONG_TRIAL))
    proc = cram_cli(
        "run", str(cfg), "--out", str(tmp_path / "out"), "--no-plots", "--quiet", preexec_fn=restore_sigint
    )
    try:
        time.sleep(2.0)
        assert proc.poll() is None
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)  # a hang guard
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, err
    assert "Traceback" not in err, err
    assert (tmp_path / "out" / "config.toml").exists()


def test_second_ctrl_c_while_waiting_for_workers_keeps_finished_results():
    """Was: a second Ctrl-C while `run_experiments` waited for its workers lost every result."""
    code = f"""
        import os, threading, time, cram
        from cram.experiment import run_experiments
        real_run = cram.Learner.run

        def slow_run(self, trials, *, stop=None, **kw):
            result = real_run(self, 1, **kw)
            while not stop.is_set():
                time.sleep(0.01)
            time.sleep(1.5)  # still busy when the second Ctrl-C comes
            return result

        cram.Learner.run = slow_run
        task = {SHORT_TASK!r}
        configs = [cram.ExperimentConfig.paper("pd", name=n, trials=1, trajectory=task) for n in "ab"]

        def ctrl_c_twice():
            time.sleep(0.8)
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.5)
            os.kill(os.getpid(), signal.SIGINT)

        threading.Thread(target=ctrl_c_twice).start()
        results = run_experiments(configs, jobs=2, progress=False)
        rs = results.values()
        print("kept", sorted(results), [r.trials for r in rs], all(r.interrupted for r in rs))
    """
    proc = child(code, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "kept ['a', 'b'] [1, 1] True" in proc.stdout, (proc.stdout, proc.stderr)


# == 4. CLI errors: one line, exit 2 ============================================================
def run_cli(*args: str, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "cram", *args], capture_output=True, text=True, timeout=300, **kwargs
    )


def assert_one_line_error(proc: subprocess.CompletedProcess) -> str:
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("cram: error: "), proc.stderr
    return lines[0]


def test_cli_non_utf8_config_is_one_line(tmp_path):
    """Was: a UnicodeDecodeError traceback."""
    path = tmp_path / "latin1.toml"
    path.write_bytes('name = "caf\xe9"\ntrials = 1\n'.encode("latin-1"))
    line = assert_one_line_error(run_cli("run", str(path), "--out", str(tmp_path / "out")))
    assert "latin1.toml" in line and "UTF-8" in line and "line 1" in line, line


def limit_file_size() -> None:
    import resource

    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # writes past the limit fail with EFBIG
    resource.setrlimit(resource.RLIMIT_FSIZE, (16_384, 16_384))


@pytest.mark.skipif(sys.platform == "win32", reason="RLIMIT_FSIZE")
def test_cli_full_disk_is_one_line_and_keeps_the_old_results(tmp_path):
    """Was: a 35-line traceback and a truncated results.npz (a full disk, simulated here by a
    file-size limit)."""
    cfg = write_config(tmp_path / "short.toml", short_config())
    out = tmp_path / "out"
    first = run_cli("run", str(cfg), "--out", str(out), "--no-plots", "--quiet")
    assert first.returncode == 0, first.stderr
    before = (out / "results.npz").read_bytes()
    assert len(before) > 16_384
    second = run_cli("run", str(cfg), "--out", str(out), "--no-plots", "--quiet", preexec_fn=limit_file_size)
    line = assert_one_line_error(second)
    assert "results.npz" in line, line
    assert (out / "results.npz").read_bytes() == before
    assert sorted(p.name for p in out.iterdir()) == [
        "config.toml",
        "results.npz",
        "summary.csv",
        "summary.md",
    ]


def test_cli_bad_value_is_one_line(tmp_path):
    cfg = write_config(tmp_path / "c.toml", short_config())
    text = cfg.read_text().replace("beta = 1.0", 'beta = "one"')
    cfg.write_text(text)
    line = assert_one_line_error(run_cli("run", str(cfg), "--out", str(tmp_path / "out")))
    assert "controller.beta" in line, line


# == 5. result files are atomic; stale temporaries are removed =================================
def test_every_result_file_is_written_atomically(tmp_path, monkeypatch):
    from cram import _files, report

    written: list[str] = []
    real = _files._cram.write_atomic

    def spy(p, d, durable=True):
        written.append(Path(p).name)
        real(p, d, durable)

    monkeypatch.setattr(_files._cram, "write_atomic", spy)
    results = {"short": short_config().learner().run(trials=1, keep=[1])}
    report.write_results_npz(results, tmp_path / "results.npz")
    report.write_summary_csv(results, tmp_path / "summary.csv")
    report.write_summary_md(results, tmp_path / "summary.md")
    cram.experiment.save_configs([short_config()], tmp_path / "config.toml")
    assert written == ["results.npz", "summary.csv", "summary.md", "config.toml"]


@pytest.mark.skipif(not Path("/proc/self").exists(), reason="needs /proc to tell a dead process")
def test_stale_temporary_files_of_killed_saves_are_removed(tmp_path):
    """Was: a kill during a save left its temporary file forever (31 of 100 kills)."""
    target = tmp_path / "big.ckpt"
    code = f"""
        import cram
        learner = cram.ExperimentConfig.paper("E", trials=1).learner()
        learner.run(trials=1)
        print("ready", flush=True)
        while True:
            learner.save({str(target)!r})
    """
    script = "import signal; signal.signal(signal.SIGINT, signal.default_int_handler)\n" + textwrap.dedent(
        code
    )
    left = []
    for _ in range(40):
        proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(0.05 + 0.01 * (len(left) % 5))
        proc.kill()
        proc.wait()
        proc.stdout.close()
        left = [p for p in tmp_path.iterdir() if p.name != target.name]
        if left:
            break
    assert left, "no kill landed inside a save in 40 tries"
    short_config().learner().save(target)
    assert [p.name for p in tmp_path.iterdir()] == [target.name]


def test_a_legal_250_byte_file_name_can_be_saved(tmp_path):
    """Was: `File name too long`: the temporary name was the target's plus a suffix."""
    path = tmp_path / ("c" * 250)
    learner = short_config().learner()
    learner.save(path)
    assert cram.Learner.load(path).trials_run == 0
    net = cram.Cram(6, 4, 2, [1.0] * 6)
    net.save(tmp_path / ("n" * 250))
    assert cram.Cram.load(tmp_path / ("n" * 250)).stored_cells == 0


# == 6. a learner busy in another thread ========================================================
def test_read_only_calls_work_while_a_trial_runs_and_others_are_busy(tmp_path):
    """Was: "Already (mutably) borrowed", also for read-only calls while a trial ran."""
    learner = cram.ExperimentConfig.paper("pd", trial=LONG_TRIAL).learner()
    stop = threading.Event()
    worker = threading.Thread(target=learner.run_trial, kwargs={"stop": stop})
    worker.start()
    try:
        time.sleep(0.3)
        assert worker.is_alive()
        assert learner.trials_run == 0 and learner.history() == []
        assert learner.config()["controller"]["kind"] == "motor_pd"
        assert learner.stored_cells == 0 and learner.weight_norm == 0.0
        assert "Learner" in repr(learner)
        with pytest.raises(cram.BusyError, match="busy"):
            learner.run_trial()
        with pytest.raises(cram.BusyError, match="busy"):
            learner.save(tmp_path / "busy.ckpt")
    finally:
        stop.set()
        worker.join(timeout=20)
    assert not worker.is_alive()
    assert issubclass(cram.BusyError, RuntimeError)


# == 7. silent nonsense becomes an error ========================================================
def test_period_longer_than_the_task_is_an_error():
    """Was: `completed`, with every metric 0.0."""
    with pytest.raises(cram.ConfigError, match="trial.period"):
        short_config(trial={"period": 10.0}).learner()


def test_nul_in_a_name_is_an_error():
    """Was: a results.npz whose entries were all named the same."""
    with pytest.raises(cram.ConfigError, match="name"):
        short_config(name="a\x00b").learner()


def test_save_none_is_a_type_error(tmp_path, monkeypatch):
    """Was: a file called `None`."""
    monkeypatch.chdir(tmp_path)
    learner = short_config().learner()
    with pytest.raises(TypeError, match="path"):
        learner.save(None)  # type: ignore[arg-type]
    assert not (tmp_path / "None").exists()


@pytest.mark.parametrize("cls, other", [(cram.ElasticArm, "rigid"), (cram.RigidArm, "elastic")])
def test_from_params_checks_the_kind(cls, other):
    """Was: any `kind` accepted."""
    params = cls.paper().params()
    assert cls.from_params(params).params() == params
    params["kind"] = other
    with pytest.raises(cram.ConfigError, match="kind"):
        cls.from_params(params)


def test_complex_arrays_are_refused():
    """Was: the imaginary part dropped with only a warning."""
    arm = cram.ElasticArm.paper()
    with pytest.raises(ValueError, match="torque.*real"):
        arm.step(np.zeros(8), np.array([1 + 1j, 0]), 1e-3)
    with pytest.raises(ValueError, match="torques.*real"):
        arm.simulate(np.zeros(8), np.zeros((3, 2), dtype=complex), 1e-3)
    with pytest.raises(ValueError, match="state.*real"):
        arm.step([0j] * 8, [0.0, 0.0], 1e-3)


def test_learn_with_an_overflowing_rate_is_an_error():
    """Was: the update skipped without a word."""
    net = cram.Cram(6, 4, 2, [3.0, 3.0, 0.2, 0.2, 1.0, 1.0])
    with pytest.raises(ValueError, match="rate"):
        net.learn(np.zeros(6), np.zeros(4), [1e300, 1.0], 1e300)
    net.learn(np.zeros(6), np.zeros(4), [1.0, 1.0], 0.5)
    assert net.weight_norm > 0


# == 8. messages name the field and the line ====================================================
def edited_toml(old: str, new: str) -> tuple[str, int]:
    text = short_config().to_toml()
    lines = text.splitlines()
    index = next(i for i, line in enumerate(lines) if line.startswith(old))
    lines[index] = new
    return "\n".join(lines) + "\n", index + 1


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


def test_nan_in_toml_names_the_field():
    """Was: "invalid type: null"."""
    text, line = edited_toml("beta = ", "beta = nan")
    with pytest.raises(cram.ConfigError) as info:
        cram.load_configs(text)
    message = str(info.value)
    assert "null" not in message and "`controller.beta`" in message and f"line {line}" in message, message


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
