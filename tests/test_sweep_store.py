"""A sweep's files: the table and arrays, a full disk, torn files, the umask."""

from __future__ import annotations

import csv
import errno
import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from conftest import short_move_toml
from cram import _files, cli
from cram.results import METRICS
from cram.sweeps import Sweep, read_sweep, run_sweep
from cram.sweeps.runner import SweepWriteError
from cram.sweeps.store import metric_column


def test_table_and_arrays(tiny, tmp_path):
    res = run_sweep(tiny, ThreadPoolExecutor(2), out=tmp_path, progress=False)
    with (tmp_path / "sweep.csv").open(newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 6
    columns = list(rows[0])
    assert columns[:7] == [
        "point",
        "key",
        "controller.epsilon",
        "controller.networks.*.layers",
        "status",
        "message",
        "trials_run",
    ]
    assert metric_column("rms_tip_error", 1) == "rms_tip_error@1 [m]" and "rms_tip_error@last [m]" in columns
    assert "stored_cells@10 [cells]" in columns and "weight_norm@last" in columns
    assert len(columns) == 7 + 3 * len(METRICS)
    npz = np.load(tmp_path / "sweep.npz")
    assert npz["metric/rms_tip_error"].shape == (6, 3)
    for i, row in enumerate(rows):
        n = int(row["trials_run"])
        assert float(row["controller.epsilon"]) == tiny.points[i].values[0]
        assert row["rms_tip_error@10 [m]"] == ""  # 3 trials: no tenth
        for m in METRICS:  # NaN (an undefined metric) reads back as NaN
            assert np.array_equal(float(row[metric_column(m, 1)]), npz[f"metric/{m}"][i, 0], equal_nan=True)
            last = float(row[metric_column(m, "last")])
            assert np.array_equal(last, npz[f"metric/{m}"][i, n - 1], equal_nan=True)
        if row["status"] == "diverged":
            assert n < 3 and npz["trial_status"][i, n - 1] == "diverged"
            assert np.isnan(npz["metric/rms_tip_error"][i, n:]).all()
            assert (npz["metric/steps"][i, n:] == -1).all()
    assert np.isfinite(npz["elapsed_s"]).all() and (npz["elapsed_s"] > 0).all()
    again = read_sweep(tmp_path)
    assert again.csv_text() == res.csv_text() == (tmp_path / "sweep.csv").read_text(encoding="utf-8")
    assert np.array_equal(again.metric("rms_tip_error", 1), res.metric("rms_tip_error", 1), equal_nan=True)


@pytest.mark.hardening
def test_a_full_disk_names_the_file_keeps_the_finished_points_and_exits_2(tmp_path, capsys, monkeypatch):
    from cram.sweeps import runner

    (tmp_path / "tiny.toml").write_text(short_move_toml(trials=2), encoding="utf-8")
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


@pytest.mark.hardening
def test_a_torn_point_file_is_run_again_and_a_torn_table_is_one_line(tmp_path, capsys):
    (tmp_path / "tiny.toml").write_text(short_move_toml(trials=2), encoding="utf-8")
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


@pytest.mark.hardening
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
