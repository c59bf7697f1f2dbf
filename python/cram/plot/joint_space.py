"""Joint-space figures of one trial, for arms of any number of joints (1 to 7) and for tasks
given in joint space (point-to-point, periodic, sampled): per joint, the desired and actual
angle and the error against time, the torque against its limit and the torque increment per
control period, each joint in a row of its own on a shared time axis."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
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

#: The colour of the actuator's torque limit lines.
_LIMIT = {"color": "#d62728", "linestyle": "--", "linewidth": 1.0}


def torque_limits(r: Results, joints: int) -> np.ndarray | None:
    """The actuator's torque limit of each joint (N·m) from the config's
    ``trial.actuator.torque_limit`` (one value for every joint or one per joint), None when no
    limit is set; an infinite entry is no limit on that joint."""
    trial = r.config.get("trial") if isinstance(r.config, Mapping) else None
    actuator = trial.get("actuator") if isinstance(trial, Mapping) else None
    limit = actuator.get("torque_limit") if isinstance(actuator, Mapping) else None
    if not limit:
        return None
    values = np.asarray(limit, dtype=float).ravel()
    if values.size == 1:
        values = np.full(joints, values[0])
    if values.size != joints:
        raise ValueError(
            f"experiment {r.name!r}: trial.actuator.torque_limit has {values.size} values for {joints} joints"
        )
    return values


def _outcome(r: Results, k: int, log: TrialLog) -> str | None:
    """How trial ``k`` of ``r`` ended when it did not complete (``"diverged at t = 0.73 s"``),
    None when it completed."""
    status = r.status[k - 1] if 0 < k <= len(r.status) else "completed"
    if status == "completed":
        return None
    end = f" at t = {log.t[-1]:.3g} s" if len(log) else ""
    return f"{status}{end}"


def _mark_end(a: Any, log: TrialLog, y: np.ndarray) -> None:
    """A red cross at the last sample of a trial that did not complete."""
    if len(log) and len(y):
        a.plot([log.t[-1]], [y[-1]], linestyle="none", marker="x", markersize=8, color="#d62728", zorder=6)


def _no_joint(a: Any, j: int) -> None:
    """Mark a panel of joint ``j`` (0-based) that no experiment drawn on it has."""
    a.text(0.5, 0.5, f"no joint {j + 1}", transform=a.transAxes, ha="center", va="center", color="0.5")
    a.set_yticks([])


def _row_height(rows: int) -> float:
    """Inches per row: full panels for one or two rows, compact ones for up to seven."""
    return 2.4 if rows <= 2 else (1.8 if rows <= 3 else 1.3)


def _joints_of(logs: dict[str, tuple[int, TrialLog]]) -> int:
    return max(log.theta.shape[1] for _, log in logs.values())


def _outside_legend(fig: Any, axes: Sequence[Any]) -> None:
    """One legend for the figure, right of the panels (never over the data): every label
    drawn, once, in the order first drawn."""
    handles: dict[str, Any] = {}
    for a in axes:
        for h, label in zip(*a.get_legend_handles_labels()):
            if not label.startswith("_"):
                handles.setdefault(label, h)
    if handles:
        fig.legend(list(handles.values()), list(handles), loc="outside right upper", fontsize="small")


def _joint_rows(
    results: dict[str, Results],
    logs: dict[str, tuple[int, TrialLog]],
    axes: Any,
    draw: Any,
    title: str,
    ylabel: str,
    *,
    by_experiment: bool = False,
    guide: Any = None,
    log_scale: bool = False,
    ylabel_extra: Any = None,
    title_extra: Any = None,
) -> Any:
    """One row per joint against time: on the axes given (one per joint), every experiment
    overlaid; on a new figure, a column per group ([`groups()`][cram.plot.groups]) or, with
    ``by_experiment``, per experiment (its title the experiment's name and, if the trial did
    not complete, how it ended), each panel on its own scale, the legend right of the panels.

    ``draw(a, j, name, log, label, style)`` draws joint ``j`` of one experiment and returns the
    values drawn (a cross marks the last of a trial that did not complete); ``guide(a, j,
    log)`` draws what the panel's experiments share (the desired angle, a zero line) over
    them; ``ylabel_extra(name, j)`` adds to the first line of a panel's label and
    ``title_extra(name)`` a line to a column's title, in columns of one experiment."""
    styles = _styles(results)
    joints = _joints_of(logs)
    columns: list[tuple[str | None, list[str], Any]]
    if axes is not None:
        fig, given = _axes_list(axes, joints, (0, 0))
        columns = [(None, list(logs), given)]
    else:
        if by_experiment:
            panels: list[tuple[str, list[str]]] = [(name, [name]) for name in logs]
            width = 3.4 * len(panels) + 3.2
        else:
            panels = _group_panels(logs, results)
            width = 4.2 * len(panels) + 3.4
        size = (width, _row_height(joints) * joints + 0.9)
        fig, flat = _new_figure(joints, len(panels), size=size, sharex=True)
        columns = [(head, names, flat[c :: len(panels)]) for c, (head, names) in enumerate(panels)]
    for head, names, col in columns:
        alone = by_experiment and head is not None  # one experiment per column
        for j, a in enumerate(col):
            drawn = [n for n in names if j < logs[n][1].theta.shape[1]]
            extra = ""
            for name in drawn:
                k, log = logs[name]
                style = _plain(styles[name])
                if alone:  # solid lines read best, and the title names the experiment
                    style = {**style, "linestyle": "-"}
                    extra = ylabel_extra(name, j) if ylabel_extra is not None else ""
                ended = draw(a, j, name, log, _label(name, k, logs, results), style)
                outcome = _outcome(results[name], k, log)
                if outcome is not None:
                    if not by_experiment:  # the legend says how the trial ended
                        line = a.get_lines()[-1]
                        line.set_label(f"{line.get_label()} — {outcome}")
                    _mark_end(a, log, ended)
            if not drawn:
                _no_joint(a, j)
            elif guide is not None:
                guide(a, j, logs[drawn[0]][1])
            if log_scale:
                a.set_yscale("log", nonpositive="mask")
            a.set_ylabel(f"joint {j + 1}{extra}\n{ylabel}")
            a.grid(True, alpha=0.4)
        col[-1].set_xlabel("t [s]")
        if alone:
            assert head is not None
            k, log = logs[head]
            extra_title = title_extra(head) if title_extra is not None else ""
            lines = [_label(head, k, logs, results), extra_title, _outcome(results[head], k, log)]
            col[0].set_title("\n".join(t for t in lines if t), fontsize="medium")
        elif head is not None:
            col[0].set_title(head)
    if axes is None:
        _outside_legend(fig, [a for _, _, col in columns for a in col])
    elif any(a.get_legend_handles_labels()[0] for a in columns[0][2]):
        columns[0][2][0].legend(fontsize="small", loc="best")
    fig.suptitle(f"{title}, {_trial_title(logs)}")
    return fig


