"""The `cram` command (cram.cli): reproduce end to end, run from config files, config errors,
presets, info, interrupts."""

from __future__ import annotations

import contextlib
import csv
import io
import re
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from matplotlib.image import imread  # noqa: E402

import cram  # noqa: E402
from cram import _cram, cli, report  # noqa: E402
from cram.results import METRICS  # noqa: E402

#: What `cram reproduce` runs by default: the paper's schemes, ours (F), the baselines.
PAPER_NAMES = ["A", "B", "C", "D", "E", "F", "model_based", "motor_pd"]
FILES = (
    "config.toml",
    "summary.csv",
    "summary.md",
    "results.npz",
    "fig6_learning_curve.png",
    "fig7_task_space_first.png",
    "fig8_task_space_last.png",
    "fig9_cartesian_last.png",
    "fig10_errors_last.png",
    "torques_last.png",
    "weights.png",
    "summary_bands.csv",  # D, E and F run as 3 realizations by default
)


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    """`cram reproduce --trials 3 --jobs 2 --out DIR`, run once for the module."""
    out = tmp_path_factory.mktemp("reproduce") / "results"
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        code = cli.main(["reproduce", "--trials", "3", "--jobs", "2", "--out", str(out)])
    return code, out, stdout.getvalue(), stderr.getvalue()


def test_reproduce_writes_every_file(reproduced):
    code, out, stdout, stderr = reproduced
    assert code == 0, stderr
    assert sorted(p.name for p in out.iterdir()) == sorted(FILES)
    for name in FILES:
        path = out / name
        assert path.stat().st_size > 100, name
        assert str(path) in stdout  # listed as written
        if name.endswith(".png"):
            image = imread(path)
            assert image.shape[0] > 200 and image.shape[1] > 200 and image[..., :3].var() > 1e-3, name
    assert "| experiment |" in stdout  # the Markdown summary is printed
    assert "Traceback" not in stderr


