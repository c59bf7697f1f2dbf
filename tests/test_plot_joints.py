"""Joint-space figures (cram.plot) for arms of 1, 3 and 7 joints on joint-space tasks: a row
per joint on a shared time axis, labels naming the joint and the unit, the data drawn being
the logged data, torque limits drawn when the config sets them; and what `save_all` writes
for joint-space studies while the paper's two-link catching figures keep their layout."""

from __future__ import annotations

import numpy as np
import pytest

matplotlib = pytest.importorskip("matplotlib")

from matplotlib.figure import Figure  # noqa: E402
from matplotlib.image import imread  # noqa: E402

import cram  # noqa: E402
from cram import plot  # noqa: E402
from cram.results import Results  # noqa: E402

SIZES = [1, 3, 7]
LIMIT = 0.15
#: How the figures name scheme F.
F = "F (ours, not the paper's)"


def move(n: int) -> cram.PointToPoint:
    start = np.linspace(-0.3, 0.3, n)
    return cram.PointToPoint(start, start + 0.05, move_time=1.5, hold_time=0.1)


def run(n: int, controller, name: str, limit: float | None = None) -> Results:
    trial = {"actuator": {"torque_limit": [limit] * n}} if limit is not None else None
    learner = cram.Learner(cram.ElasticArm(joints=n), move(n), controller, trial=trial, name=name)
    return learner.run(trials=2, keep=[1, 2], stop_on_divergence=False)


@pytest.fixture(scope="module")
def studies() -> dict[int, dict[str, Results]]:
    """Per joint count: PD with a torque limit (below its peak torque: the limit acts) and our
    scheme F without, two trials each (both kept whatever their outcome)."""
    return {
        n: {"PD": run(n, cram.MotorPd(), "PD", LIMIT), "F": run(n, cram.Neuroadaptive.paper("F"), "F")}
        for n in SIZES
    }


def visible(fig) -> list:
    return [a for a in fig.axes if a.get_visible()]


def line(ax, label: str):
    """The line of ``label`` (whose label may go on to say how the trial ended)."""
    found = [
        ln for ln in ax.get_lines() if ln.get_label() == label or ln.get_label().startswith(f"{label} — ")
    ]
    assert len(found) == 1, [ln.get_label() for ln in ax.get_lines()]
    return found[0]


def columns(fig, n: int) -> list[list]:
    """The axes of a new joint-space figure by column, top to bottom."""
    axes = visible(fig)
    assert len(axes) % n == 0, len(axes)
    cols = len(axes) // n
    return [axes[c::cols] for c in range(cols)]


@pytest.mark.parametrize("n", SIZES)
def test_joint_time_has_a_row_per_joint_with_the_logged_angles(studies, n):
    study = studies[n]
    fig = plot.joint_time(study, -1)
    cols = columns(fig, n)
    assert len(cols) == len(plot.groups(study))  # a column per group: F, then the baseline PD
    f_col = cols[0]
    log = study["F"].trial(-1)
    for j, a in enumerate(f_col):
        assert a.get_ylabel() == f"joint {j + 1}\nθ [rad]"
        np.testing.assert_array_equal(line(a, f"{F}, actual").get_ydata(), log.theta[:, j])
        np.testing.assert_array_equal(line(a, "desired").get_ydata(), log.theta_d[:, j])
        # One time axis: shared by every row, labelled at the bottom only.
        assert a.get_shared_x_axes().joined(a, f_col[-1])
        assert a.get_xlabel() == ("t [s]" if j == n - 1 else "")
    # The legend is the figure's, beside the panels, not over the data of one.
    assert not any(a.get_legend() for a in fig.axes)
    (legend,) = fig.legends
    assert {t.get_text().split(" — ")[0] for t in legend.get_texts()} == {
        f"{F}, actual",
        "PD, actual",
        "desired",
    }
    # A trial that did not complete says so, and ends in a cross.
    for r, text in ((study["F"], f"{F}, actual"), (study["PD"], "PD, actual")):
        label = line(f_col[0] if r is study["F"] else cols[1][0], text).get_label()
        assert (" — diverged at t = " in label) == (r.status[-1] == "diverged"), label
    assert "trial 2" in fig._suptitle.get_text()
    # The height grows with the joints, within a screen for seven.
    height = fig.get_size_inches()[1]
    assert 3.0 <= height <= 11.0, height


