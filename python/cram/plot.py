"""Plots of learning trials: the paper's Figs. 6–10, torques and weight norms.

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

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ._render import render
from ._study import ResultsLike, as_study
from .controllers import SCHEMES
from .experiment import PAPER_SCHEMES
from .results import UNITS, Results, TrialLog

BASELINE_KINDS = ("model_based", "motor_pd", "joint_pd")
"""Controller kinds drawn as baselines (dashed, grey)."""
_BASELINE_NAMES = ("model-based", "model_based", "pd", "rigid pd", "rigid_pd")

# tab10: the paper's schemes take the first five in order; other learners the rest.
_COLOURS = (
    "#1f77b4",
    "#ff7f0e",
    "#2ca02c",
    "#d62728",
    "#9467bd",
    "#17becf",
    "#e377c2",
    "#8c564b",
    "#bcbd22",
)
_MARKERS = ("o", "s", "^", "v", "D", "*", "P", "X", "h")
_BASELINE_STYLES = (("#555555", "--"), ("#999999", "-."), ("#333333", ":"), ("#777777", (0, (5, 1, 1, 1))))
_DESIRED = {"color": "black", "linestyle": ":", "linewidth": 1.3, "label": "desired"}
_DIVERGED_COLOUR = "#d62728"
NOT_THE_PAPERS = "ours, not the paper's"
"""The legend suffix of a scheme that is not one of the paper's."""

_DISPLAY = {"m": (1e3, "mm"), "m/s": (1e3, "mm/s")}
"""Scale and unit shown for each base unit."""


# -- styles and groups -----------------------------------------------------------------------
def _scheme(name: str, r: Results) -> str | None:
    """The scheme label of a neuroadaptive experiment named by it (``"E"``), else None."""
    label = name.strip().upper()
    return label if label in SCHEMES and not _is_baseline(name, r) else None


def _is_baseline(name: str, r: Results) -> bool:
    controller = r.config.get("controller") if isinstance(r.config, Mapping) else None
    kind = controller.get("kind") if isinstance(controller, Mapping) else None
    if kind is not None:
        return kind in BASELINE_KINDS
    return name.strip().lower() in _BASELINE_NAMES


def _is_ours(name: str, r: Results) -> bool:
    label = _scheme(name, r)
    return label is not None and label not in PAPER_SCHEMES


def _display(name: str, r: Results) -> str:
    """The legend name: a scheme that is not the paper's says so."""
    return f"{name} ({NOT_THE_PAPERS})" if _is_ours(name, r) else name


def _styles(results: dict[str, Results]) -> dict[str, dict[str, Any]]:
    """Line style of each experiment (see the module's docstring)."""
    styles: dict[str, dict[str, Any]] = {}
    order = {s: i for i, s in enumerate([*PAPER_SCHEMES, *(s for s in SCHEMES if s not in PAPER_SCHEMES)])}
    others = iter(_COLOURS[len(order) :] + _COLOURS[: len(order)])
    baselines = 0
    for name, r in results.items():
        label = _scheme(name, r)
        if _is_baseline(name, r):
            colour, dash = _BASELINE_STYLES[baselines % len(_BASELINE_STYLES)]
            baselines += 1
            styles[name] = {"color": colour, "linestyle": dash, "linewidth": 1.4}
        elif label is not None:
            i = order[label]
            ours = label not in PAPER_SCHEMES
            styles[name] = {
                "color": _COLOURS[i % len(_COLOURS)],
                "linestyle": "-." if ours else "-",
                "linewidth": 2.2 if ours else 1.4,
                "marker": _MARKERS[i % len(_MARKERS)],
            }
        else:
            styles[name] = {"color": next(others, "#1f77b4"), "linestyle": "-", "linewidth": 1.4}
    return styles


