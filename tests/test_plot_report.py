"""Plots (cram.plot) and tables / result files (cram.report) on a small real study and on
hand-made results."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

matplotlib = pytest.importorskip("matplotlib")


import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.image import imread  # noqa: E402

import cram  # noqa: E402
from conftest import SHORT_MOVE, in_threads  # noqa: E402
from cram import (  # noqa: E402
    plot,
    report,
)
from cram.results import METRICS, Results, TrialLog  # noqa: E402

TRIALS = 3
FIGURES = (
    "fig6_learning_curve.png",
    "fig7_task_space_first.png",
    "fig8_task_space_last.png",
    "fig9_cartesian_last.png",
    "fig10_errors_last.png",
    "torques_last.png",
    "weights.png",
)


@pytest.fixture(scope="module")
def study() -> dict[str, Results]:
    """Schemes A and E and both baselines, 3 trials each, logs of trials 1 and 3."""
    configs = cram.paper_configs(("A", "E"), baselines=True, trials=TRIALS)
    results = cram.run_experiments(configs, jobs=2, progress=False, keep=(1, 10, -1))
    assert list(results) == ["A", "E", "model_based", "motor_pd"]
    for r in results.values():
        assert r.trials == TRIALS and sorted(r.logs) == [1, TRIALS]
    return results


def _history(n: int, diverge_at: int | None = None) -> list[dict]:
    rows = []
    for k in range(1, n + 1):
        row = {m: 0.01 / k for m in METRICS}
        row.update(stored_cells=10 * k, steps=100, status="completed", message=None)
        if k == diverge_at:
            row.update(status="diverged", message="state left the bounds", rms_tip_error=math.inf)
        rows.append(row)
    return rows


def _log(k: int, T: int = 200) -> TrialLog:
    t = np.linspace(0.0, 2.0, T)
    theta = np.stack([-0.9 + 0.1 * t, 1.8 + 0.05 * np.sin(t)], axis=1)
    tip = plot.arm_points(theta)[:, 2]
    arrays = {f: np.zeros((T, 2)) for f in cram.results.LOG_FIELDS}
    arrays.update(
        t=t,
        theta=theta,
        theta_d=theta,
        tip=tip + 1e-3 * np.sin(5 * t)[:, None],
        tip_d=tip,
        torque=np.stack([np.sin(t), np.cos(t)], axis=1),
        z_norm=np.zeros((T, 3)),
        r_norm=np.zeros((T, 3)),
    )
    return TrialLog(k, arrays)


def fake(name: str, n: int = 5, kind: str = "neuroadaptive", logs=(1,), diverge_at=None) -> Results:
    config = {"name": name, "controller": {"kind": kind}, "arm": {"kind": "elastic", "lengths": [1.0, 1.0]}}
    return Results.from_history(name, config, _history(n, diverge_at), {k: _log(k) for k in logs})


def assert_png(path, min_pixels=200) -> None:
    """The file is a readable PNG of reasonable size that is not one flat colour."""
    assert path.is_file() and path.stat().st_size > 5_000, path
    image = imread(path)
    assert image.ndim == 3 and image.shape[0] >= min_pixels and image.shape[1] >= min_pixels, image.shape
    rgb = image[..., :3]
    assert float(rgb.var()) > 1e-3, f"{path.name} is blank"
    colours = np.unique((rgb.reshape(-1, 3) * 255).astype(np.uint8), axis=0)
    assert len(colours) > 20, f"{path.name} has only {len(colours)} colours"


# -- plots -----------------------------------------------------------------------------------
def test_save_all_writes_every_figure(study, tmp_path):
    paths = plot.save_all(study, tmp_path / "figs")
    assert [p.name for p in paths] == list(FIGURES)
    for p in paths:
        assert p.parent == tmp_path / "figs"
        assert_png(p)
    # dpi 120 on a 5.2 × 4.6 inch panel per group and one for the overview
    assert imread(paths[0]).shape[:2] == (552, 3 * 624)


def test_save_all_in_worker_processes_writes_the_same_files(study, tmp_path):
    serial = plot.save_all(study, tmp_path / "serial", processes=1)
    forked = plot.save_all(study, tmp_path / "forked", processes=3)
    assert [p.name for p in forked] == [p.name for p in serial] == list(FIGURES)
    for a, b in zip(serial, forked):
        assert a.read_bytes() == b.read_bytes(), a.name


def test_save_all_from_two_threads_at_once(study, tmp_path):
    # Each call draws its own figures, though the workers' list is module-wide: two different
    # studies saved at once give the files each gives alone.

    first = next(iter(study))
    studies = {"a": study, "b": {first: study[first]}}
    alone = {n: plot.save_all(r, tmp_path / f"{n}-alone", processes=1) for n, r in studies.items()}
    paths: dict[str, list] = {}

    def save(name):
        paths[name] = plot.save_all(studies[name], tmp_path / name, processes=2)

    in_threads(save, [(n,) for n in studies])
    for name in studies:
        assert [p.name for p in paths[name]] == [p.name for p in alone[name]]
        for p, q in zip(paths[name], alone[name]):
            assert p.read_bytes() == q.read_bytes(), (name, p.name)
    assert (tmp_path / "a" / FIGURES[0]).read_bytes() != (tmp_path / "b" / FIGURES[0]).read_bytes()


def test_save_all_skips_figures_without_logs(tmp_path):
    results = {"A": fake("A", logs=(1,)), "PD": fake("PD", kind="motor_pd", logs=())}
    paths = plot.save_all(results, tmp_path)
    assert [p.name for p in paths] == ["fig6_learning_curve.png", "fig7_task_space_first.png", "weights.png"]
    assert not (tmp_path / "fig8_task_space_last.png").exists()
    for p in paths:
        assert_png(p)


def test_learning_curve_lines_and_styles(study):
    fig = plot.learning_curve(study)
    assert isinstance(fig, Figure)
    overview, without, with_robust = fig.axes  # A lacks the robust term, E has it
    assert overview.get_yscale() == "log"
    assert without.get_yscale() == with_robust.get_yscale() == "linear"
    # Every legend gives each line's value at the last trial, the overview's too.
    lines = {line.get_label().split(" — ")[0]: line for line in overview.get_lines()}
    shown = {"motor_pd": "PD", "model_based": "model-based"}  # a baseline shows its kind's label
    assert set(lines) >= {shown.get(name, name) for name in study}
    assert all(f"at trial {TRIALS}" in line.get_label() for line in overview.get_lines())
    for name, r in study.items():
        x, y = lines[shown.get(name, name)].get_data()
        np.testing.assert_array_equal(x, np.arange(1, TRIALS + 1))
        np.testing.assert_allclose(y, r.rms_tip_error * 1e3, rtol=1e-12)  # in mm
    assert lines["A"].get_linestyle() == "-" and lines["E"].get_linestyle() == "-"
    assert lines["model-based"].get_linestyle() != "-" and lines["PD"].get_linestyle() != "-"
    assert lines["A"].get_color() != lines["E"].get_color()
    assert lines["A"].get_marker() != lines["E"].get_marker()
    assert "mm" in overview.get_ylabel()
    assert overview.get_legend() is not None
    assert "diverged" not in lines  # nothing diverged in three trials
    # The group panels: no baselines, and each legend gives the value at the last trial.
    (a,) = without.get_lines()
    (e,) = with_robust.get_lines()
    last = study["E"].rms_tip_error[-1] * 1e3
    assert a.get_label().startswith("A — ") and e.get_label() == f"E — {last:.4g} mm at trial {TRIALS}"
    assert (
        "without the robust term" in without.get_title() and "with the robust term" in with_robust.get_title()
    )


def test_the_scheme_stored_in_the_config_gives_the_style_whatever_the_name():
    from cram.plot import _style

    mine = fake("my-run")
    mine.config["controller"]["scheme"] = "F"
    styles = _style._styles({"E": fake("E"), "my-run": mine, "custom": fake("custom")})
    f_style = _style._styles({"F": fake("F")})["F"]
    assert styles["my-run"] == f_style and styles["my-run"]["linestyle"] == "-."  # F: ours
    assert "marker" not in styles["custom"]  # neither a scheme name nor a stored scheme
    assert _style._scheme("my-run", mine) == "F" and _style._scheme("custom", fake("custom")) is None
    assert _style._display("my-run", mine) == f"my-run ({plot.NOT_THE_PAPERS})"  # F is ours


def test_styles_follow_the_core_scheme_list(monkeypatch):
    """A scheme the core lists that is not the paper's is drawn dash-dotted and labelled so."""
    from cram.plot import _style

    monkeypatch.setattr(_style, "SCHEMES", (*cram.SCHEMES, "Z"))
    results = {"E": fake("E"), "Z": fake("Z"), "PD": fake("PD", kind="motor_pd")}
    styles = _style._styles(results)
    assert styles["E"]["linestyle"] == "-" and styles["Z"]["linestyle"] == "-."
    assert styles["Z"]["color"] != styles["E"]["color"] and styles["Z"]["marker"] != styles["E"]["marker"]
    fig = plot.learning_curve(results)
    labels = [line.get_label().split(" — ")[0] for line in fig.axes[0].get_lines()]
    assert labels == ["E", f"Z ({plot.NOT_THE_PAPERS})", "PD"]