def test_reproduce_outputs_agree(reproduced):
    _, out, _, _ = reproduced
    results = report.read_results_npz(out / "results.npz")
    assert list(results) == PAPER_NAMES
    for r in results.values():
        assert r.trials == 3 and sorted(r.logs) == [1, 3] and not r.interrupted
    with (out / "summary.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(r["name"], int(r["trial"])) for r in rows] == [(n, k) for n in PAPER_NAMES for k in (1, 3)]
    for row in rows:
        r = results[row["name"]]
        for m in METRICS:
            column = report.CSV_HEADER[report.COLUMNS.index(m)]  # with its unit: "rms_tip_error [m]"
            assert float(row[column]) == r.metrics[m][int(row["trial"]) - 1]
    md = (out / "summary.md").read_text(encoding="utf-8")
    assert all(f"| {n} |" in md for n in PAPER_NAMES)
    configs = cram.load_configs(out / "config.toml")
    assert [c.name for c in configs] == PAPER_NAMES
    assert all(c.trials == 3 for c in configs)
    assert configs[2] == cram.ExperimentConfig.paper("C", trials=3)
    # The chaotic schemes as 3 realizations, realization 0 the single run; the others once.
    assert [c.realizations for c in configs] == [1, 1, 1, 3, 3, 3, 1, 1]
    for name in ("D", "E", "F"):
        runs = results[name].realizations
        assert len(runs) == 3 and runs[0] is results[name]
        assert not np.array_equal(runs[1].rms_tip_error, runs[2].rms_tip_error)
    single = cram.ExperimentConfig.paper("E", trials=3).learner().run(3)
    np.testing.assert_array_equal(results["E"].rms_tip_error, single.rms_tip_error)
    bands = list(csv.DictReader((out / "summary_bands.csv").open(newline="")))
    assert {r["name"] for r in bands} == {"D", "E", "F"}
    assert "## Realizations" in md


def test_run_repeats_reproduce(reproduced, tmp_path, capsys):
    """`cram run DIR/config.toml` repeats the run: the same numbers, bit for bit."""
    _, out, _, _ = reproduced
    again = tmp_path / "again"
    code = cli.main(
        ["run", str(out / "config.toml"), "--trials", "2", "--out", str(again), "--no-plots", "--quiet"]
    )
    assert code == 0, capsys.readouterr().err
    assert sorted(p.name for p in again.iterdir()) == [
        "config.toml",
        "results.npz",
        "summary.csv",
        "summary.md",
        "summary_bands.csv",
    ]
    first = report.read_results_npz(out / "results.npz")
    second = report.read_results_npz(again / "results.npz")
    assert list(second) == PAPER_NAMES
    for name in PAPER_NAMES:
        assert second[name].trials == 2
        for m in METRICS:
            np.testing.assert_array_equal(
                second[name].metrics[m], first[name].metrics[m][:2], err_msg=f"{name} {m}"
            )
        np.testing.assert_array_equal(second[name].trial(1).tip, first[name].trial(1).tip)
    stdout = capsys.readouterr().out
    assert "| experiment |" not in stdout  # --quiet: no table
    assert str(again / "results.npz") in stdout


def test_run_small_config(tmp_path, capsys):
    config = tmp_path / "mine.toml"
    config.write_text('name = "mine"\ntrials = 2\n\n[controller]\nkind = "motor_pd"\n')
    code = cli.main(["run", str(config), "--out", str(tmp_path / "out"), "--quiet", "--jobs", "1"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    results = report.read_results_npz(tmp_path / "out" / "results.npz")
    assert list(results) == ["mine"] and results["mine"].trials == 2
    assert results["mine"].config["controller"]["kind"] == "motor_pd"
    assert (tmp_path / "out" / "fig6_learning_curve.png").is_file()
    assert cram.load_configs(tmp_path / "out" / "config.toml")[0].trials == 2


def test_run_set_of_experiments(tmp_path, capsys):
    configs = [
        cram.ExperimentConfig.paper("D", name="d1", trials=1),
        cram.ExperimentConfig.paper("motor_pd", trials=1),
    ]
    path = tmp_path / "set.toml"
    cram.save_configs(configs, path)
    assert "[[experiment]]" in path.read_text()
    assert cli.main(["run", str(path), "--out", str(tmp_path / "o"), "--no-plots", "--quiet"]) == 0
    assert list(report.read_results_npz(tmp_path / "o" / "results.npz")) == ["d1", "motor_pd"]
    capsys.readouterr()


@pytest.mark.parametrize(
    "text, needles",
    [
        ('name = "bad"\ntrials = 2\nbogus_field = 1\n', ["bogus_field", "line 3"]),
        ('name = "bad"\ntrials = 2\n\n[controller]\nkind = "neuroadaptive"\nbeta = -1\n', ["beta"]),
        ('name = "bad"\ntrials = "many"\n', ["trials", "line 2"]),
        ('name = "bad"\n[arm\n', ["line 2"]),
    ],
)
def test_bad_config_exits_2_naming_file_and_field(tmp_path, capsys, text, needles):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code = cli.main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("cram: error: ")
    assert str(path) in err
    for needle in needles:
        assert needle in err, err
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_missing_config_file(tmp_path, capsys):
    code = cli.main(["run", str(tmp_path / "nope.toml")])
    err = capsys.readouterr().err
    assert code == 2 and "cram: error: cannot read" in err and "nope.toml" in err


def test_bad_config_via_subprocess(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('name = "bad"\ntrials = 2\nbogus_field = 1\n')
    proc = subprocess.run(
        [sys.executable, "-m", "cram", "run", str(path)], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 2
    assert "bogus_field" in proc.stderr and "line 3" in proc.stderr and "Traceback" not in proc.stderr


def test_module_entry_point_help():
    proc = subprocess.run(
        [sys.executable, "-m", "cram", "--help"], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr
    for command in ("reproduce", "run", "config", "info"):
        assert command in proc.stdout


@pytest.mark.parametrize(
    "command, options",
    [
        (
            "reproduce",
            [
                "--trials",
                "--schemes",
                "--baselines",
                "--no-baselines",
                "--out",
                "--jobs",
                "--no-plots",
                "--quiet",
            ],
        ),
        ("run", ["CONFIG.toml", "--trials", "--out", "--jobs", "--no-plots", "--quiet"]),
        ("config", ["PRESET", "--trials", "model_based", "joint_pd"]),
        ("info", []),
    ],
)
def test_subcommand_help(capsys, command, options):
    assert cli.main([command, "--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: cram {command}")
    for option in options:
        assert option in out


def test_usage_errors(capsys):
    assert cli.main([]) == 2
    assert cli.main(["reproduce", "--jobs", "0"]) == 2
    assert cli.main(["reproduce", "--schemes", "A,G"]) == 2
    assert cli.main(["reproduce", "--trials", "-3"]) == 2
    assert cli.main(["config", "Z"]) == 2
    assert cli.main(["frobnicate"]) == 2
    err = capsys.readouterr().err
    assert "--schemes" in err and "unknown preset" in err
    assert cli.main(["--version"]) == 0
    assert cram.__version__ in capsys.readouterr().out


@pytest.mark.parametrize(
    "preset", ["A", "c", "E", "f", "model_based", "motor_pd", "rigid_neuroadaptive", "joint_pd"]
)
def test_config_command_prints_loadable_toml(capsys, preset):
    assert cli.main(["config", preset, "--trials", "7"]) == 0
    text = capsys.readouterr().out
    key = preset.upper() if len(preset) == 1 else preset
    assert cram.ExperimentConfig.from_toml(text) == cram.ExperimentConfig.paper(key, trials=7)


def test_config_command_default_is_scheme_e(capsys):
    assert cli.main(["config"]) == 0
    assert cram.ExperimentConfig.from_toml(capsys.readouterr().out) == cram.ExperimentConfig.paper("E")


@pytest.mark.parametrize(
    "preset", ["A", "C", "E", "model_based", "motor_pd", "rigid_neuroadaptive", "joint_pd"]
)
def test_config_toml_round_trip(preset):
    config = cram.ExperimentConfig.paper(preset)
    back = cram.ExperimentConfig.from_toml(config.to_toml())
    assert back == config
    assert back.to_toml() == config.to_toml()


def test_info(capsys):
    assert cli.main(["info"]) == 0
    out = capsys.readouterr().out
    assert cram.__version__ in out
    freqs, _ = cram.ElasticArm.paper().modes([0.0, 0.0])
    assert f"{freqs[0]:.4f} Hz" in out
    assert "0.8106" in out  # docs/model.md's check figure
    assert "documentation" in out


def test_interrupted_run_writes_partial_results(tmp_path, capsys, monkeypatch):
    """Ctrl-C during the trials: what finished is written, exit code 130."""

    def interrupted_run(configs, *, jobs, progress, keep, stop=None):
        assert keep == (1, 10, -1)
        out = {}
        for c in configs:
            r = c.learner().run(2, keep=(1,))  # stopped after trial 2 of 5: its log was not kept
            r.interrupted = True
            out[c.name] = r
        if stop is not None:
            stop.set()
        return out

    monkeypatch.setattr(cram.experiment, "run_experiments", interrupted_run)
    code = cli.main(
        ["reproduce", "--trials", "5", "--schemes", "E", "--no-baselines", "--out", str(tmp_path)]
    )
    captured = capsys.readouterr()
    assert code == 130
    assert "interrupted" in captured.err
    results = report.read_results_npz(tmp_path / "results.npz")
    assert results["E"].trials == 2 and results["E"].interrupted
    assert (tmp_path / "summary.md").is_file() and (tmp_path / "config.toml").is_file()
    assert "interrupted after trial 2" in (tmp_path / "summary.md").read_text(encoding="utf-8")
    assert (tmp_path / "fig7_task_space_first.png").is_file()
    assert not (tmp_path / "fig8_task_space_last.png").exists()  # no log of the last trial run


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
def test_ctrl_c_in_a_real_run(tmp_path):
    """SIGINT during `cram reproduce`: the finished trials are written, exit code 130."""
    import signal

    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "cram", "reproduce", "--trials", "100000", "--schemes", "E"]
        + ["--no-baselines", "--no-plots", "--jobs", "1", "--progress", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # a shell's background job ignores SIGINT, and Python then never raises KeyboardInterrupt
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        # the progress bar of the first run, redrawn (every 5 s, stderr being a pipe) once
        # trials have finished; tqdm starts each redraw with a carriage return
        line = ""
        while not re.search(r"\| [1-9]\d*/100000 \[", line):
            line = proc.stderr.readline()
            assert line, "the run ended before drawing its progress"
        assert line.startswith("E #0:"), line
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr
    results = report.read_results_npz(out / "results.npz")
    assert results["E"].interrupted and 1 <= results["E"].trials < 100000
    assert cram.load_configs(out / "config.toml")[0].trials == 100000
    assert str(out / "summary.md") in stdout


def test_one_run_of_a_preset_builds_its_experiment_once(tmp_path, capsys):
    """``cram run`` of a preset file (with ``--trials``) builds the experiment once: reading,
    checking and overriding the config allocate no network, and the learner takes the
    checked config as it is."""
    path = tmp_path / "e.toml"
    assert cli.main(["config", "E"]) == 0
    path.write_text(capsys.readouterr().out)
    before = _cram.builds()
    out = str(tmp_path / "out")
    code = cli.main(["run", str(path), "--trials", "1", "--out", out, "--no-plots", "--quiet"])
    assert code == 0, capsys.readouterr().err
    assert _cram.builds() - before == 1