def _with_markers(style: dict[str, Any], n: int) -> dict[str, Any]:
    """``style`` for a line of ``n`` points: its marker on about ten of them."""
    if "marker" not in style:
        return style
    step = max(1, n // 10)
    # Each scheme's markers start at another point, so lines on one another stay apart.
    i = _MARKERS.index(style["marker"]) if style["marker"] in _MARKERS else 0
    start = (i * step // 5) % step
    return {**style, "markevery": (start, step), "markersize": 4 if n > 30 else 3}


def _plain(style: dict[str, Any]) -> dict[str, Any]:
    """``style`` without its marker (for dense time series)."""
    return {k: v for k, v in style.items() if k != "marker"}


def _robust_term(r: Results) -> bool | None:
    controller = r.config.get("controller") if isinstance(r.config, Mapping) else None
    mods = controller.get("modifications") if isinstance(controller, Mapping) else None
    value = mods.get("robust_term") if isinstance(mods, Mapping) else None
    return bool(value) if value is not None else None


def groups(results: ResultsLike, baselines: bool = True) -> list[tuple[str, list[str]]]:
    """The experiments in groups that share a scale: the learning controllers without the
    robust term, those with it, and the baselines (if ``baselines``); empty groups left out.
    Learners whose config does not say whether the robust term is on form one group."""
    results = as_study(results)
    without: list[str] = []
    with_: list[str] = []
    unknown: list[str] = []
    base: list[str] = []
    for name, r in results.items():
        if _is_baseline(name, r):
            base.append(name)
            continue
        robust = _robust_term(r)
        (unknown if robust is None else with_ if robust else without).append(name)
    out = [
        ("without the robust term", without),
        ("with the robust term", with_),
        ("learning controllers", unknown),
    ]
    if baselines:
        out.append(("baselines", base))
    return [(title, names) for title, names in out if names]


def _new_figure(rows: int = 1, cols: int = 1, size: tuple[float, float] = (7.0, 4.5), **kw: Any) -> Any:
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False, **kw)
    return fig, [a for row in axes for a in row]


def _root_figure(ax: Any) -> Any:
    fig = ax.figure
    while getattr(fig, "figure", fig) is not fig:  # a SubFigure's .figure is its parent
        fig = fig.figure
    return fig


def _axes_list(axes: Any, n: int, size: tuple[float, float], sharex: bool = True) -> tuple[Any, list[Any]]:
    """``n`` stacked axes: the ones given (a sequence of n), or a new figure's."""
    if axes is None:
        return _new_figure(n, 1, size, sharex=sharex)
    axes = list(np.ravel(np.asarray(axes, dtype=object)))
    if len(axes) != n:
        raise ValueError(f"expected {n} axes, got {len(axes)}")
    return _root_figure(axes[0]), axes


class MissingLogError(KeyError):
    """No experiment kept the log of the trial asked for."""


def _trial_logs(results: dict[str, Results], trial: int) -> dict[str, tuple[int, TrialLog]]:
    """The log of ``trial`` of every experiment that kept it (name → (trial number, log));
    KeyError if none did."""
    out: dict[str, tuple[int, TrialLog]] = {}
    for name, r in results.items():
        try:
            log = r.trial(trial)
        except KeyError:
            continue
        out[name] = (log.trial, log)
    if not out:
        kept = {name: sorted(r.logs) for name, r in results.items()}
        raise MissingLogError(f"no experiment kept a log of trial {trial} (kept: {kept})")
    return out


def _trial_title(logs: dict[str, tuple[int, TrialLog]]) -> str:
    numbers = sorted({k for k, _ in logs.values()})
    if len(numbers) == 1:
        return f"trial {numbers[0]}"
    return "trials " + ", ".join(str(k) for k in numbers)


def _label(name: str, k: int, logs: dict[str, tuple[int, TrialLog]], results: dict[str, Results]) -> str:
    shown = _display(name, results[name])
    if len({n for n, _ in logs.values()}) > 1:
        return f"{shown} (trial {k})"
    return shown


def _metric_scale(metric: str) -> tuple[float, str]:
    unit = UNITS.get(metric, "")
    return _DISPLAY.get(unit, (1.0, unit))


_METRIC_NAMES = {
    "rms_tip_error": "RMS tip error",
    "peak_tip_error": "peak tip error",
    "rms_tip_velocity_error": "RMS tip velocity error",
    "residual_vibration": "residual vibration",
    "hold_rms_tip_error": "RMS tip error while holding",
    "rms_torque": "RMS torque",
    "rms_torque_increment": "RMS torque increment",
    "peak_torque": "peak torque",
    "saturated_fraction": "fraction of periods at a torque limit",
    "stored_cells": "stored cells",
    "weight_norm": "weight norm",
    "steps": "control periods",
}


def _metric_label(metric: str) -> str:
    scale, unit = _metric_scale(metric)
    text = _METRIC_NAMES.get(metric, metric.replace("_", " "))
    return f"{text} [{unit}]" if unit else text


def _group_panels(
    logs: dict[str, tuple[int, TrialLog]], results: dict[str, Results]
) -> list[tuple[str, list[str]]]:
    """[`groups()`][cram.plot.groups] of the experiments that kept the log."""
    kept = {n: results[n] for n in logs}
    return [(title, [n for n in names if n in logs]) for title, names in groups(kept)]


# -- axes ------------------------------------------------------------------------------------
def _integer_ticks(axis: Any) -> None:
    """Ticks at whole numbers only (trial numbers), at steps of 1, 2 or 5 times a power of ten."""
    from matplotlib.ticker import MaxNLocator

    axis.set_major_locator(MaxNLocator(integer=True, steps=[1, 2, 5, 10], min_n_ticks=2))


def _plain_log_labels(axis: Any) -> None:
    """Label a log axis with plain numbers (``0.01``, ``3``, ``2000``, not ``1e-02`` or
    ``3×10⁰``). When the axis spans less than a couple of decades the minor ticks (2, 3, …
    times a power of ten) are labelled too, so that a narrow axis is not left bare; matplotlib
    decides that at drawing time, from the final limits."""
    from matplotlib.ticker import LogFormatter

    class Plain(LogFormatter):
        def _num_to_string(self, x: float, vmin: float, vmax: float) -> str:
            return f"{x:.6g}" if 1e-4 <= abs(x) < 1e6 else f"{x:.0e}"

    axis.set_major_formatter(Plain(labelOnlyBase=False))
    axis.set_minor_formatter(Plain(labelOnlyBase=False, minor_thresholds=(2, 0.5)))


# -- Fig. 6 -----------------------------------------------------------------------------------
def _draw_curves(ax: Any, results: dict[str, Results], names: Sequence[str], metric: str, log: bool) -> None:
    """One line per experiment of ``names``; the legend gives each one's last value."""
    scale, unit = _metric_scale(metric)
    styles = _styles(results)
    finite_max = 0.0
    bad_points: list[tuple[np.ndarray, np.ndarray]] = []
    for name in names:
        r = results[name]
        if metric not in r.metrics:
            raise KeyError(f"unknown metric {metric!r}; expected one of {sorted(r.metrics)}")
        multi = bool(r.realizations)
        if multi:
            # The median over the realizations, and their 10-90 % band around it.
            y = r.median(metric) * scale
            low, high = (b * scale for b in r.band(metric))
        else:
            y = np.asarray(r.metrics[metric], dtype=float) * scale
        x = np.arange(1, len(y) + 1)
        shown = np.where(np.isfinite(y) & ((y > 0) if log else True), y, np.nan)
        label = _display(name, r)
        if multi:
            label += f" (median, 10–90 % band of {len(r.realizations)})"
        if len(y) and np.isfinite(y[-1]):
            label += f" — {y[-1]:.4g} {unit} at trial {len(y)}".rstrip()
        style = _with_markers(styles[name], len(y))
        (line,) = ax.plot(x, shown, label=label, **style)
        if multi:
            ok = np.isfinite(low) & np.isfinite(high) & ((low > 0) if log else True)
            ax.fill_between(
                x,
                np.where(ok, low, np.nan),
                np.where(ok, high, np.nan),
                color=line.get_color(),
                alpha=0.2,
                linewidth=0,
            )
            finite_max = max(finite_max, float(np.nanmax(np.where(ok, high, np.nan))) if ok.any() else 0.0)
        if np.any(np.isfinite(shown)):
            finite_max = max(finite_max, float(np.nanmax(shown)))
        if multi:
            first_bad = [t for t in r.divergence_trials() if t is not None and t <= len(y)]
            if first_bad:
                xb = np.array(first_bad)
                bad_points.append((xb, np.full(len(xb), np.nan)))
        else:
            bad = np.array([s != "completed" for s in r.status[: len(y)]], dtype=bool)
            if bad.any():
                bad_points.append((x[bad], shown[bad]))
    if bad_points:
        top = finite_max * (2.0 if log else 1.1) if finite_max > 0 else 1.0
        xs = np.concatenate([p[0] for p in bad_points])
        ys = np.concatenate([np.where(np.isfinite(p[1]), p[1], top) for p in bad_points])
        ax.plot(xs, ys, linestyle="none", marker="x", markersize=8, color=_DIVERGED_COLOUR, label="diverged")
    if log:
        ax.set_yscale("log", nonpositive="mask")
        ax.grid(True, which="minor", alpha=0.15)
        _plain_log_labels(ax.yaxis)
    _integer_ticks(ax.xaxis)
    ax.set_xlabel("trial")
    ax.set_ylabel(_metric_label(metric))
    ax.grid(True, which="major", alpha=0.5)
    if log and len(names) > 4:  # a long legend goes below the axes, off the lines
        ax.legend(fontsize="small", ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.14))
    else:
        ax.legend(fontsize="small")