def test_groups():
    def learner(name, robust):
        r = fake(name)
        r.config["controller"]["modifications"] = {"robust_term": robust}
        return r

    results = {"A": learner("A", False), "D": learner("D", True), "PD": fake("PD", kind="motor_pd")}
    assert plot.groups(results) == [
        ("without the robust term", ["A"]),
        ("with the robust term", ["D"]),
        ("baselines", ["PD"]),
    ]
    assert plot.groups(results, baselines=False)[-1] == ("with the robust term", ["D"])
    assert plot.groups({"X": fake("X")}) == [("learning controllers", ["X"])]


def test_learning_curve_marks_diverged_trials_and_uses_given_axes():
    fig = Figure()
    ax = fig.add_subplot()
    out = plot.learning_curve({"B": fake("B", n=6, diverge_at=4)}, ax=ax)
    assert out is fig
    marks = [line for line in ax.get_lines() if line.get_label() == "diverged"]
    assert len(marks) == 1
    x, y = marks[0].get_data()
    assert list(x) == [4] and np.all(np.isfinite(y)) and y[0] > 10.0  # placed above the curve (10 mm)


def test_learning_curve_other_metric():
    fig = plot.learning_curve(fake("C"), metric="stored_cells")
    line = fig.axes[0].get_lines()[0]
    np.testing.assert_array_equal(line.get_ydata(), [10, 20, 30, 40, 50])
    with pytest.raises(KeyError):
        plot.learning_curve(fake("C"), metric="no_such_metric")