@pytest.mark.parametrize("n", SIZES)
def test_joint_errors_are_in_mrad_per_joint(studies, n):
    study = studies[n]
    fig = plot.joint_errors(study, 1)
    pd_col = columns(fig, n)[1]
    log = study["PD"].trial(1)
    for j, a in enumerate(pd_col):
        assert a.get_ylabel() == f"joint {j + 1}\nθ − θ$_d$ [mrad]"
        np.testing.assert_allclose(line(a, "PD").get_ydata(), (log.theta[:, j] - log.theta_d[:, j]) * 1e3)
    assert "trial 1" in fig._suptitle.get_text()


def limit_lines(ax) -> list[float]:
    return sorted(
        float(ln.get_ydata()[0])
        for ln in ax.get_lines()
        if ln.get_linestyle() == "--"
        and ln.get_color() == "#d62728"
        and len(set(np.atleast_1d(ln.get_ydata()))) == 1
    )


@pytest.mark.parametrize("n", SIZES)
def test_torques_against_their_limits_a_row_per_joint_a_column_per_controller(studies, n):
    study = studies[n]
    fig = plot.torques(study, -1)  # any N but 2: the joint-space layout
    pd_col, f_col = columns(fig, n)
    # The column's title: the controller, the limit when every joint shares one, how it ended.
    assert pd_col[0].get_title() == f"PD\ntorque limit ±{LIMIT:.3g} N·m"
    assert f_col[0].get_title().split("\n")[0] == F
    log = study["PD"].trial(-1)
    for j, (a, b) in enumerate(zip(pd_col, f_col)):
        assert a.get_ylabel() == b.get_ylabel() == f"joint {j + 1}\nu [N·m]"
        np.testing.assert_array_equal(line(a, "PD").get_ydata(), log.torque[:, j])
        assert np.all(np.abs(log.torque[:, j]) <= LIMIT)
        assert limit_lines(a) == [-LIMIT, LIMIT]  # the PD run has a limit
        assert limit_lines(b) == []  # F has none
    (legend,) = fig.legends
    assert "torque limit ±u$_{max}$" in [t.get_text() for t in legend.get_texts()]
    # Where the limit cut the command, the commanded torque is drawn too, beyond the limit.
    commanded = [
        ln for a in pd_col for ln in a.get_lines() if ln.get_label() == "commanded (before the limit)"
    ]
    assert commanded and max(np.abs(ln.get_ydata()).max() for ln in commanded) > LIMIT
    # The given axes (one per joint): every controller overlaid.
    axes = Figure().subplots(n, 1, squeeze=False)[:, 0]
    plot.joint_torques(study, 1, axes=axes)
    assert {"PD", F} <= {ln.get_label() for ln in axes[0].get_lines()}
    with pytest.raises(ValueError, match=f"expected {n} axes"):
        plot.joint_torques(study, 1, axes=axes[:-1] if n > 1 else [*axes, axes[0]])


@pytest.mark.parametrize("n", SIZES)
def test_torque_increments_per_period_on_a_log_scale(studies, n):
    study = studies[n]
    fig = plot.torque_increments(study, -1)
    pd_col, _ = columns(fig, n)
    log = study["PD"].trial(-1)
    for j, a in enumerate(pd_col):
        assert a.get_yscale() == "log" and a.get_ylabel() == f"joint {j + 1}\n|Δu| [N·m]"
        ln = line(a, "PD")
        np.testing.assert_array_equal(ln.get_xdata(), log.t[1:])
        np.testing.assert_array_equal(ln.get_ydata(), np.abs(np.diff(log.torque[:, j])))