def learning_curve(results: ResultsLike, ax: Any = None, metric: str = "rms_tip_error") -> Any:
    """Fig. 6: ``metric`` (default the RMS tip error, in mm) of every trial, one line per
    experiment. Trials that diverged or failed are marked with a red cross (at the top of the
    axis when their value is not finite).

    On a new figure (``ax=None``): an overview of every experiment on a log scale, then one
    linear panel per group of learning controllers ([`groups()`][cram.plot.groups]: without and with the
    robust term), whose legends give each one's value at its last trial, so the ordering
    A > B > C > D > E can be read at a glance. On one ``Axes`` given: the overview alone."""
    results = as_study(results)
    title = "Learning curve" if metric == "rms_tip_error" else _METRIC_NAMES.get(metric, metric)
    if ax is not None:
        fig = _root_figure(ax)
        _draw_curves(ax, results, list(results), metric, log=True)
        ax.set_title(title)
        return fig
    panels = groups(results, baselines=False)
    fig, axes = _new_figure(1, 1 + len(panels), size=(5.2 * (1 + len(panels)), 4.6))
    _draw_curves(axes[0], results, list(results), metric, log=True)
    axes[0].set_title("all experiments (log scale)")
    for a, (group, names) in zip(axes[1:], panels):
        _draw_curves(a, results, names, metric, log=False)
        a.set_title(f"{group} (linear scale)")
    fig.suptitle(title)
    return fig


