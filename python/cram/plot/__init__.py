"""Plots of learning trials: the paper's Figs. 6–10, torques and weight norms; for
joint-space tasks and arms of any number of joints, joint-space figures (a row per joint).

Every function takes the results as a ``dict[str, Results]`` (name → results, in plotting
order) or a single [`Results`][cram.Results], draws on the axes given (``ax`` / ``axes``) or on a
new `matplotlib.figure.Figure`, and returns the figure. Figures are made without
pyplot, so nothing global (the backend, the current figure) changes and no display is
needed: ``fig.savefig("fig6.png")`` works anywhere. matplotlib is imported only when a
function runs (``pip install 'cram-control[plot]'``).

Styles follow the scheme labels the core lists ([`cram.SCHEMES`][cram.SCHEMES]): the paper's schemes
solid in colour, each with its own marker; a scheme that is not the paper's dash-dotted,
thicker, and labelled so in the legend; the baselines (model-based, PD) dashed in grey.
On a new figure, experiments are drawn in groups with a scale each, so that the schemes
without the robust term, those with it and the baselines can all be read: the paper's
ordering A > B > C > D > E shows within and across the groups. Lengths are shown in mm,
velocities in mm/s.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .._render import render
from .._study import ResultsLike, as_study, is_task_space
from ._style import BASELINE_KINDS, NOT_THE_PAPERS, MissingLogError, groups
from .curves import learning_curve, learning_curves, weight_norms
from .joint_space import joint_errors, joint_time, joint_torques, torque_increments
from .task_space import arm_points, task_space
from .time_series import cartesian_errors, cartesian_time, torques


def _unless_missing(make: Any) -> Any:
    """``make()``, or None when the trial it draws was not kept."""
    try:
        return make()
    except MissingLogError:
        return None


def save_all(
    results: ResultsLike,
    out_dir: str | Path,
    first: int = 1,
    last: int | None = None,
    dpi: int = 120,
    processes: int | None = None,
) -> list[Path]:
    """Write every figure as PNG into ``out_dir`` (created if needed) and return the paths
    written, in order. A figure whose trial no experiment kept a log of is skipped.

    For the paper's catching task on its two-link arm ([`is_task_space()`][cram.plot.is_task_space]):
    fig6_learning_curve, fig7_task_space_first (trial ``first``), fig8_task_space_last (trial
    ``last``, default each experiment's last), fig9_cartesian_last, fig10_errors_last,
    torques_last and weights. For a joint-space task (point-to-point, periodic, sampled) or an
    arm of other than two joints, the joint-space figures: learning_curve_joints (the RMS joint
    and tip errors per trial), joints_last (desired and actual angles), joint_errors_first,
    joint_errors_last, torques_last (against the torque limits), torque_increments_last and
    weights; each joint in a row of its own.

    The figures are drawn by up to ``processes`` forked worker processes at once (default:
    the number of CPUs); with ``processes=1`` one after the other in this process. The files
    are the same either way."""
    results = as_study(results)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    last_trial = -1 if last is None else last
    if is_task_space(results):
        jobs = [
            ("fig6_learning_curve.png", lambda: learning_curve(results)),
            ("fig7_task_space_first.png", lambda: _unless_missing(lambda: task_space(results, first))),
            ("fig8_task_space_last.png", lambda: _unless_missing(lambda: task_space(results, last_trial))),
            ("fig9_cartesian_last.png", lambda: _unless_missing(lambda: cartesian_time(results, last_trial))),
            ("fig10_errors_last.png", lambda: _unless_missing(lambda: cartesian_errors(results, last_trial))),
            ("torques_last.png", lambda: _unless_missing(lambda: torques(results, last_trial))),
            ("weights.png", lambda: weight_norms(results)),
        ]
        return render(jobs, out, dpi, processes, first=("task_space", "torques"))
    jobs = [
        ("learning_curve_joints.png", lambda: learning_curves(results)),
        ("joints_last.png", lambda: _unless_missing(lambda: joint_time(results, last_trial))),
        ("joint_errors_first.png", lambda: _unless_missing(lambda: joint_errors(results, first))),
        ("joint_errors_last.png", lambda: _unless_missing(lambda: joint_errors(results, last_trial))),
        ("torques_last.png", lambda: _unless_missing(lambda: torques(results, last_trial))),
        (
            "torque_increments_last.png",
            lambda: _unless_missing(lambda: torque_increments(results, last_trial)),
        ),
        ("weights.png", lambda: weight_norms(results)),
    ]
    return render(jobs, out, dpi, processes, first=("torque",))


__all__ = [
    "learning_curve",
    "learning_curves",
    "joint_time",
    "joint_errors",
    "joint_torques",
    "torque_increments",
    "is_task_space",
    "task_space",
    "cartesian_time",
    "cartesian_errors",
    "torques",
    "weight_norms",
    "save_all",
    "arm_points",
    "groups",
    "MissingLogError",
    "NOT_THE_PAPERS",
    "BASELINE_KINDS",
]