def test_arm_points_geometry():
    pts = plot.arm_points(np.array([0.0, np.pi / 2]), (1.0, 0.5))
    np.testing.assert_allclose(pts, [[0, 0], [1, 0], [1, 0.5]], atol=1e-15)
    many = plot.arm_points(np.zeros((4, 2)))
    assert many.shape == (4, 3, 2)


def test_task_space_arm_matches_logged_tip(study):
    """The arm drawn from the logged joint angles ends at the logged tip."""
    log = study["E"].trial(-1)
    tips = plot.arm_points(log.theta, (1.0, 1.0))[:, 2]
    np.testing.assert_allclose(tips, log.tip, atol=1e-9)


def test_task_space_panels_and_single_axes(study):
    fig = plot.task_space(study, 1)
    shown = [{"motor_pd": "PD", "model_based": "model-based"}.get(n, n) for n in study]
    panels = [a for a in fig.axes if a.get_visible() and a.get_title() in shown]
    assert [a.get_title() for a in panels] == shown
    for a in panels:
        assert a.get_aspect() == 1.0
        assert a.child_axes, "zoom inset missing"
        assert [t.get_text() for t in a.get_legend().get_texts()] == ["desired", "actual"]
        assert any(t.get_text().startswith("t = 0 s") for t in a.texts)  # the poses' times
        assert a.xaxis.get_tick_params()["labelbottom"]
    fig2 = Figure()
    ax = fig2.add_subplot()
    assert plot.task_space(study, -1, ax=ax, instants=3) is fig2
    labels = [line.get_label() for line in ax.get_lines()]
    assert "desired" in labels and all(name in labels for name in shown)
    assert "trial 3" in ax.get_title()
    with pytest.raises(KeyError):
        plot.task_space(study, 2)  # trial 2 was not kept


def test_cartesian_time_and_errors(study):
    fig = plot.cartesian_time(study, -1)
    groups = plot.groups(study)
    assert len(fig.axes) == 2 * len(groups)  # x and y rows, a column per group
    top, bottom = fig.axes[0], fig.axes[len(groups)]  # the first group's column: A
    log = study["A"].trial(-1)
    line = next(ln for ln in top.get_lines() if ln.get_label() == "A, actual")
    np.testing.assert_array_equal(line.get_xdata(), log.t)
    np.testing.assert_array_equal(line.get_ydata(), log.tip[:, 0])
    desired = next(ln for ln in bottom.get_lines() if ln.get_label() == "desired")
    np.testing.assert_array_equal(desired.get_ydata(), log.tip_d[:, 1])
    names = {ln.get_label() for a in fig.axes[: len(groups)] for ln in a.get_lines()}
    assert {"A, actual", "E, actual", "PD, actual"} <= names  # the kind's label, not its key

    fig = plot.cartesian_errors(study, -1)
    ex, ey = fig.axes[0], fig.axes[len(groups)]
    line = next(ln for ln in ey.get_lines() if ln.get_label() == "A")
    np.testing.assert_allclose(line.get_ydata(), (log.tip[:, 1] - log.tip_d[:, 1]) * 1e3)
    assert "mm" in ex.get_ylabel()
    # Each group on its own scale: E's panel is not stretched to PD's errors.
    e_axes = fig.axes[[g for g, _ in groups].index("with the robust term")]
    pd_axes = fig.axes[[g for g, _ in groups].index("baselines")]
    assert np.ptp(e_axes.get_ylim()) < np.ptp(pd_axes.get_ylim())