# -- Figs. 7 and 8 ---------------------------------------------------------------------------
def _arm_lengths(r: Results, given: Sequence[float] | None) -> tuple[float, float]:
    if given is not None:
        l1, l2 = (float(v) for v in given)
        return l1, l2
    arm = r.config.get("arm") if isinstance(r.config, Mapping) else None
    lengths = arm.get("lengths") if isinstance(arm, Mapping) else None
    if lengths is not None and len(lengths) == 2:
        return float(lengths[0]), float(lengths[1])
    return 1.0, 1.0


def arm_points(theta: np.ndarray, lengths: Sequence[float] = (1.0, 1.0)) -> np.ndarray:
    """Base, elbow and tip of the two-link arm at joint angles ``theta`` ((2,) or (T, 2);
    θ2 relative to link 1): an array (…, 3, 2).

    Examples:
        >>> arm_points([0.0, np.pi / 2]).round(12).tolist()    # straight out, elbow bent 90°
        [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]
        >>> arm_points(np.zeros((5, 2))).shape
        (5, 3, 2)
    """
    theta = np.asarray(theta, dtype=float)
    l1, l2 = lengths
    t1 = theta[..., 0]
    t12 = theta[..., 0] + theta[..., 1]
    base = np.zeros(theta.shape[:-1] + (2,))
    elbow = np.stack([l1 * np.cos(t1), l1 * np.sin(t1)], axis=-1)
    tip = elbow + np.stack([l2 * np.cos(t12), l2 * np.sin(t12)], axis=-1)
    return np.stack([base, elbow, tip], axis=-2)