@pytest.mark.parametrize("n", SIZES)
def test_learning_curves_of_joint_and_tip_errors(studies, n):
    study = studies[n]
    fig = plot.learning_curves(study)
    axes = visible(fig)
    cols = 1 + len(plot.groups(study, baselines=False))
    assert len(axes) == 2 * cols  # a row per metric: the joint error, then the tip error
    joint, tip = axes[0], axes[cols]
    assert joint.get_ylabel() == "RMS joint error [mrad]" and tip.get_ylabel() == "RMS tip error [mm]"
    e = next(ln for ln in joint.get_lines() if ln.get_label().startswith("F"))
    np.testing.assert_allclose(e.get_ydata(), study["F"].rms_joint_error * 1e3)
    assert np.all(study["F"].rms_joint_error > 0)
    # The joint error is the RMS over the trial of ‖θ − θ_d‖, from the same periods as the log.
    log = study["F"].trial(2)
    rms = np.sqrt(np.mean(np.sum(log.joint_error**2, axis=1)))
    np.testing.assert_allclose(study["F"].rms_joint_error[1], rms, rtol=1e-9)
    with pytest.raises(KeyError, match="unknown metric"):
        plot.learning_curves(study, metrics=("rms_joint_eror",))


def test_save_all_writes_the_joint_space_figures(studies, tmp_path):
    # One joint here, at a low resolution to stay cheap (three joints: `cram run` in test_joints.py).
    study = studies[1]
    assert not plot.is_task_space(study)
    paths = plot.save_all(study, tmp_path, processes=1, dpi=40)
    assert [p.name for p in paths] == [
        "learning_curve_joints.png",
        "joints_last.png",
        "joint_errors_first.png",
        "joint_errors_last.png",
        "torques_last.png",
        "torque_increments_last.png",
        "weights.png",
    ]
    for p in paths:
        image = imread(p)
        assert image.shape[0] >= 100 and image.shape[1] >= 200 and float(image[..., :3].var()) > 1e-3, p.name
    assert not (tmp_path / "fig7_task_space_first.png").exists()


