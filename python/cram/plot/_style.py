"""What the figures share: line styles by scheme and baseline, groups of experiments that
share a scale, figure and axes helpers, trial logs and labels."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from .._cram import CONTROLLER_LABELS
from .._study import ResultsLike, as_study
from ..controllers import SCHEMES
from ..experiment import PAPER_SCHEMES
from ..results import Results, TrialLog

BASELINE_KINDS = ("model_based", "motor_pd", "joint_pd")
"""Controller kinds drawn as baselines (dashed, grey)."""


_BASELINE_NAMES = ("model-based", "model_based", "motor_pd", "joint_pd", "pd", "rigid pd", "rigid_pd")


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


def _scheme(name: str, r: Results) -> str | None:
    """The scheme of a neuroadaptive experiment: its config's ``controller.scheme`` where the
    config stores one, else the experiment's name when that is a scheme label (``"E"``)."""
    controller = r.config.get("controller") if isinstance(r.config, Mapping) else None
    stored = controller.get("scheme", "") if isinstance(controller, Mapping) else ""
    if isinstance(stored, str) and stored.strip().upper() in SCHEMES:
        return stored.strip().upper()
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


_KIND_LABELS = dict(CONTROLLER_LABELS)
"""Each controller kind's label in figures and tables, from the core ("PD", "model-based")."""


def _display(name: str, r: Results) -> str:
    """The legend name: a scheme that is not the paper's says so, and an experiment still
    named after its controller kind (a baseline preset's default name) shows the kind's label."""
    if _is_ours(name, r):
        return f"{name} ({NOT_THE_PAPERS})"
    controller = r.config.get("controller") if isinstance(r.config, Mapping) else None
    kind = controller.get("kind") if isinstance(controller, Mapping) else None
    return _KIND_LABELS.get(name, name) if name == kind else name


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


def _group_panels(
    logs: dict[str, tuple[int, TrialLog]], results: dict[str, Results]
) -> list[tuple[str, list[str]]]:
    """[`groups()`][cram.plot.groups] of the experiments that kept the log."""
    kept = {n: results[n] for n in logs}
    return [(title, [n for n in names if n in logs]) for title, names in groups(kept)]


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