def _zoom_box(log: TrialLog) -> tuple[float, float, float, float]:
    """Bounds around the catch and stop: the last 40 % of the trial, padded."""
    n = len(log)
    start = int(0.6 * n)
    pts = np.concatenate([log.tip[start:], log.tip_d[start:]])
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts) == 0:
        pts = log.tip_d[np.all(np.isfinite(log.tip_d), axis=1)]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = np.maximum(0.1 * (hi - lo), 1e-3)
    return lo[0] - pad[0], hi[0] + pad[0], lo[1] - pad[1], hi[1] + pad[1]


def _pose_indices(log: TrialLog, instants: int) -> np.ndarray:
    n = len(log)
    return np.unique(np.linspace(0, n - 1, instants).round().astype(int))


def _label_poses(ax: Any, log: TrialLog, idx: np.ndarray, pts: np.ndarray) -> None:
    """Each pose's time beside its elbow; poses whose elbows (nearly) coincide share a label."""
    labels: list[tuple[np.ndarray, list[float]]] = []
    for k, p in zip(idx, pts):
        if not np.all(np.isfinite(p)):
            continue
        if labels and np.linalg.norm(labels[-1][0] - p[1]) < 0.05:
            labels[-1][1].append(float(log.t[k]))
        else:
            labels.append((p[1], [float(log.t[k])]))
    for elbow, times in labels:
        text = "t = " + ", ".join(f"{s:.2g}" for s in times) + " s"
        ax.annotate(
            text,
            elbow,
            xytext=(-5, 0),
            textcoords="offset points",
            ha="right",
            va="center",
            fontsize="x-small",
        )


def _draw_task_space(
    ax: Any,
    entries: list[tuple[str, int, TrialLog, dict[str, Any], tuple[float, float]]],
    instants: int,
    zoom: bool,
    adjustable: str = "datalim",
) -> None:
    desired_drawn = False
    for label, _k, log, style, lengths in entries:
        style = _plain(style)
        if not desired_drawn:
            ax.plot(log.tip_d[:, 0], log.tip_d[:, 1], zorder=3, **_DESIRED)
            desired_drawn = True
        ax.plot(log.tip[:, 0], log.tip[:, 1], label=label, zorder=4, **style)
        if instants > 0:
            idx = _pose_indices(log, instants)
            pts = arm_points(log.theta[idx], lengths)
            for j, p in enumerate(pts):
                if not np.all(np.isfinite(p)):
                    continue
                alpha = 0.25 + 0.6 * (j + 1) / len(pts)
                ax.plot(
                    p[:, 0],
                    p[:, 1],
                    color=style["color"],
                    alpha=alpha,
                    linewidth=2.5,
                    marker="o",
                    markersize=4,
                    solid_capstyle="round",
                    zorder=2,
                )
            if len(entries) == 1:
                _label_poses(ax, log, idx, pts)
    ax.plot([0.0], [0.0], marker="s", color="black", markersize=7, zorder=5)
    ax.set_aspect("equal", adjustable=adjustable)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.tick_params(labelbottom=True, labelleft=True)
    ax.grid(True, alpha=0.4)
    if zoom:
        x0, x1, y0, y1 = _zoom_box(entries[0][2])
        for _, _, log, _, _ in entries[1:]:
            a0, a1, b0, b1 = _zoom_box(log)
            x0, x1, y0, y1 = min(x0, a0), max(x1, a1), min(y0, b0), max(y1, b1)
        # The upper left of the plane is empty: the arm reaches up and to the right.
        inset = ax.inset_axes([0.3, 0.52, 0.4, 0.44])
        for _, _, log, style, _ in entries:
            inset.plot(log.tip[:, 0], log.tip[:, 1], **_plain(style))
        inset.plot(entries[0][2].tip_d[:, 0], entries[0][2].tip_d[:, 1], **{**_DESIRED, "label": None})
        inset.set_xlim(x0, x1)
        inset.set_ylim(y0, y1)
        inset.set_title("zoom: catch and stop", fontsize="x-small", pad=2)
        inset.locator_params(nbins=3)
        inset.tick_params(labelsize="xx-small")
        ax.indicate_inset_zoom(inset, edgecolor="0.4")
        inset.grid(True, alpha=0.4)


