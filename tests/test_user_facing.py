"""What a new user meets first: short reprs, errors that name the argument and the shape it
needs, options refused where they are given, a controller stepped past its trajectory, a run
that says when it stopped early, readable plots, and a sweep script without its main guard."""

from __future__ import annotations

import io
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import cram
from cram import cli
from cram.progress import Progress

#: A 1.5 s trajectory: trials of 1500 control periods.
SHORT = cram.PointToPoint([0.3, 0.5], [0.4, 0.6], move_time=1.0, hold_time=0.5)
SHORT_TOML = """\
name = "short"
trials = 2

[trajectory]
kind = "point_to_point"
start = [0.3, 0.5]
goal = [0.4, 0.6]
move_time = 1.0
hold_time = 0.5
"""


@pytest.fixture(scope="module")
def result() -> cram.Results:
    return cram.Learner(cram.ElasticArm.paper(), SHORT, cram.ElasticController.paper("E")).run(
        trials=2, keep=[2]
    )


@pytest.fixture(scope="module")
def sweep_results(tmp_path_factory: pytest.TempPathFactory) -> cram.SweepResults:
    out = tmp_path_factory.mktemp("sweep") / "eps"
    base = cram.ExperimentConfig.from_toml(SHORT_TOML)
    with ThreadPoolExecutor(2) as pool:
        return cram.sweep(base, {"trial.period": [1e-3, 2e-3]}, pool, out=out)


# -- reprs ------------------------------------------------------------------------------------
def test_reprs_are_one_short_line(result, sweep_results):
    for obj in (result, result.trial(2), sweep_results, cram.ExperimentConfig.paper("E"), SHORT):
        text = repr(obj)
        assert "\n" not in text and len(text) < 300, text
    assert repr(result).startswith("Results('E', 2 trials, last rms_tip_error=")
    assert repr(result.trial(2)) == "TrialLog(trial 2, 1500 samples, t = 0 … 1.499 s)"
    assert "2 points: 2 completed" in repr(sweep_results)


# -- messages that name the argument and the shape ---------------------------------------------
@pytest.mark.parametrize("argument", ["start", "goal"])
def test_point_to_point_names_the_argument_and_its_shape(argument):
    values = {"start": [0.3, 0.5], "goal": [0.4, 0.6], argument: [0.0]}
    with pytest.raises(ValueError, match=rf"`{argument}` must have shape \(2,\).*got \(1,\)"):
        cram.PointToPoint(values["start"], values["goal"], move_time=1.0)


def test_an_arm_rebuilds_from_its_params():
    elastic = cram.ElasticArm(stiffness=[9.0, 4.0])
    assert cram.ElasticArm(**elastic.params()).params() == elastic.params()
    rigid = cram.RigidArm(lengths=[1.0, 0.8])
    assert cram.RigidArm(**rigid.params()).params() == rigid.params()
    with pytest.raises(cram.ConfigError, match='`kind` must be "elastic"'):
        cram.ElasticArm(**rigid.params())


def test_a_controller_for_the_other_arm_says_which_arm_it_drives():
    message = "`rigid_neuroadaptive` drives the rigid arm, but the arm is elastic"
    with pytest.raises(cram.ConfigError, match=message):
        cram.RigidController().build(arm=cram.ElasticArm.paper())


# -- options refused where they are given -----------------------------------------------------
@pytest.mark.parametrize(
    "make",
    [
        lambda: cram.ElasticController.paper("E", gain=3),
        lambda: cram.ElasticController.paper("E").with_overrides(gain=3),
        lambda: cram.ModelBased(gain=3),
        lambda: cram.MotorPD(gain=3),
        lambda: cram.RigidController(gain=3),
        lambda: cram.JointPD(gain=3),
    ],
)
def test_unknown_controller_options_are_refused_where_given(make):
    with pytest.raises(cram.ConfigError, match="`gain`: unknown field"):
        make()


def test_bad_controller_values_are_refused_where_given():
    with pytest.raises(cram.ConfigError, match="epsilon"):
        cram.ElasticController.paper("E", epsilon=-1.0)
    assert cram.ElasticController.paper("E", epsilon=0.1).config["epsilon"] == 0.1