def joint_time(results: ResultsLike, trial: int, axes: Any = None) -> Any:
    """Desired and actual link angles θ_j(t) of ``trial`` (rad), one row per joint on a
    shared time axis: on the ``axes`` given (one per joint), every experiment; on a new
    figure, a column per group of experiments ([`groups()`][cram.plot.groups]). The
    joint-space counterpart of Fig. 9."""
    results = as_study(results)
    logs = _trial_logs(results, trial)

    def draw(a: Any, j: int, name: str, log: TrialLog, label: str, style: Any) -> np.ndarray:
        a.plot(log.t, log.theta[:, j], label=f"{label}, actual", **style)
        return log.theta[:, j]

    def desired(a: Any, j: int, log: TrialLog) -> None:
        a.plot(log.t, log.theta_d[:, j], zorder=5, **_DESIRED)

    title = "Joint angles, desired and actual"
    return _joint_rows(results, logs, axes, draw, title, "θ [rad]", guide=desired)


def joint_errors(results: ResultsLike, trial: int, axes: Any = None) -> Any:
    """Joint angle errors θ_j − θ_d,j of ``trial`` (mrad) against time, one row per joint
    on a shared time axis: on the ``axes`` given (one per joint), every experiment; on a new
    figure, a column per group of experiments ([`groups()`][cram.plot.groups]), each panel
    on its own scale. The joint-space counterpart of Fig. 10."""
    results = as_study(results)
    logs = _trial_logs(results, trial)

    def draw(a: Any, j: int, name: str, log: TrialLog, label: str, style: Any) -> np.ndarray:
        error = (log.theta[:, j] - log.theta_d[:, j]) * 1e3
        a.plot(log.t, error, label=label, **style)
        return error

    def zero(a: Any, j: int, log: TrialLog) -> None:
        a.axhline(0.0, color="black", linewidth=0.6)

    return _joint_rows(results, logs, axes, draw, "Joint angle errors", "θ − θ$_d$ [mrad]", guide=zero)