def task_space(
    results: ResultsLike,
    trial: int,
    ax: Any = None,
    arm_lengths: Sequence[float] | None = None,
    instants: int = 5,
    zoom: bool = True,
) -> Any:
    """Figs. 7 and 8: desired and actual tip paths of ``trial`` (1-based; −1 = last) in the
    plane, with the arm drawn at ``instants`` evenly spaced times (later ones darker, each
    labelled with its time in a panel of its own), equal aspect, and an inset zoomed on the
    catch and stop.

    With ``ax=None`` each experiment gets its own panel, with a legend naming the desired and
    the actual path; with one ``Axes`` every experiment is drawn on it; a sequence of axes
    gives one per experiment. ``arm_lengths`` (l1, l2) defaults to each result's
    ``config["arm"]["lengths"]``, else (1, 1) m. Experiments that did not keep a log of
    ``trial`` are left out (KeyError if none did)."""
    results = as_study(results)
    logs = _trial_logs(results, trial)
    styles = _styles(results)
    entries = [
        (_label(name, k, logs, results), k, log, styles[name], _arm_lengths(results[name], arm_lengths))
        for name, (k, log) in logs.items()
    ]
    title = f"Task space, {_trial_title(logs)}"
    if ax is None or isinstance(ax, (list, tuple, np.ndarray)):
        n = len(entries)
        if ax is None:
            cols = min(n, 4)
            rows = -(-n // cols)
            fig, axes = _new_figure(rows, cols, size=(3.8 * cols, 4.1 * rows + 0.3), sharex=True, sharey=True)
            for extra in axes[n:]:
                extra.set_visible(False)
        else:
            fig, axes = _axes_list(ax, n, (0, 0))
        for a, entry in zip(axes, entries):
            _draw_task_space(a, [entry], instants, zoom, adjustable="box" if ax is None else "datalim")
            a.set_title(entry[0])
            handles = [h for h in a.get_lines() if h.get_label() in ("desired", entry[0])]
            a.legend(handles, ["desired", "actual"], fontsize="x-small", loc="lower right")
        fig.suptitle(f"{title}: desired and actual tip paths; the arm drawn at {instants} instants")
        return fig
    fig = _root_figure(ax)
    _draw_task_space(ax, entries, instants, zoom)
    ax.set_title(title)
    ax.legend(fontsize="small", loc="lower right")
    return fig


# -- Figs. 9 and 10 --------------------------------------------------------------------------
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


def cartesian_time(results: ResultsLike, trial: int, axes: Any = None) -> Any:
    """Fig. 9: tip x(t) and y(t) of ``trial``, desired and actual, in two rows: on the two
    ``axes`` given, or on a new figure with a column per group of experiments
    ([`groups()`][cram.plot.groups]), each on its own scale."""
    results = as_study(results)
    logs = _trial_logs(results, trial)
    first = next(iter(logs.values()))[1]

    def draw(a: Any, i: int, log: TrialLog | None, label: str | None, style: Any) -> None:
        if log is None:
            a.plot(first.t, first.tip_d[:, i], zorder=5, **_DESIRED)
        else:
            a.plot(log.t, log.tip[:, i], label=f"{label}, actual", **style)

    return _time_grid(results, logs, axes, draw, "Tip position, desired and actual", ("x [m]", "y [m]"))


def cartesian_errors(results: ResultsLike, trial: int, axes: Any = None) -> Any:
    """Fig. 10: tip errors x − x_d and y − y_d (mm) of ``trial`` against time, in two rows: on
    the two ``axes`` given, or on a new figure with a column per group of experiments
    ([`groups()`][cram.plot.groups]), each on its own scale."""
    results = as_study(results)
    logs = _trial_logs(results, trial)

    def draw(a: Any, i: int, log: TrialLog | None, label: str | None, style: Any) -> None:
        if log is None:
            a.axhline(0.0, color="black", linewidth=0.6)
        else:
            a.plot(log.t, log.tip_error[:, i] * 1e3, label=label, **style)

    labels = tuple(f"{c} − {c}$_d$ [mm]" for c in "xy")
    return _time_grid(results, logs, axes, draw, "Tip error", labels)


def torques(results: ResultsLike, trial: int, axes: Any = None) -> Any:
    """Motor torque of each joint (N·m) of ``trial`` against time. On a new figure, one row
    per controller and a column per joint, each panel on its own scale; on the axes given
    (one per joint), every controller overlaid."""
    results = as_study(results)
    logs = _trial_logs(results, trial)
    styles = _styles(results)
    joints = next(iter(logs.values()))[1].torque.shape[1]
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
            a.set_ylabel(f"u$_{j + 1}$ [N·m]")
            a.grid(True, alpha=0.4)
        row[0].legend(fontsize="small", loc="upper right", ncol=2 if len(names) > 4 else 1)
    for a in rows[-1][1] if axes is None else axes[-1:]:
        a.set_xlabel("t [s]")
    fig.suptitle(f"Motor torques, {_trial_title(logs)}")
    return fig


# -- learning state --------------------------------------------------------------------------
def weight_norms(results: ResultsLike, ax: Any = None) -> Any:
    """Weight norm and stored cells after each trial, for every experiment that learns
    (those whose weights and cells stay zero, the baselines, are left out); each scheme with
    its own marker, so lines that lie on one another can be told apart.

    ``ax=None`` gives two rows (weight norm, stored cells) with a column per group of
    learning controllers ([`groups()`][cram.plot.groups]); a sequence of two axes is used as they are, all
    experiments on each; one ``Axes`` shows the weight norm on it and the stored cells
    (dashed) on a twin axis."""
    results = as_study(results)
    styles = _styles(results)
    learning = {
        n: r
        for n, r in results.items()
        if np.any(np.asarray(r.metrics["weight_norm"]) != 0)
        or np.any(np.asarray(r.metrics["stored_cells"]) != 0)
    }
    twin = ax is not None and not isinstance(ax, (list, tuple, np.ndarray))
    columns: list[tuple[str | None, list[str], Any, Any]]
    if twin:
        fig = _root_figure(ax)
        columns = [(None, list(learning), ax, ax.twinx())]
    elif ax is not None:
        fig, (norm_ax, cells_ax) = _axes_list(ax, 2, (0, 0))
        columns = [(None, list(learning), norm_ax, cells_ax)]
    else:
        panels = groups(learning, baselines=False) or [("", [])]
        fig, flat = _new_figure(2, len(panels), size=(5.2 * len(panels) + 0.6, 5.6), sharex=True)
        columns = [(g, names, flat[c], flat[len(panels) + c]) for c, (g, names) in enumerate(panels)]
    for group, names, norm_ax, cells_ax in columns:
        for name in names:
            r = learning[name]
            x = np.arange(1, r.trials + 1)
            style = _with_markers(styles[name], r.trials)
            label = _display(name, r)
            norm_ax.plot(x, np.asarray(r.metrics["weight_norm"], dtype=float), label=label, **style)
            cell_style = {**style, "linestyle": "--"} if twin else style
            cells_ax.plot(x, np.asarray(r.metrics["stored_cells"], dtype=float), label=label, **cell_style)
        norm_ax.set_ylabel("weight norm ‖ŵ‖")
        cells_ax.set_ylabel("stored cells" + (" (dashed)" if twin else ""))
        if group:
            norm_ax.set_title(group)
        for a in (norm_ax,) if twin else (norm_ax, cells_ax):
            a.grid(True, alpha=0.4)
        (cells_ax if not twin else norm_ax).set_xlabel("trial")
        if names:
            norm_ax.legend(fontsize="small", ncol=2 if len(names) > 4 else 1)
        else:
            norm_ax.text(
                0.5, 0.5, "no learning experiment", transform=norm_ax.transAxes, ha="center", va="center"
            )
    fig.suptitle("Learning state after each trial")
    return fig


# -- everything -------------------------------------------------------------------------------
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
    """Write every figure as PNG into ``out_dir`` (created if needed): fig6_learning_curve,
    fig7_task_space_first (trial ``first``), fig8_task_space_last (trial ``last``, default
    each experiment's last), fig9_cartesian_last, fig10_errors_last, torques_last and
    weights. A figure whose trial no experiment kept a log of is skipped. Returns the paths
    written, in that order.

    The figures are drawn by up to ``processes`` forked worker processes at once (default:
    the number of CPUs); with ``processes=1`` one after the other in this process. The files
    are the same either way."""
    results = as_study(results)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    last_trial = -1 if last is None else last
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


__all__ = [
    "learning_curve",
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
]