def test_task_space_and_cartesian_figures_draw_planar_chains_of_any_length(studies):
    three = studies[3]["PD"]
    fig = plot.task_space(three, -1, instants=3)
    (panel,) = visible(fig)[:1]
    poses = [ln for ln in panel.get_lines() if len(ln.get_xdata()) == 4]  # base, 2 elbows, tip
    assert len(poses) == 3
    log = three.trial(-1)
    lengths = three.config["arm"]["lengths"]
    np.testing.assert_allclose(plot.arm_points(log.theta, lengths)[:, -1], log.tip, atol=1e-9)
    one = studies[1]["PD"]
    assert plot.task_space(one, 1, instants=2) is not None
    np.testing.assert_allclose(
        plot.arm_points(one.trial(1).theta, one.config["arm"]["lengths"])[:, -1], one.trial(1).tip, atol=1e-9
    )
    with pytest.raises(ValueError, match="`arm_lengths` has 2 values, but 'PD' has 3 joints"):
        plot.task_space(three, -1, arm_lengths=(1.0, 1.0))
    with pytest.raises(ValueError, match="one angle per link"):
        plot.arm_points(np.zeros(3), (1.0, 1.0))
    fig = plot.cartesian_time(studies[7], -1)
    assert [a.get_ylabel() for a in fig.axes[:: len(fig.axes) // 2]] == ["x [m]", "y [m]"]


def test_two_link_figures_keep_their_layout():
    """On two joints the torque figure stays a row per controller and a column per joint, now
    with the limit lines when a limit is set; a two-joint joint-space task gets the
    joint-space set from save_all."""
    pd = run(2, cram.MotorPd(), "PD", LIMIT)
    fig = plot.torques(pd, -1)
    assert len(fig.axes) == 2 and [a.get_ylabel() for a in fig.axes] == ["u$_1$ [N·m]", "u$_2$ [N·m]"]
    assert limit_lines(fig.axes[0]) == [-LIMIT, LIMIT]
    assert not plot.is_task_space(pd)  # a point-to-point move: joint space
    catching = Results.from_history("F", {"trajectory": {"kind": "catching"}}, [])
    assert plot.is_task_space(catching) and plot.is_task_space({"F": catching})


def test_the_summary_of_a_joint_space_study_leads_with_the_joint_error(studies):
    from cram import report

    study = studies[3]
    text = report.summary_markdown(study, trials=(1, -1))
    header, _, *rows = [line for line in text.splitlines() if line.startswith("|")]
    columns = [c.strip() for c in header.strip("|").split("|")]
    assert columns[2:5] == [
        "RMS joint error, trial 1 [mrad]",
        "RMS joint error, last trial [mrad]",
        "RMS tip error [mm]",
    ]
    cells = [c.strip() for c in rows[0].strip("|").split("|")]
    pd = study["PD"]
    assert (
        cells[2] == f"{pd.rms_joint_error[0] * 1e3:.4g}" and cells[4] == f"{pd.rms_tip_error[-1] * 1e3:.4g}"
    )
    assert "joint angle error" in text


def test_a_spatial_arm_with_per_joint_limits():
    """The Panda from its URDF (7 joints, a 3-D tip, effort limits of 87 and 12 N·m): the tip in
    x, y and z, no planar drawing, each joint's own limit in its row's label."""
    robots = pytest.importorskip("cram.robots")
    try:
        panda = robots.example_robot("panda")
    except Exception as e:  # example-robot-data missing
        pytest.skip(f"no example-robot-data: {e}")
    arm = robots.UrdfArm.from_urdf(panda, stiffness=1e4, motor_inertia=0.5)
    start = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
    move = cram.PointToPoint(start, start + 0.05, move_time=0.1, hold_time=0.0)
    limits = [float(v) for v in arm.effort_limits]
    trial = {"actuator": {"torque_limit": limits}}
    r = cram.Learner(arm, move, cram.MotorPd(kp=300.0, kd=30.0), name="PD", trial=trial).run(1, keep=[1])
    fig = plot.cartesian_time(r, 1)
    assert [a.get_ylabel() for a in fig.axes] == ["x [m]", "y [m]", "z [m]"]
    np.testing.assert_array_equal(line(fig.axes[2], "PD, actual").get_ydata(), r.trial(1).tip[:, 2])
    with pytest.raises(ValueError, match="spatial chain"):
        plot.task_space(r, 1)
    (col,) = columns(plot.torques(r, 1), 7)
    assert sorted(set(limits)) == [12.0, 87.0]
    for j, a in enumerate(col):
        assert a.get_ylabel() == f"joint {j + 1}: ±{limits[j]:.3g} N·m\nu [N·m]"
        assert limit_lines(a) == [-limits[j], limits[j]]
    assert col[0].get_title() == "PD"  # the limits differ: none in the title


def test_a_study_of_arms_of_different_joint_counts():
    """Each experiment's limits are its own (two values on a two-joint arm beside a
    three-joint one), and a row an arm does not have says so instead of staying blank."""
    two = run(2, cram.MotorPd(), "two", None)
    two.config["trial"]["actuator"]["torque_limit"] = [0.1, 0.2]
    study = {"two": two, "three": run(3, cram.MotorPd(), "three", LIMIT)}
    fig = plot.torques(study, -1)
    two_col, three_col = columns(fig, 3)
    assert limit_lines(two_col[1]) == [-0.2, 0.2] and limit_lines(three_col[2]) == [-LIMIT, LIMIT]
    assert [t.get_text() for t in two_col[2].texts] == ["no joint 3"] and not two_col[2].get_lines()
    fig = plot.joint_errors(study, -1)
    (col,) = columns(fig, 3)  # both are baselines: one group
    assert len(col[2].get_lines()) == 2  # three's error and the zero line
