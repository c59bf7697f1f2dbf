"""The tutorial (docs/tutorial.md) runs as written: its Python blocks in order in one
namespace, as a script would (``__name__ == "__main__"``), and its `cram` commands; then what
each step claims is checked on the objects it made."""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import cram

ROOT = Path(__file__).resolve().parent.parent
TUTORIAL = ROOT / "docs" / "tutorial.md"
_BLOCK = re.compile(r"^```(python|bash)\n(.*?)^```", re.M | re.S)


def _blocks() -> list[tuple[str, str]]:
    return _BLOCK.findall(TUTORIAL.read_text(encoding="utf-8"))


def test_the_tutorial_has_its_steps():
    text = TUTORIAL.read_text(encoding="utf-8")
    steps = re.findall(r"^## (\d)\. ", text, re.M)
    assert steps == ["1", "2", "3", "4", "5", "6"]
    kinds = [kind for kind, _ in _blocks()]
    assert kinds.count("python") >= 8 and kinds.count("bash") >= 2


def _run_command(line: str, cwd: Path) -> None:
    words = shlex.split(line.split("#", 1)[0])
    if not words or words[0] == "pip":  # the install step is the test environment itself
        return
    assert words[0] == "cram", f"the tutorial runs only `cram` and `pip`: {line!r}"
    done = subprocess.run(
        [sys.executable, "-m", "cram", *words[1:]], cwd=cwd, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, f"{line!r} failed:\n{done.stdout}\n{done.stderr}"


def test_tutorial_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]):
    pytest.importorskip("gymnasium")
    pytest.importorskip("matplotlib")
    monkeypatch.chdir(tmp_path)  # it writes a figure and a results folder
    namespace: dict = {"__name__": "__main__"}
    for n, (kind, code) in enumerate(_blocks(), start=1):
        if kind == "bash":
            for line in code.splitlines():
                _run_command(line, tmp_path)
        else:
            exec(compile(code, f"docs/tutorial.md (block {n})", "exec"), namespace)
    printed = capsys.readouterr().out
    assert "Results('E', 3 trials" in printed

    # 2. the paper's run: the command wrote its tables; the learner learned and kept its logs
    assert (tmp_path / "quick-run" / "summary.csv").is_file()
    assert (tmp_path / "learning-curve.png").stat().st_size > 10_000
    log = namespace["log"]
    assert log.t.shape == (7550,) and log.tip.shape == (7550, 2)

    # 3. your own trajectory: the move is in the range the text says, and ran
    move = namespace["move"]
    assert (move.duration, move.hold_start) == (5.0, 4.0)
    times = np.linspace(0.0, 4.0, 4001)
    _, rate, accel = move.sample(times)
    assert 0.15 < np.abs(rate).max() < 0.17 and 0.1 < np.abs(accel).max() < 0.15
    assert namespace["swing"].duration == pytest.approx(4.0)
    strict = namespace["strict"]
    assert strict.trials_run == 1
    diverged = namespace["result"]
    assert diverged.status == ["diverged"] and "bound" in diverged.messages[0]
    assert diverged.stopped_early.startswith("ran 1 of the 5 trials asked for")

    # 4. your own plant loop: two trials, the second learned from the first
    errors = namespace["errors"]
    assert len(errors) == 2 and 0 < errors[1] < errors[0] < 0.05

    # 5. the Gym env: one whole episode, not cut short
    assert np.isfinite(namespace["total"]) and namespace["terminated"] is False

    # 6. the sweep: both points ran their trials
    results = namespace["results"]
    assert results.status == ["completed", "completed"]
    assert np.all(np.isfinite(results.metric("rms_tip_error")))


def test_the_tutorial_names_what_exists():
    """Every `cram.X` the tutorial's code uses is public."""
    code = "\n".join(c for kind, c in _blocks() if kind == "python")
    used = set(re.findall(r"\bcram\.([A-Za-z_]\w*)", code)) - {"envs"}
    assert used and used <= set(cram.__all__), used - set(cram.__all__)
