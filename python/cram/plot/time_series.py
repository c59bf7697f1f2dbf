"""Time series of one trial: Cartesian coordinates and errors (Figs. 9 and 10), torques."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .._study import ResultsLike, as_study
from ..results import Results, TrialLog
from ._style import (
    _DESIRED,
    _axes_list,
    _group_panels,
    _label,
    _new_figure,
    _plain,
    _styles,
    _trial_logs,
    _trial_title,
)
from .joint_space import _LIMIT, joint_torques, torque_limits


def _time_grid(
    results: dict[str, Results],
    logs: dict[str, tuple[int, TrialLog]],
    axes: Any,
    draw: Any,
    title: str,
    ylabels: Sequence[str],
) -> Any:
    """Rows ``ylabels`` against time: on the two axes given, every experiment; on a new
    figure, a column per group ([`groups()`][cram.plot.groups]), each panel with its own scale."""
    styles = _styles(results)
    if axes is not None:
        fig, axes = _axes_list(axes, len(ylabels), (0, 0))
        columns: list[tuple[str | None, list[str], Any]] = [(None, list(logs), axes)]
    else:
        panels = _group_panels(logs, results)
        fig, flat = _new_figure(
            len(ylabels), len(panels), size=(4.6 * len(panels) + 0.6, 2.8 * len(ylabels) + 0.8), sharex=True
        )
        columns = [(g, names, flat[c :: len(panels)]) for c, (g, names) in enumerate(panels)]
    for group, names, col in columns:
        for i, a in enumerate(col):
            for name in names:
                k, log = logs[name]
                draw(a, i, log, _label(name, k, logs, results), _plain(styles[name]))
            draw(a, i, None, None, None)
            a.set_ylabel(ylabels[i])
            a.grid(True, alpha=0.4)
        col[-1].set_xlabel("t [s]")
        if group is not None:
            col[0].set_title(group)
        col[0].legend(fontsize="small", ncol=2 if len(names) > 4 else 1)
    fig.suptitle(f"{title}, {_trial_title(logs)}")
    return fig


def _coordinates(logs: dict[str, tuple[int, TrialLog]]) -> str:
    """The tip's coordinates: ``"xy"`` for planar arms, ``"xyz"`` when any arm is spatial."""
    return "xyz"[: max(log.tip.shape[1] for _, log in logs.values())]


def cartesian_time(results: ResultsLike, trial: int, axes: Any = None) -> Any:
    """Fig. 9: tip x(t) and y(t) of ``trial``, desired and actual, in two rows (three, with
    z(t), for a spatial arm): on the ``axes`` given (one per row), or on a new figure with a
    column per group of experiments ([`groups()`][cram.plot.groups]), each on its own scale."""
    results = as_study(results)
    logs = _trial_logs(results, trial)
    first = next(iter(logs.values()))[1]

    def draw(a: Any, i: int, log: TrialLog | None, label: str | None, style: Any) -> None:
        if log is None:
            if i < first.tip_d.shape[1]:
                a.plot(first.t, first.tip_d[:, i], zorder=5, **_DESIRED)
        elif i < log.tip.shape[1]:
            a.plot(log.t, log.tip[:, i], label=f"{label}, actual", **style)

    labels = tuple(f"{c} [m]" for c in _coordinates(logs))
    return _time_grid(results, logs, axes, draw, "Tip position, desired and actual", labels)


def cartesian_errors(results: ResultsLike, trial: int, axes: Any = None) -> Any:
    """Fig. 10: tip errors x − x_d and y − y_d (mm) of ``trial`` against time, in two rows
    (three, with z − z_d, for a spatial arm): on the ``axes`` given (one per row), or on a new
    figure with a column per group of experiments ([`groups()`][cram.plot.groups]), each on
    its own scale."""
    results = as_study(results)
    logs = _trial_logs(results, trial)

    def draw(a: Any, i: int, log: TrialLog | None, label: str | None, style: Any) -> None:
        if log is None:
            a.axhline(0.0, color="black", linewidth=0.6)
        elif i < log.tip.shape[1]:
            a.plot(log.t, log.tip_error[:, i] * 1e3, label=label, **style)

    labels = tuple(f"{c} − {c}$_d$ [mm]" for c in _coordinates(logs))
    return _time_grid(results, logs, axes, draw, "Tip error", labels)


def torques(results: ResultsLike, trial: int, axes: Any = None) -> Any:
    """Motor torque of each joint (N·m) of ``trial`` against time, with the actuator's torque
    limits (red, dashed) where the config sets them. Two-joint arms: on a new figure one row
    per controller and a column per joint, each panel on its own scale. Any other number of
    joints: [`joint_torques()`][cram.plot.joint_torques] (a row per joint, a column per
    controller). On the axes given (one per joint), every controller overlaid."""
    results = as_study(results)
    logs = _trial_logs(results, trial)
    styles = _styles(results)
    joints = max(log.torque.shape[1] for _, log in logs.values())
    if joints != 2:
        return joint_torques(results, trial, axes)
    limits = {name: torque_limits(results[name], log.torque.shape[1]) for name, (_, log) in logs.items()}
    if axes is not None:
        fig, axes = _axes_list(axes, joints, (0, 0))
        rows = [(list(logs), axes)]
    else:
        n = len(logs)
        fig, flat = _new_figure(n, joints, size=(5.0 * joints, 1.9 * n + 0.8), sharex=True)
        rows = [([name], flat[r * joints : (r + 1) * joints]) for r, name in enumerate(logs)]
    for names, row in rows:
        for j, a in enumerate(row):
            for name in names:
                k, log = logs[name]
                if j < log.torque.shape[1]:
                    label = _label(name, k, logs, results)
                    a.plot(log.t, log.torque[:, j], label=label, **{**_plain(styles[name]), "linewidth": 1.0})
            limit = next((lim[j] for n in names if (lim := limits[n]) is not None), None)
            if limit is not None and np.isfinite(limit):
                for sign in (1.0, -1.0):
                    a.axhline(sign * limit, **_LIMIT, label=f"limit ±{limit:.3g} N·m" if sign > 0 else None)
            a.set_ylabel(f"u$_{j + 1}$ [N·m]")
            a.grid(True, alpha=0.4)
        row[0].legend(fontsize="small", loc="upper right", ncol=2 if len(names) > 4 else 1)
    for a in rows[-1][1] if axes is None else axes[-1:]:
        a.set_xlabel("t [s]")
    fig.suptitle(f"Motor torques, {_trial_title(logs)}")
    return fig
