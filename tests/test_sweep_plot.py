"""Sweep plots: a metric against an axis with lines and bands, heatmaps, units on the axes, `cram plot-
sweep`."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import cram
from conftest import AXES
from cram import cli
from cram.sweeps import Sweep, run_sweep


@pytest.fixture(scope="module")
def seeded(base, tmp_path_factory):
    """ε × layers with a third axis (the payload) to average over, like seeds."""
    pytest.importorskip("matplotlib")
    out = tmp_path_factory.mktemp("seeded")
    s = Sweep(base, {**AXES, "arm.tip_masses.1": [0.8, 1.0, 1.2]})
    return run_sweep(s, ThreadPoolExecutor(2), out=out, progress=False)


def test_metric_against_an_axis_with_lines_and_bands(seeded):
    from matplotlib.figure import Figure

    from cram.sweeps import plot

    fig = Figure()
    ax = fig.add_subplot()
    assert (
        plot.metric_vs_axis(seeded, "controller.epsilon", lines="controller.networks.*.layers", ax=ax) is fig
    )
    lines = [line for line in ax.get_lines() if line.get_label() in ("5", "10")]
    assert [line.get_label() for line in lines] == ["5", "10"]
    eps, layers = seeded.axis("controller.epsilon"), seeded.axis("controller.networks.*.layers")
    y = seeded.metric("rms_tip_error") * 1e3
    completed = np.array(seeded.status) == "completed"
    for line, n in zip(lines, (5, 10)):
        x_shown = list(line.get_xdata())
        assert x_shown == [0.01, 0.1]  # ε = 0.001 diverged everywhere: not on the line
        for xv, yv in zip(x_shown, line.get_ydata()):
            sample = y[completed & (eps == xv) & (layers == n)]
            assert sample.size >= 2 and yv == pytest.approx(sample.mean())
    assert len(ax.collections) == 2  # a band per line, over the three payloads
    crosses = [line for line in ax.get_lines() if line.get_marker() == "x" and len(line.get_xdata())]
    assert sum(len(c.get_xdata()) for c in crosses) == (~completed).sum() >= 6
    assert ax.get_xscale() == "log" and "mean over arm.tip_masses.1" in ax.get_title()


def test_bands_over_noise_seeds(base, tmp_path):
    """A seed axis repeats each point over noise streams: the seeds differ, the same seed
    gives the same bits, and the plot's band spans them."""
    from matplotlib.figure import Figure

    from cram.sweeps import plot

    noisy = cram.ExperimentConfig(base).to_dict()
    noisy["trial"]["sensors"]["noise"]["theta"] = 1e-4  # rad on the link angles
    axes = {"controller.epsilon": [0.01, 0.1], "trial.sensors.seed": {"range": [0, 3]}}
    res = run_sweep(Sweep(noisy, axes), ThreadPoolExecutor(2), out=tmp_path, progress=False)
    assert res.status == ["completed"] * 6
    error = res.metric("rms_tip_error")
    assert len(set(error[:3].tolist())) == 3  # three seeds, three noise streams
    again = run_sweep(Sweep(noisy, axes), ThreadPoolExecutor(1), progress=False)
    assert again.metrics["rms_tip_error"].tobytes() == res.metrics["rms_tip_error"].tobytes()
    fig = Figure()
    ax = fig.add_subplot()
    plot.metric_vs_axis(res, "controller.epsilon", ax=ax)
    (line,) = [line for line in ax.get_lines() if len(line.get_xdata()) == 2]
    assert list(line.get_ydata()) == pytest.approx([error[:3].mean() * 1e3, error[3:].mean() * 1e3])
    (band,) = ax.collections
    low, high = band.get_paths()[0].vertices[:, 1].min(), band.get_paths()[0].vertices[:, 1].max()
    assert low == pytest.approx(error.min() * 1e3) and high == pytest.approx(error.max() * 1e3)
    assert "mean over trial.sensors.seed" in ax.get_title()


def test_heatmap_cells_are_means(seeded):
    from matplotlib.figure import Figure

    from cram.sweeps import plot

    fig = Figure()
    ax = fig.add_subplot()
    plot.heatmap(seeded, "controller.epsilon", "controller.networks.*.layers", "rms_torque", ax=ax)
    grid = ax.get_images()[0].get_array()
    assert grid.shape == (2, 3)
    assert grid.mask[:, 0].all()  # the diverged column is blank
    eps, layers = seeded.axis("controller.epsilon"), seeded.axis("controller.networks.*.layers")
    torque = seeded.metric("rms_torque")
    completed = np.array(seeded.status) == "completed"
    for i, n in enumerate((5, 10)):
        for j, e in enumerate((0.01, 0.1), start=1):
            assert grid[i, j] == pytest.approx(torque[completed & (eps == e) & (layers == n)].mean())


def test_plot_sweep_command(seeded, capsys):
    pytest.importorskip("matplotlib")
    from matplotlib.image import imread

    folder = seeded.folder
    args = ["plot-sweep", str(folder), "--x", "controller.epsilon"]
    assert cli.main([*args, "--by", "controller.networks.*.layers", "--y", "peak_torque"]) == 0
    assert cli.main([*args, "--y", "controller.networks.*.layers", "--out", str(folder / "h.png")]) == 0
    written = [Path(line.split(": ", 1)[1]) for line in capsys.readouterr().out.splitlines()]
    assert written[0].name == "peak_torque-vs-controller-epsilon-by-controller-networks-layers-trial-last.png"
    for path in written:
        assert imread(path).shape[2] in (3, 4)
    assert cli.main([*args, "--y", "nonsense"]) == 2
    assert cli.main(["plot-sweep", str(folder), "--x", "controller.nope"]) == 2
    assert cli.main(["plot-sweep", str(folder / "missing"), "--x", "controller.epsilon"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 3 and "neither a metric" in err[0] and "not an axis of this sweep" in err[1]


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
