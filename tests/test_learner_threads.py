"""A learner in threads and under interrupts: stop events, Ctrl-C in and between trials, learners in
parallel threads, a busy learner, run_experiments in parallel."""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

import cram
from conftest import (
    LONG_TRIAL,
    SHORT_TASK,
    assert_same_results,
    in_threads,
    paper_learner,
    short_config,
)
from cram.progress import Progress
from cram.results import LOG_FIELDS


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
                               cram.Neuroadaptive.paper("E"))
        {}
        result = learner.run(trials=1000)
        print("trials", len(result.status), learner.trials_run, result.interrupted, flush=True)
        """
    ).format(before_run)


SIGINT_SCRIPT = sigint_script('print("started", flush=True)')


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


def child(code: str, timeout: float = 60.0, **kwargs) -> subprocess.CompletedProcess:
    """Run `code` in a fresh interpreter (an abort or a hang cannot take the suite with it)."""
    script = "import signal; signal.signal(signal.SIGINT, signal.default_int_handler)\n" + textwrap.dedent(
        code
    )
    return subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=timeout, **kwargs
    )


@pytest.mark.hardening
def test_stop_event_interrupts_a_run():
    learner = paper_learner("E")
    stop = threading.Event()
    box: dict[str, cram.Results] = {}
    # A silent board tells when the first trial has finished, however loaded the machine.
    board = Progress({learner.name: 1000}, enabled=False)
    run = lambda: box.update(result=learner.run(trials=1000, stop=stop, keep=[1], progress=board))  # noqa: E731
    worker = threading.Thread(target=run)
    worker.daemon = True
    worker.start()
    deadline = time.monotonic() + 60.0
    while board.done[learner.name] < 1 and time.monotonic() < deadline:
        threading.Event().wait(0.01)
    assert board.done[learner.name] >= 1, "no trial finished within 60 s"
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


@pytest.mark.hardening
def test_stop_event_set_before_the_run():
    stop = threading.Event()
    stop.set()
    learner = paper_learner("E")
    result = learner.run(trials=5, stop=stop)
    assert result.interrupted and result.trials == 0 and learner.trials_run == 0


@pytest.mark.hardening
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


@pytest.mark.hardening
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


@pytest.mark.hardening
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

    in_threads(run, [(s,) for s in schemes])
    assert not errors, errors
    for s in schemes:
        assert_same_results(threaded[s], sequential[s])
        for f in LOG_FIELDS:
            assert np.array_equal(threaded[s].trial(3).arrays[f], sequential[s].trial(3).arrays[f]), (s, f)
    # and the schemes differ from one another (the comparison is not vacuous)
    assert len({float(sequential[s].rms_tip_error[0]) for s in schemes}) == 3


@pytest.mark.hardening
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

    in_threads(run, [() for _ in range(2)])
    for o in outcomes:
        if isinstance(o, BaseException):
            assert isinstance(o, cram.BusyError) and "busy" in str(o), repr(o)
    done = [o for o in outcomes if isinstance(o, int)]
    assert done, outcomes
    assert learner.trials_run == max(done) and learner.trials_run in (2, 4)


@pytest.mark.hardening
def test_run_experiments_in_parallel_matches_sequential():
    configs = [cram.ExperimentConfig.paper(s, trials=2) for s in ("D", "E")]
    parallel = cram.run_experiments(configs, jobs=2, progress=False, keep=())
    for c in configs:
        alone = c.learner().run(trials=2, keep=())
        assert_same_results(parallel[c.name], alone)


@pytest.mark.hardening
def test_ctrl_c_stops_a_trial_in_progress():
    """Was: Ctrl-C waited for the end of the trial (here minutes)."""
    code = f"""
        import os, threading, time, cram
        config = cram.ExperimentConfig.paper("motor_pd", trials=3, trial={LONG_TRIAL!r})
        learner = config.learner()
        threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGINT)).start()
        t0 = time.monotonic()
        result = learner.run(trials=3)
        print("stopped", result.interrupted, result.trials, learner.trials_run, learner.history())
    """
    proc = child(code, timeout=30)
    assert proc.returncode == 0, proc.stderr
    assert "stopped True 0 0 []" in proc.stdout, proc.stdout


@pytest.mark.hardening
def test_stop_event_stops_a_trial_in_another_thread_and_keeps_the_learner():
    learner = cram.ExperimentConfig.paper("motor_pd", trial=LONG_TRIAL).learner()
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


@pytest.mark.hardening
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


@pytest.mark.hardening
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


@pytest.mark.hardening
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


@pytest.mark.hardening
def test_read_only_calls_work_while_a_trial_runs_and_others_are_busy(tmp_path):
    """Was: "Already (mutably) borrowed", also for read-only calls while a trial ran."""
    learner = cram.ExperimentConfig.paper("motor_pd", trial=LONG_TRIAL).learner()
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


@pytest.mark.hardening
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
        configs = [cram.ExperimentConfig.paper("motor_pd", name=n, trials=1, trajectory=task) for n in "ab"]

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
