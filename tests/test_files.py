"""Writing result files (`cram._files`): atomic replacement, stale temporary files, long names, path
arguments."""

from __future__ import annotations

import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

import cram
from conftest import short_config


@pytest.mark.hardening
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


@pytest.mark.hardening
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


@pytest.mark.hardening
def test_a_legal_250_byte_file_name_can_be_saved(tmp_path):
    """Was: `File name too long`: the temporary name was the target's plus a suffix."""
    path = tmp_path / ("c" * 250)
    learner = short_config().learner()
    learner.save(path)
    assert cram.Learner.load(path).trials_run == 0
    net = cram.Cram(6, 4, 2, [1.0] * 6)
    net.save(tmp_path / ("n" * 250))
    assert cram.Cram.load(tmp_path / ("n" * 250)).stored_cells == 0


@pytest.mark.hardening
def test_save_none_is_a_type_error(tmp_path, monkeypatch):
    """Was: a file called `None`."""
    monkeypatch.chdir(tmp_path)
    learner = short_config().learner()
    with pytest.raises(TypeError, match="path"):
        learner.save(None)  # type: ignore[arg-type]
    assert not (tmp_path / "None").exists()