def joint_torques(results: ResultsLike, trial: int, axes: Any = None) -> Any:
    """Motor torque u_j(t) of ``trial`` (N·m), one row per joint on a shared time axis, with
    the actuator's torque limit ±u_max,j as red dashed lines where the config sets one (and
    the commanded torque, thin, where the limit cut it). On a new figure a column per
    experiment, each on its own scale; on the ``axes`` given (one per joint), every experiment
    overlaid."""
    results = as_study(results)
    logs = _trial_logs(results, trial)
    limits = {name: torque_limits(results[name], log.torque.shape[1]) for name, (_, log) in logs.items()}

    def draw(a: Any, j: int, name: str, log: TrialLog, label: str, style: Any) -> np.ndarray:
        command = log.arrays.get("torque_command")
        if command is not None and command.shape == log.torque.shape:
            cut = np.abs(command[:, j] - log.torque[:, j]) > 0
            if cut.any():
                a.plot(
                    log.t,
                    command[:, j],
                    color=style["color"],
                    alpha=0.4,
                    linewidth=0.6,
                    label="commanded (before the limit)",
                )
        a.plot(log.t, log.torque[:, j], label=label, **{**style, "linewidth": 1.0})
        limit = limits[name]
        if limit is not None and np.isfinite(limit[j]):
            for sign in (1.0, -1.0):
                a.axhline(sign * limit[j], **_LIMIT, label="torque limit ±u$_{max}$" if sign > 0 else None)
        return log.torque[:, j]

    def uniform(name: str) -> float | None:
        """The limit of every joint, when they share one."""
        limit = limits[name]
        return float(limit[0]) if limit is not None and np.all(limit == limit[0]) else None

    def joint_limit(name: str, j: int) -> str:
        limit = limits[name]
        if limit is None or uniform(name) is not None or not np.isfinite(limit[j]):
            return ""
        return f": ±{limit[j]:.3g} N·m"

    def column_limit(name: str) -> str:
        limit = uniform(name)
        return f"torque limit ±{limit:.3g} N·m" if limit is not None and np.isfinite(limit) else ""

    return _joint_rows(
        results,
        logs,
        axes,
        draw,
        "Motor torques",
        "u [N·m]",
        by_experiment=True,
        ylabel_extra=joint_limit,
        title_extra=column_limit,
    )


def torque_increments(results: ResultsLike, trial: int, axes: Any = None) -> Any:
    """The torque increment |u_j(k) − u_j(k−1)| of every control period of ``trial`` (N·m, a
    log scale: chatter shows as a band high above the smooth parts), one row per joint on a
    shared time axis; a column per experiment on a new figure, every experiment overlaid on
    the ``axes`` given (one per joint). A period whose increment is exactly 0 (a torque held
    at its limit) is left out of the log scale."""
    results = as_study(results)
    logs = _trial_logs(results, trial)

    def draw(a: Any, j: int, name: str, log: TrialLog, label: str, style: Any) -> np.ndarray:
        step = np.abs(np.diff(log.torque[:, j]))
        a.plot(log.t[1:], step, label=label, **{**style, "linewidth": 0.8})
        return step

    title = "Torque increment per control period"
    return _joint_rows(results, logs, axes, draw, title, "|Δu| [N·m]", by_experiment=True, log_scale=True)
