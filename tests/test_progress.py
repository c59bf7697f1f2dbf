"""Progress bars (tqdm) of trial runs and sweeps: what they show, throttling, and no bar where nobody
watches unless asked."""

from __future__ import annotations

import io

from conftest import write_sweep_file
from cram import cli
from cram.progress import SweepProgress


def test_trial_progress_board_redraws_throttled_bars():
    import io

    from cram.progress import REDRAW_STREAM, Progress

    assert REDRAW_STREAM == 5.0
    stream = io.StringIO()  # not a terminal: a bar is redrawn at most every 5 s unless closed
    board = Progress({"E": 3, "F": 3}, stream=stream)
    drawn = stream.getvalue()
    assert "E:   0%|" in drawn and "| 0/3 [" in drawn and "F:   0%|" in drawn, drawn
    board.update("E", 1, 0.0025)
    board.update("F", 1, 0.0023)  # both within 5 s of being drawn: not redrawn
    assert stream.getvalue() == drawn
    board.close()  # closing draws the last state of each bar and leaves it
    states = [s.strip() for s in stream.getvalue().replace("\x1b[A", "").split("\r") if s.strip()]
    last = {s.split(":", 1)[0]: s for s in states}
    assert "| 1/3 [" in last["E"] and last["E"].endswith(", rms tip error 2.5 mm]"), last
    assert "| 1/3 [" in last["F"] and last["F"].endswith(", rms tip error 2.3 mm]"), last


def test_progress_is_off_where_nobody_watches_unless_asked():
    import io

    from cram.progress import Progress

    stream = io.StringIO()  # not a terminal, not a notebook
    board = Progress({"E": 3}, stream=stream, enabled=None)
    board.update("E", 1, 0.0025)
    board.close()
    assert stream.getvalue() == ""
    asked = io.StringIO()
    board = Progress({"E": 3}, stream=asked, enabled=True)
    board.close()
    assert "| 0/3 [" in asked.getvalue()


def test_progress_line():
    stream = io.StringIO()
    board = SweepProgress(10, done=2, stream=stream)
    assert "| 2/10 [00:00<?, ?point/s]" in board.line()  # no rate before this run's first point
    board.bar.start_t -= 4.0  # four seconds in
    board.update(done=4, running=2, failed=1)
    line = board.line()
    # 2 points of this run in 4 s, 6 left: 12 s (the 2 found finished are not in the rate)
    assert line.startswith("points:  40%|") and "| 4/10 [00:04<00:12, " in line, line
    assert line.endswith(" 2.00s/point, 2 running, 1 failed]"), line  # 0.5 point/s, inverted
    board.close()
    assert stream.getvalue().endswith(" 0 running, 1 failed]\n"), stream.getvalue()


def test_quiet_silences_the_bar(tmp_path, capsys):
    path = write_sweep_file(tmp_path, '"controller.epsilon" = [0.01, 0.1]\n')
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "a"), "--quiet", "--jobs", "1"]) == 0
    assert capsys.readouterr().err == ""
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "b"), "--jobs", "1"]) == 0
    captured = capsys.readouterr()
    assert captured.err == ""  # stderr is not a terminal: no bar unless asked
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "b2"), "--jobs", "1", "--progress"]) == 0
    captured = capsys.readouterr()
    assert "points: 100%|" in captured.err and "| 2/2 [" in captured.err
    assert "sweep sweep: 2 points: 2 completed" in captured.out
    many = write_sweep_file(tmp_path, '"controller.epsilon" = {logspace = [-4, -3.5, 12]}\n')
    assert cli.main(["sweep", str(many), "--out", str(tmp_path / "c"), "--jobs", "2"]) == 0
    out = capsys.readouterr().out
    assert out.count(" diverged: trial ") == 10 and "… and 2 more (see sweep.csv)" in out