def test_cartesian_time_on_given_axes_and_wrong_count(study):
    fig = Figure()
    axes = fig.subplots(2, 1)
    assert plot.cartesian_time(study, 1, axes=axes) is fig
    with pytest.raises(ValueError):
        plot.cartesian_errors(study, 1, axes=[axes[0]])


def test_torques_and_weight_norms(study):
    fig = plot.torques(study, 1)
    assert len(fig.axes) == 2 * len(study)  # a row per controller, a column per joint
    log = study["motor_pd"].trial(1)
    row = list(study).index("motor_pd")
    (line,) = fig.axes[2 * row + 1].get_lines()
    assert line.get_label() == "PD"
    np.testing.assert_array_equal(line.get_ydata(), log.torque[:, 1])
    overlaid = Figure().subplots(2, 1)
    fig = plot.torques(study, 1, axes=overlaid)
    shown = [{"motor_pd": "PD", "model_based": "model-based"}.get(n, n) for n in study]
    assert [ln.get_label() for ln in overlaid[0].get_lines()] == shown

    fig = plot.weight_norms(study)
    norm_a, norm_e, cells_a, cells_e = fig.axes  # a column per group: A, then E
    assert [ln.get_label() for ln in norm_a.get_lines()] == ["A"]
    assert [ln.get_label() for ln in norm_e.get_lines()] == ["E"]  # the baselines learn nothing
    np.testing.assert_array_equal(norm_e.get_lines()[0].get_ydata(), study["E"].weight_norm)
    np.testing.assert_array_equal(cells_e.get_lines()[0].get_ydata(), study["E"].stored_cells)
    assert study["E"].stored_cells[-1] > 0
    both = Figure().subplots(2, 1)
    plot.weight_norms(study, ax=both)
    assert [ln.get_label() for ln in both[0].get_lines()] == ["A", "E"]


def test_plot_rejects_non_results():
    with pytest.raises(TypeError):
        plot.learning_curve({"A": [1, 2, 3]})


# -- tables ----------------------------------------------------------------------------------
def test_summary_rows(study):
    rows = report.summary_rows(study)
    # trial 10 is out of range for a 3-trial run; 1 and -1 → 3
    assert [(r["name"], r["trial"]) for r in rows] == [(n, k) for n in study for k in (1, TRIALS)]
    for row in rows:
        r = study[row["name"]]
        assert list(row) == ["name", "trial", "status", *METRICS]
        for m in METRICS:
            assert row[m] == r.metrics[m][row["trial"] - 1]
    assert [r["trial"] for r in report.summary_rows(study["A"], trials=(3, -1, 1))] == [3, 1]


def test_summary_csv_numbers_are_exact(study, tmp_path):
    path = report.write_summary_csv(study, tmp_path / "summary.csv")
    with path.open(newline="") as f:
        table = list(csv.reader(f))
    assert table[0] == list(report.CSV_HEADER)
    assert table[0][:4] == ["name", "trial", "status", "rms_tip_error [m]"]
    assert "rms_torque [N·m]" in table[0] and "weight_norm" in table[0]
    assert len(table) == 1 + 2 * len(study)
    for cells in table[1:]:
        name, trial = cells[0], int(cells[1])
        r = study[name]
        assert cells[2] == r.status[trial - 1]
        for m, text in zip(METRICS, cells[3:]):
            expected = r.metrics[m][trial - 1]
            if m in ("stored_cells", "steps"):
                assert int(text) == expected
            else:
                assert float(text) == expected, (name, trial, m, text, expected)  # bit-exact
    assert report.read_summary_csv(path) == report.summary_rows(study)


def test_summary_csv_nan_and_inf(tmp_path):
    r = fake("B", n=4, diverge_at=4)
    r.metrics["peak_tip_error"][3] = math.nan
    rows = report.read_summary_csv(report.write_summary_csv(r, tmp_path / "s.csv", trials=(4,)))
    assert rows[0]["status"] == "diverged"
    assert rows[0]["rms_tip_error"] == math.inf and math.isnan(rows[0]["peak_tip_error"])


