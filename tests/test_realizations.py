"""Results as distributions: realizations from Python (config, run_experiments, the result's
median and band, files), the anti-windup log, and position-only sensing."""

from __future__ import annotations

import numpy as np
import pytest

import cram
from cram import report
from cram.experiment import run_experiments

#: A short catching task: the realizations' bookkeeping, not the learning, is under test.
SHORT = {"kind": "catching", "hold_time": 0.2}


def short(preset: str = "E", **overrides):
    return cram.ExperimentConfig.paper(preset, trials=2, trajectory=SHORT, **overrides)


def test_realization_configs_differ_only_by_their_index():
    config = short(realizations=4)
    assert config.realizations == 4
    r2 = config.realization(2)
    assert r2.realizations == 1 and r2["trial"]["realization"]["index"] == 2
    assert r2.replace(trial={"realization": {"index": 0}}, realizations=4) == config
    with pytest.raises(ValueError, match="non-negative"):
        config.realization(-1)
    with pytest.raises(cram.ConfigError, match="realizations"):
        short(realizations=0)


def test_run_experiments_gives_every_realization_with_median_and_band():
    config = short(realizations=4)
    results = run_experiments([config], jobs=2, progress=False)
    r = results["E"]
    assert len(r.realizations) == 4 and r.realizations[0] is r
    assert all(x.name == "E" and x.trials == 2 for x in r.realizations)
    # Realization 0 is the single run, bit for bit; the others are distinct.
    single = short().learner().run(2)
    np.testing.assert_array_equal(r.rms_tip_error, single.rms_tip_error)
    values = r.per_realization("rms_tip_error")
    assert values.shape == (4, 2)
    assert len({float(v) for v in values[:, 1]}) == 4, "every realization is its own run"
    # Perturbations of 1e-12: the realizations agree to far better than a percent.
    assert np.all(np.abs(values / values[0] - 1) < 1e-3)
    low, high = r.band("rms_tip_error")
    med = r.median("rms_tip_error")
    assert np.all(low <= med) and np.all(med <= high) and np.all(low < high)
    assert med[1] == pytest.approx(np.median(values[:, 1]))
    assert r.divergence_trials() == [None] * 4 and list(r.completed()) == [4, 4]


def test_realizations_survive_the_results_file_and_make_a_band_table(tmp_path):
    results = run_experiments(
        [short(realizations=3), short("C", realizations=1).replace(name="C")], progress=False
    )
    path = report.write_results_npz(results, tmp_path / "r.npz")
    back = report.read_results_npz(path)
    assert len(back["E"].realizations) == 3 and back["C"].realizations == []
    np.testing.assert_array_equal(
        back["E"].per_realization("peak_torque"), results["E"].per_realization("peak_torque")
    )
    rows = report.band_rows(results, trials=(1, -1))
    assert {r["name"] for r in rows} == {"E"} and {r["trial"] for r in rows} == {1, 2}
    row = next(r for r in rows if r["trial"] == 2 and r["metric"] == "rms_tip_error")
    assert row["median"] == pytest.approx(
        float(np.median(results["E"].per_realization("rms_tip_error")[:, 1]))
    )
    assert row["p10"] <= row["median"] <= row["p90"] and row["completed"] == 3
    md = report.summary_markdown(results, trials=(1, -1))
    assert "## Realizations" in md and "| E | 3 | 2 | 3 |" in md
    report.write_band_csv(results, tmp_path / "bands.csv", trials=(1, -1))
    assert (tmp_path / "bands.csv").read_text().count("\nE,") == len(rows)


def test_fig6_draws_bands(tmp_path):
    pytest.importorskip("matplotlib")
    from cram import plot

    results = run_experiments([short(realizations=3)], progress=False)
    fig = plot.learning_curve(results)
    ax = fig.axes[0]
    assert any("median" in t.get_text() for t in ax.get_legend().get_texts())
    assert ax.collections, "the band is drawn"


def test_the_log_holds_commanded_and_applied_torque():
    config = short("F", trial={"actuator": {"torque_limit": [40.0]}})
    result = config.learner().run(1, keep=[1])
    log = result.trial(1)
    applied, command = log.torque, log.torque_command
    assert applied.shape == command.shape
    assert np.all(np.abs(applied) <= 40.0)
    assert np.any(np.abs(command) > 40.0) and result.saturated_fraction[0] > 0
    within = np.abs(command) <= 40.0
    np.testing.assert_array_equal(applied[within], command[within])


@pytest.mark.parametrize("kind", ["kalman", "levant", "high_gain", "model"])
def test_position_only_sensing_from_python(kind):
    step = 2 * np.pi / 2**17
    # The whole task: the kinematic estimators' lag needs the paper's hold to settle.
    config = cram.ExperimentConfig.paper(
        "F",
        trials=1,
        trial={
            "sensors": {
                "seed": 1,
                "delay": 1,
                "noise": {"theta": 1e-5, "phi": 1e-5},
                "quantization": {"theta": step, "phi": step},
            },
            "estimator": {"kind": kind},
        },
    )
    assert config["trial"]["estimator"]["kind"] == kind
    result = config.learner().run(1)
    if kind == "model":
        assert result.status == ["completed"]
        assert result.rms_torque_increment[0] < 2.0
    else:
        # The kinematic estimators' chatter is far larger, and Levant's differentiator
        # diverges at 1 ms (docs/smooth-control.md); every metric stays finite.
        assert result.status[0] in ("completed", "diverged")
        assert np.isfinite(result.rms_tip_error[0]) and result.rms_torque_increment[0] > 2.0
    with pytest.raises(cram.ConfigError, match="estimator"):
        short(trial={"estimator": {"kind": "model", "bandwidth": -1.0}})


def test_summary_of_realizations_that_all_diverged_has_dashes():
    """A trial no realization completed has no median: the tables show a dash, not an error."""
    from cram.results import METRICS, Results

    def history(status: str) -> list[dict]:
        row = {m: 1.0 for m in METRICS} | {"stored_cells": 3, "steps": 5, "status": status, "message": None}
        return [dict(row, status="completed"), row]

    runs = [Results.from_history("E", {}, history("diverged")) for _ in range(3)]
    runs[0].realizations = runs
    md = report.summary_markdown({"E": runs[0]}, trials=(1, 2))
    assert "| E | 3 | 2 | 0 |" in md and "nan" in md
    assert runs[0].divergence_trials() == [2, 2, 2]
