"""The `cram` command when things go wrong: Ctrl-C, errors on one line with exit code 2, a full disk,
closed streams, an ASCII-only terminal."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import cram
from conftest import LONG_TRIAL, run_cram, short_config, short_move_toml
from cram import cli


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


def assert_one_line_error(proc: subprocess.CompletedProcess) -> str:
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("cram: error: "), proc.stderr
    return lines[0]


def limit_file_size() -> None:
    import resource

    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # writes past the limit fail with EFBIG
    resource.setrlimit(resource.RLIMIT_FSIZE, (16_384, 16_384))


@pytest.mark.hardening
@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to a child process")
def test_cram_run_ctrl_c_stops_trials_in_progress(tmp_path):
    """Was: `cram run` ignored Ctrl-C until every running trial finished."""
    config = cram.ExperimentConfig.paper("motor_pd", trials=2, trial=LONG_TRIAL)
    cfg = write_config(tmp_path / "long.toml", config)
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


@pytest.mark.hardening
def test_cli_non_utf8_config_is_one_line(tmp_path):
    """Was: a UnicodeDecodeError traceback."""
    path = tmp_path / "latin1.toml"
    path.write_bytes('name = "caf\xe9"\ntrials = 1\n'.encode("latin-1"))
    line = assert_one_line_error(run_cram("run", str(path), "--out", str(tmp_path / "out")))
    assert "latin1.toml" in line and "UTF-8" in line and "line 1" in line, line


@pytest.mark.hardening
@pytest.mark.skipif(sys.platform == "win32", reason="RLIMIT_FSIZE")
def test_cli_full_disk_is_one_line_and_keeps_the_old_results(tmp_path):
    """Was: a 35-line traceback and a truncated results.npz (a full disk, simulated here by a
    file-size limit)."""
    cfg = write_config(tmp_path / "short.toml", short_config())
    out = tmp_path / "out"
    first = run_cram("run", str(cfg), "--out", str(out), "--no-plots", "--quiet")
    assert first.returncode == 0, first.stderr
    before = (out / "results.npz").read_bytes()
    assert len(before) > 16_384
    second = run_cram("run", str(cfg), "--out", str(out), "--no-plots", "--quiet", preexec_fn=limit_file_size)
    line = assert_one_line_error(second)
    assert "results.npz" in line, line
    assert (out / "results.npz").read_bytes() == before
    assert sorted(p.name for p in out.iterdir()) == [
        "config.toml",
        "results.npz",
        "summary.csv",
        "summary.md",
    ]


@pytest.mark.hardening
def test_cli_bad_value_is_one_line(tmp_path):
    cfg = write_config(tmp_path / "c.toml", short_config())
    text = cfg.read_text().replace("beta = 1.0", 'beta = "one"')
    cfg.write_text(text)
    line = assert_one_line_error(run_cram("run", str(cfg), "--out", str(tmp_path / "out")))
    assert "controller.beta" in line, line


@pytest.mark.hardening
@pytest.mark.skipif(os.name != "posix", reason="closes a file descriptor in the child")
@pytest.mark.parametrize("fd", [1, 2])
def test_a_closed_stream_stops_no_command(tmp_path, fd):
    (tmp_path / "tiny.toml").write_text(short_move_toml(trials=1), encoding="utf-8")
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


@pytest.mark.hardening
def test_an_ascii_terminal_gets_escapes_not_a_crash():
    env = {**os.environ, "PYTHONIOENCODING": "ascii"}
    for args in (["info"], ["config", "E"]):
        r = run_cram(*args, env=env)
        assert r.returncode == 0 and "UnicodeEncodeError" not in r.stderr, (args, r.stderr)
    assert (
        "\\u" in run_cram("config", "E", env=env).stdout or "\\x" in run_cram("config", "E", env=env).stdout
    )


@pytest.mark.hardening
def test_a_run_leaves_no_figure_of_an_earlier_run(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    from cram._render import RUN_FIGURES

    config = tmp_path / "tiny.toml"
    config.write_text(short_move_toml(trials=1), encoding="utf-8")
    out = tmp_path / "out"
    assert cli.main(["run", str(config), "--out", str(out), "--quiet"]) == 0
    figures = {p.name for p in out.glob("*.png")}
    assert figures and figures <= set(RUN_FIGURES)  # every figure a run writes is listed
    assert cli.main(["run", str(config), "--out", str(out), "--quiet", "--no-plots"]) == 0
    assert not list(out.glob("*.png"))


@pytest.mark.hardening
def test_messages_name_the_file_and_print_what_was_written(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    (tmp_path / "z.toml").write_text('preset = "Z"\n[axes]\n"controller.epsilon" = [0.01, 0.1]\n')
    assert cli.main(["sweep", str(tmp_path / "z.toml"), "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert "z.toml" in err and "unknown preset" in err, err
    (tmp_path / "tiny.toml").write_text(short_move_toml(trials=1), encoding="utf-8")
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


def test_unwritable_output_fails_before_running(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert cli.main(["reproduce", "--trials", "1", "--out", str(blocker / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("cram: error: cannot create the output directory") and "Traceback" not in err


def test_without_matplotlib_tables_are_still_written(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # `import matplotlib` raises ImportError
    code = cli.main(
        ["reproduce", "--trials", "1", "--schemes", "E", "--no-baselines", "--out", str(tmp_path)]
    )
    assert code == 0
    assert "matplotlib is not installed" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "config.toml",
        "results.npz",
        "summary.csv",
        "summary.md",
        "summary_bands.csv",  # E runs as 3 realizations
    ]