# -- a step past the trajectory's end ----------------------------------------------------------
def test_a_step_outside_the_trajectory_is_an_error():
    ctl = cram.ElasticController.paper("E").build(SHORT, period=1e-3)
    x = ctl.initial_state()
    last = (ctl.steps - 1) * ctl.period
    assert np.all(np.isfinite(ctl.step(last, x)))
    for t in (100.0, SHORT.duration + 0.01, -0.001):
        for method in (ctl.step, ctl.evaluate):
            with pytest.raises(
                ValueError, match=r"`t` = .* is outside the trajectory, which runs from 0 to 1\.5"
            ):
                method(t, x)
    desired = np.concatenate(SHORT.sample([SHORT.duration]), axis=1).ravel()  # the caller's own sample
    assert np.all(np.isfinite(ctl.step(100.0, x, desired)))


# -- a run that stops early says so -----------------------------------------------------------
def test_a_run_that_stops_early_says_so_in_its_result_and_progress_line():
    learner = cram.Learner(
        cram.ElasticArm.paper(),
        SHORT,
        cram.ElasticController.paper("E"),
        trial={"bounds": {"max_joint_error": 1e-4}},
    )
    stream = io.StringIO()
    board = Progress({"E": 20}, stream=stream)
    result = learner.run(trials=20, progress=board)
    board.close()
    assert result.status == ["diverged"]
    assert result.stopped_early.startswith("ran 1 of the 20 trials asked for: trial 1 diverged: joint error")
    assert "stopped early" in repr(result)
    last = stream.getvalue().rstrip("\n").split("\r")[-1]
    assert last.startswith("E:   5%|") and "| 1/20 [" in last, last
    assert last.endswith(", stopped: trial 1 diverged]"), last
    whole = cram.Learner(cram.ElasticArm.paper(), SHORT).run(trials=1)
    assert whole.stopped_early is None and "stopped" not in repr(whole)


# -- plots ------------------------------------------------------------------------------------
def _drawn(fig):
    fig.canvas.draw()
    return fig


def test_learning_curve_axes_read_as_numbers(result):
    pytest.importorskip("matplotlib")
    from cram import plot

    study = {"E": result, "PD": cram.Learner(cram.ElasticArm.paper(), SHORT, cram.MotorPD()).run(trials=2)}
    fig = _drawn(plot.learning_curve(study))
    for ax in fig.axes:
        ticks = [t for t in ax.get_xticks() if ax.get_xlim()[0] <= t <= ax.get_xlim()[1]]
        assert ticks and all(float(t).is_integer() for t in ticks), ticks
        labels = [t.get_text() for t in ax.get_yticklabels() + ax.get_yticklabels(minor=True)]
        assert not [s for s in labels if "times" in s or "×" in s or "^" in s], labels
        assert [s for s in labels if s], "a bare axis"
        legend = [t.get_text() for t in ax.get_legend().get_texts()]
        assert all("at trial 2" in s for s in legend), legend


def test_sweep_axes_carry_units_and_a_trial_never_run_is_an_error(sweep_results, tmp_path, capsys):
    pytest.importorskip("matplotlib")
    from cram.sweeps import plot

    fig = plot.metric_vs_axis(sweep_results, "trial.period")
    assert fig.axes[0].get_xlabel() == "trial.period [s]"
    assert fig.axes[0].get_ylabel() == "RMS tip error [mm]"
    with pytest.raises(ValueError, match="trial 50: no point of this sweep ran it"):
        sweep_results.metric("rms_tip_error", 50)
    out = tmp_path / "plot.png"
    code = cli.main(
        ["plot-sweep", str(sweep_results.folder), "--x", "trial.period", "--trial", "50", "--out", str(out)]
    )
    assert code != 0 and not out.exists()
    assert "trial 50" in capsys.readouterr().err


# -- a sweep script without its main guard ------------------------------------------------------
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
        "from cram.sweeps.executors import unguarded_main_line\n"
        "def main():\n"
        "    return unguarded_main_line()\n"
        "print('top', unguarded_main_line() is not None)\n"
        "if __name__ == '__main__':\n"
        "    print('guarded', main())\n",
        encoding="utf-8",
    )
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=60)
    assert done.stdout.split() == ["top", "True", "guarded", "None"], done.stdout + done.stderr


def test_field_units_come_from_the_field_docs():
    from cram.config_file import field_unit

    config = cram.ExperimentConfig.paper("E").to_dict()
    assert field_unit(config, "trial.period") == "s"
    assert field_unit(config, "controller.g3") == "N·m·s/rad"  # from the table of gain units
    assert field_unit(config, "arm.stiffness") == "N·m/rad"
    assert field_unit(config, "arm.tip_masses.1") == "kg"
    assert field_unit(config, "trajectory.speed") == "m/s"
    assert field_unit(config, "controller.networks.*.cell_rate") == "rad/s"
    assert field_unit(config, "controller.networks.*.layers") is None  # a count
    assert field_unit(config, "controller.no_such_field") is None