def test_summary_markdown(study, tmp_path):
    path = report.write_summary_md(study, tmp_path / "summary.md")
    text = path.read_text(encoding="utf-8")
    table = [line for line in text.splitlines() if line.startswith("|")]
    assert len(table) == 2 + len(study)
    header = [c.strip() for c in table[0].strip("|").split("|")]
    for column in (
        "RMS error, trial 1 [mm]",
        "RMS error, trial 10 [mm]",
        "RMS error, last trial [mm]",
        "peak error [mm]",
        "RMS velocity error [mm/s]",
        "residual vibration [mm/s]",
        "RMS torque [N·m]",
        "RMS torque increment [N·m]",
        "stored cells",
        "weight norm",
    ):
        assert column in header
    assert "residual vibration" in text.split("|")[0]  # explained above the table
    row = {c.strip() for c in table[2].strip("|").split("|")}
    e = study["A"]
    assert f"{e.rms_tip_error[0] * 1e3:.4g}" in row and f"{e.rms_tip_error[-1] * 1e3:.4g}" in row
    assert "—" in row  # trial 10 was not run
    assert str(e.stored_cells[-1]) in row


def test_summary_markdown_reports_divergence():
    text = report.summary_markdown({"B": fake("B", n=6, diverge_at=4)})
    assert "diverged at trial 4" in text


# -- npz -------------------------------------------------------------------------------------
def test_results_npz_round_trip(study, tmp_path):
    path = report.write_results_npz(study, tmp_path / "results.npz")
    assert path.name == "results.npz" and path.is_file()
    back = report.read_results_npz(path)
    assert list(back) == list(study)
    for name, r in study.items():
        b = back[name]
        assert b.name == name and b.status == r.status and b.interrupted == r.interrupted
        for m in METRICS:
            assert b.metrics[m].dtype == r.metrics[m].dtype
            np.testing.assert_array_equal(b.metrics[m], r.metrics[m])
        assert sorted(b.logs) == sorted(r.logs)
        for k, log in r.logs.items():
            assert set(b.logs[k].arrays) == set(log.arrays)
            for f, v in log.arrays.items():
                np.testing.assert_array_equal(b.logs[k].arrays[f], v)
        assert b.config == r.config
        assert cram.ExperimentConfig(b.config) == cram.ExperimentConfig(r.config)


def test_results_npz_keeps_interrupted_and_odd_names(tmp_path):
    a = fake("run/1", n=2, logs=(2,))
    a.interrupted = True
    b = fake("run", n=3, logs=())
    a.config = b.config = {}
    back = report.read_results_npz(report.write_results_npz({"run/1": a, "run": b}, tmp_path / "x.npz"))
    assert list(back) == ["run/1", "run"]
    assert back["run/1"].interrupted and not back["run"].interrupted
    assert back["run"].trials == 3 and back["run/1"].trials == 2
    assert sorted(back["run/1"].logs) == [2] and not back["run"].logs
    with pytest.raises(ValueError):
        np.savez(tmp_path / "other.npz", a=np.zeros(2))
        report.read_results_npz(tmp_path / "other.npz")


def _drawn(fig):
    fig.canvas.draw()
    return fig


def test_learning_curve_axes_read_as_numbers(short_result):
    pytest.importorskip("matplotlib")
    from cram import plot

    study = {
        "E": short_result,
        "PD": cram.Learner(cram.ElasticArm.paper(), SHORT_MOVE, cram.MotorPd()).run(trials=2),
    }
    fig = _drawn(plot.learning_curve(study))
    for ax in fig.axes:
        ticks = [t for t in ax.get_xticks() if ax.get_xlim()[0] <= t <= ax.get_xlim()[1]]
        assert ticks and all(float(t).is_integer() for t in ticks), ticks
        labels = [t.get_text() for t in ax.get_yticklabels() + ax.get_yticklabels(minor=True)]
        assert not [s for s in labels if "times" in s or "×" in s or "^" in s], labels
        assert [s for s in labels if s], "a bare axis"
        legend = [t.get_text() for t in ax.get_legend().get_texts()]
        assert all("at trial 2" in s for s in legend), legend


def test_reprs_are_one_short_line(short_result, sweep_results):
    for obj in (
        short_result,
        short_result.trial(2),
        sweep_results,
        cram.ExperimentConfig.paper("E"),
        SHORT_MOVE,
    ):
        text = repr(obj)
        assert "\n" not in text and len(text) < 300, text
    assert repr(short_result).startswith("Results('E', 2 trials, last rms_tip_error=")
    assert repr(short_result.trial(2)) == "TrialLog(trial 2, 1500 samples, t = 0 … 1.499 s)"
    assert "2 points: 2 completed" in repr(sweep_results)
