"""The arm in task space at one trial (Figs. 7 and 8): the tip path, poses, the desired path."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .._study import ResultsLike, as_study
from ..results import Results, TrialLog
from ._style import (
    _DESIRED,
    _axes_list,
    _label,
    _new_figure,
    _plain,
    _root_figure,
    _styles,
    _trial_logs,
    _trial_title,
)


def _arm_lengths(r: Results, given: Sequence[float] | None, joints: int) -> tuple[float, ...]:
    """The link lengths to draw ``r``'s arm with: ``given``, else its config's
    ``arm.lengths``, else 1 m per link; ValueError unless there is one per joint, and for an
    arm that is not a planar chain (a spatial one, from a URDF)."""
    arm = r.config.get("arm") if isinstance(r.config, Mapping) else None
    if isinstance(arm, Mapping) and arm.get("spatial"):
        raise ValueError(
            f"experiment {r.name!r}: task_space draws planar chains in their plane, and this arm is a "
            "spatial chain (joint axes in 3-D); draw it in joint space (cram.plot.joint_time)"
        )
    if given is not None:
        lengths = tuple(float(v) for v in given)
        if len(lengths) != joints:
            raise ValueError(f"`arm_lengths` has {len(lengths)} values, but {r.name!r} has {joints} joints")
        return lengths
    stored = arm.get("lengths") if isinstance(arm, Mapping) else None
    if stored is not None and len(stored) == joints:
        return tuple(float(v) for v in stored)
    return (1.0,) * joints


def arm_points(theta: np.ndarray, lengths: Sequence[float] = (1.0, 1.0)) -> np.ndarray:
    """Base, joints and tip of a planar chain of ``len(lengths)`` links at joint angles
    ``theta`` ((N,) or (T, N); each angle relative to the link before, as the arm's): an array
    (…, N + 1, 2). ValueError unless ``theta`` has one angle per link.

    Examples:
        >>> arm_points([0.0, np.pi / 2]).round(12).tolist()    # straight out, elbow bent 90°
        [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]
        >>> arm_points(np.zeros((5, 2))).shape
        (5, 3, 2)
        >>> arm_points([0.0, 0.0, np.pi / 2], (0.5, 0.4, 0.3)).round(12).tolist()
        [[0.0, 0.0], [0.5, 0.0], [0.9, 0.0], [0.9, 0.3]]
    """
    theta = np.asarray(theta, dtype=float)
    lengths = tuple(float(v) for v in lengths)
    if theta.ndim == 0 or theta.shape[-1] != len(lengths):
        raise ValueError(
            f"`theta` has {theta.shape[-1] if theta.ndim else 0} angles per pose, "
            f"`lengths` {len(lengths)} links: give one angle per link"
        )
    absolute = np.cumsum(theta, axis=-1)
    steps = np.stack([np.cos(absolute), np.sin(absolute)], axis=-1) * np.asarray(lengths)[:, None]
    base = np.zeros(theta.shape[:-1] + (1, 2))
    return np.concatenate([base, np.cumsum(steps, axis=-2)], axis=-2)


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
    entries: list[tuple[str, int, TrialLog, dict[str, Any], tuple[float, ...]]],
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
        (
            _label(name, k, logs, results),
            k,
            log,
            styles[name],
            _arm_lengths(results[name], arm_lengths, log.theta.shape[1]),
        )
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
