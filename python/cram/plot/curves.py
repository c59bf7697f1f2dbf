"""Curves over trials: the learning curve (Fig. 6) and the learning state (weight norms and
stored cells)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .._study import ResultsLike, as_study
from ..results import Results, metric_label, metric_name, metric_scale
from ._style import (
    _DIVERGED_COLOUR,
    _axes_list,
    _display,
    _integer_ticks,
    _new_figure,
    _plain_log_labels,
    _root_figure,
    _styles,
    _with_markers,
    groups,
)


def _draw_curves(ax: Any, results: dict[str, Results], names: Sequence[str], metric: str, log: bool) -> None:
    """One line per experiment of ``names``; the legend gives each one's last value."""
    scale, unit = metric_scale(metric)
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
    ax.set_ylabel(metric_label(metric))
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
    title = "Learning curve" if metric == "rms_tip_error" else metric_name(metric)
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


def learning_curves(
    results: ResultsLike, metrics: Sequence[str] = ("rms_joint_error", "rms_tip_error"), axes: Any = None
) -> Any:
    """Several learning curves, one row per metric of ``metrics`` (default: the RMS joint
    error, then the RMS tip error), each row laid out as [`learning_curve()`][cram.plot.learning_curve]
    lays out one: an overview of every experiment on a log scale, then a linear panel per group of
    learning controllers. A metric no experiment has a finite value of (results read from a file
    written before it existed) is left out; ValueError if that leaves none. On the ``axes``
    given (one per metric): the overviews alone."""
    results = as_study(results)
    if isinstance(metrics, str):
        metrics = (metrics,)
    for m in metrics:
        for r in results.values():
            if m not in r.metrics:
                raise KeyError(f"unknown metric {m!r}; expected one of {sorted(r.metrics)}")
    shown = [
        m
        for m in metrics
        if any(np.any(np.isfinite(np.asarray(r.metrics[m], dtype=float))) for r in results.values())
    ]
    if not shown:
        raise ValueError(f"`metrics`: no experiment has a finite value of {', '.join(metrics)}")
    if axes is not None:
        fig, given = _axes_list(axes, len(shown), (0, 0), sharex=False)
        for a, m in zip(given, shown):
            _draw_curves(a, results, list(results), m, log=True)
            a.set_title(metric_name(m))
        return fig
    panels = groups(results, baselines=False)
    cols = 1 + len(panels)
    fig, flat = _new_figure(len(shown), cols, size=(5.2 * cols, 4.2 * len(shown) + 0.4))
    for row, m in enumerate(shown):
        line = flat[row * cols : (row + 1) * cols]
        _draw_curves(line[0], results, list(results), m, log=True)
        line[0].set_title(f"{metric_name(m)}: all experiments (log scale)")
        for a, (group, names) in zip(line[1:], panels):
            _draw_curves(a, results, names, m, log=False)
            a.ticklabel_format(axis="y", useOffset=False)  # values, not offsets from one
            a.set_title(f"{metric_name(m)}: {group} (linear scale)")
    fig.suptitle("Learning curves" if len(shown) > 1 else metric_name(shown[0]))
    return fig
