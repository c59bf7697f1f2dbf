"""Plots of a sweep: a metric against one axis (a line per value of a second axis, a band
over every other axis, e.g. seeds) and a heatmap over two axes.

Each function takes [`SweepResults`][cram.SweepResults] (or a sweep folder), draws on the
``ax`` given or on a new `matplotlib.figure.Figure` (no pyplot, so no display and no
global state), and returns the figure. Only points whose every trial completed are drawn;
diverged and failed ones are marked with a red cross. Lengths are shown in mm.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Union

import numpy as np

from ..results import METRICS, metric_name, metric_scale
from ..results import metric_label as results_metric_label
from .store import SweepResults, read_sweep, trial_label

SweepLike = Union[SweepResults, str, Path]

_BAD_COLOUR = "#d62728"


def _results(results: SweepLike) -> SweepResults:
    return results if isinstance(results, SweepResults) else read_sweep(results)


def metric_label(metric: str) -> str:
    """An axis label for ``metric``: its display name and unit (``"RMS tip error [mm]"``).

    Raises:
        KeyError: Not a metric.
    """
    _scale(metric)
    return results_metric_label(metric)


def axis_label(results: SweepLike, path: str) -> str:
    """The label of the sweep axis ``path``: the path and its unit, ``trial.period [s]``
    (the unit from the field's doc comment; none for a count or a flag)."""
    from ..config_file import field_unit
    from ..experiment import ExperimentConfig

    res = _results(results)
    try:
        config = ExperimentConfig.from_toml(res.base_toml).to_dict() if res.base_toml else {}
    except ValueError:  # an old folder's base that no longer reads: no unit, still a label
        config = {}
    unit = field_unit(config, path) if config else None
    return f"{path} [{unit}]" if unit else path


def _scale(metric: str) -> tuple[float, str]:
    if metric not in METRICS:
        raise KeyError(f"no metric {metric!r}: expected one of {', '.join(METRICS)}")
    return metric_scale(metric)


def _figure(ax: Any, size: tuple[float, float]) -> tuple[Any, Any]:
    if ax is not None:
        fig = ax.figure
        while getattr(fig, "figure", fig) is not fig:  # a SubFigure's .figure is its parent
            fig = fig.figure
        return fig, ax
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    return fig, fig.add_subplot()


def _unique(values: np.ndarray) -> list[Any]:
    """Distinct values: sorted when numeric, in order of first appearance otherwise."""
    seen: list[Any] = []
    for v in values.tolist():
        if v not in seen:
            seen.append(v)
    if values.dtype.kind in "biuf":
        seen.sort()
    return seen


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"  # as in the sweep file and the table
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _trial_text(trial: int | str) -> str:
    return "the last trial" if trial_label(trial) == "last" else f"trial {int(trial)}"


def _positive_span(values: np.ndarray) -> float:
    finite = values[np.isfinite(values) & (values > 0)]
    if finite.size < 2:
        return 1.0
    return float(finite.max() / finite.min())


def metric_vs_axis(
    results: SweepLike,
    x: str,
    metric: str = "rms_tip_error",
    *,
    lines: str | None = None,
    trial: int | str = "last",
    ax: Any = None,
    band: str = "range",
    logx: bool | None = None,
    logy: bool | None = None,
) -> Any:
    """``metric`` at ``trial`` against the axis ``x``: one line per value of the axis
    ``lines`` (if given), each the mean over the points that share its x (every other axis:
    seeds, payloads …) with a band over them — their ``"range"`` (min to max) or ``"std"``
    (± one standard deviation). Log scales are chosen when the values span 20× or more,
    unless ``logx``/``logy`` say otherwise."""
    if band not in ("range", "std"):
        raise ValueError(f"`band` must be 'range' or 'std', got {band!r}")
    res = _results(results)
    scale, _ = _scale(metric)
    xs = res.axis(x)
    ys = res.metric(metric, trial) * scale
    ok = np.array([s == "completed" for s in res.status]) & np.isfinite(ys)
    bad = np.array([s in ("diverged", "failed") for s in res.status])
    groups = _unique(res.axis(lines)) if lines is not None else [None]
    line_values = res.axis(lines) if lines is not None else None
    numeric_x = xs.dtype.kind in "iuf"
    x_levels = _unique(xs)
    position = {v: (float(v) if numeric_x else i) for i, v in enumerate(x_levels)}
    fig, ax = _figure(ax, (6.4, 4.2))
    colours = [f"C{i % 10}" for i in range(len(groups))]
    aggregated = False
    for colour, g in zip(colours, groups):
        member = np.ones(len(res), bool) if line_values is None else (line_values == g)
        px, mean, low, high = [], [], [], []
        for v in x_levels:
            sample = ys[ok & member & (xs == v)]
            if sample.size == 0:
                continue
            aggregated |= sample.size > 1
            px.append(position[v])
            mean.append(float(sample.mean()))
            if band == "range":
                low.append(float(sample.min()))
                high.append(float(sample.max()))
            else:
                sd = float(sample.std())
                low.append(mean[-1] - sd)
                high.append(mean[-1] + sd)
        label = None if g is None else _fmt(g)
        ax.plot(px, mean, marker="o", markersize=4, color=colour, label=label)
        if any(h > lo for h, lo in zip(high, low)):
            ax.fill_between(px, low, high, color=colour, alpha=0.2, linewidth=0)
        bad_x = [position[v] for v in xs[member & bad].tolist()]
        if bad_x:
            ax.plot(
                bad_x,
                [0.03] * len(bad_x),
                linestyle="none",
                marker="x",
                markersize=8,
                color=_BAD_COLOUR,
                transform=ax.get_xaxis_transform(),
            )
    if bad.any():
        ax.plot([], [], linestyle="none", marker="x", color=_BAD_COLOUR, label="diverged or failed")
    if not numeric_x:
        ax.set_xticks(range(len(x_levels)), [_fmt(v) for v in x_levels])
    elif logx if logx is not None else (_positive_span(xs.astype(float)) >= 20 and (xs > 0).all()):
        ax.set_xscale("log")
    if logy if logy is not None else _positive_span(ys[ok]) >= 20:
        ax.set_yscale("log", nonpositive="mask")
    ax.set_xlabel(axis_label(res, x))
    ax.set_ylabel(metric_label(metric))
    title = f"{metric_name(metric)} at {_trial_text(trial)}"
    if aggregated:
        over = [a for a in res.axes if a not in (x, lines)]
        shown = "min to max" if band == "range" else "± 1 s.d."
        title += f"\nmean over {', '.join(over) or 'repeats'} (band: {shown})"
    ax.set_title(title, fontsize="medium")
    ax.grid(True, alpha=0.4)
    if lines is not None or bad.any():
        ax.legend(title=lines, fontsize="small", title_fontsize="small")
    return fig


def heatmap(
    results: SweepLike,
    x: str,
    y: str,
    metric: str = "rms_tip_error",
    *,
    trial: int | str = "last",
    ax: Any = None,
    log: bool | None = None,
    annotate: bool | None = None,
) -> Any:
    """``metric`` at ``trial`` over the axes ``x`` (columns) and ``y`` (rows), each cell the
    mean over the points that share it (every other axis). A cell with no completed point is
    left blank, with a red cross if its points diverged or failed. The colour scale is
    logarithmic when the values span 20× or more, unless ``log`` says otherwise; cells show
    their values when the grid is small (``annotate``)."""
    from matplotlib.colors import LogNorm, Normalize

    if x == y:
        raise ValueError("a heatmap needs two different axes")
    res = _results(results)
    scale, _ = _scale(metric)
    xs, ys_axis = res.axis(x), res.axis(y)
    values = res.metric(metric, trial) * scale
    ok = np.array([s == "completed" for s in res.status]) & np.isfinite(values)
    bad = np.array([s in ("diverged", "failed") for s in res.status])
    cols, rows = _unique(xs), _unique(ys_axis)
    grid = np.full((len(rows), len(cols)), np.nan)
    crossed: list[tuple[int, int]] = []
    for i, rv in enumerate(rows):
        for j, cv in enumerate(cols):
            cell = (xs == cv) & (ys_axis == rv)
            sample = values[ok & cell]
            if sample.size:
                grid[i, j] = sample.mean()
            elif (bad & cell).any():
                crossed.append((i, j))
    fig, ax = _figure(ax, (6.4, 4.8))
    ax.set_facecolor("#eeeeee")  # cells without a completed point
    finite = grid[np.isfinite(grid)]
    use_log = (
        log if log is not None else (finite.size > 1 and (finite > 0).all() and _positive_span(finite) >= 20)
    )
    norm = LogNorm() if use_log else Normalize()
    image = ax.imshow(np.ma.masked_invalid(grid), origin="lower", aspect="auto", cmap="viridis", norm=norm)
    ax.set_xticks(range(len(cols)), [_fmt(v) for v in cols])
    ax.set_yticks(range(len(rows)), [_fmt(v) for v in rows])
    ax.set_xlabel(axis_label(res, x))
    ax.set_ylabel(axis_label(res, y))
    if annotate if annotate is not None else grid.size <= 64:
        lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
        for i in range(len(rows)):
            for j in range(len(cols)):
                if np.isfinite(grid[i, j]):
                    frac = norm(grid[i, j]) if hi > lo else 0.5
                    colour = "black" if float(frac) > 0.6 else "white"
                    ax.text(
                        j, i, f"{grid[i, j]:.3g}", ha="center", va="center", fontsize="small", color=colour
                    )
    for i, j in crossed:
        ax.plot(j, i, marker="x", markersize=12, color=_BAD_COLOUR, linestyle="none")
    colorbar = fig.colorbar(image, ax=ax)
    colorbar.set_label(metric_label(metric))
    over = [a for a in res.axes if a not in (x, y)]
    title = f"{metric_name(metric)} at {_trial_text(trial)}"
    if over:
        title += f"\nmean over {', '.join(over)}"
    ax.set_title(title, fontsize="medium")
    return fig


def save(fig: Any, path: str | Path, dpi: int = 120) -> Path:
    """Write a figure (PNG, SVG, PDF by suffix; ``.png`` added to a name without one) and
    return the path written."""
    from .._files import open_atomic

    path = Path(path)
    if not path.suffix:
        path = path.with_name(path.name + ".png")
    with open_atomic(path) as f:
        fig.savefig(f, dpi=dpi, format=path.suffix.lstrip("."))
    return path


def default_name(
    metric: str, x: str, *, by: str | None = None, y: str | None = None, trial: int | str = "last"
) -> str:
    """A file name for a figure: ``rms_tip_error-vs-controller-epsilon-by-….png`` or
    ``rms_tip_error-over-X-and-Y.png``."""

    def clean(text: str) -> str:
        import re

        return re.sub(r"[^A-Za-z0-9_]+", "-", text).strip("-")

    if y is not None:
        parts = [metric, "over", clean(x), "and", clean(y)]
    else:
        parts = [metric, "vs", clean(x)] + (["by", clean(by)] if by else [])
    return "-".join([*parts, f"trial-{trial_label(trial)}"]) + ".png"


__all__ = ["metric_vs_axis", "heatmap", "metric_label", "save"]
