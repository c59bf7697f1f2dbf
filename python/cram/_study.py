"""A study: results by experiment name, as the figures and tables take them."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Union

from .results import Results

#: One [`Results`][cram.Results], or a mapping of experiment name to results (in display order).
ResultsLike = Union[Results, Mapping[str, Results]]


def as_study(results: ResultsLike) -> dict[str, Results]:
    """``results`` as a ``dict`` of name → [`Results`][cram.Results] (one result is keyed by its
    own name); TypeError naming the entry that is not a ``Results``.

    Examples:
        >>> from cram.results import Results
        >>> r = Results.from_history("E", {}, [])
        >>> list(as_study(r)), list(as_study({"a": r, "b": r}))
        (['E'], ['a', 'b'])
        >>> as_study({"a": 1})
        Traceback (most recent call last):
        TypeError: results['a'] is a int, expected cram.Results
    """
    if isinstance(results, Results):
        return {results.name: results}
    if isinstance(results, Mapping):
        out = dict(results)
        for name, r in out.items():
            if not isinstance(r, Results):
                raise TypeError(f"results[{name!r}] is a {type(r).__name__}, expected cram.Results")
        return out
    raise TypeError(f"`results` must be a cram.Results or a dict of them, got {type(results).__name__}")


def joint_count(r: Results) -> int | None:
    """The number of joints of an experiment: its kept logs' width, else its config's
    (``arm.stiffness`` or ``arm.lengths``, one per joint); None when neither says."""
    for log in r.logs.values():
        return int(log.theta.shape[1])
    arm = r.config.get("arm") if isinstance(r.config, Mapping) else None
    if isinstance(arm, Mapping):
        for key in ("stiffness", "lengths"):
            value = arm.get(key)
            if isinstance(value, (list, tuple)) and value:
                return len(value)
    return None


def trajectory_kind(r: Results) -> str | None:
    """The ``trajectory.kind`` of an experiment's config (``"catching"``,
    ``"point_to_point"``, …), None when the config does not say."""
    trajectory = r.config.get("trajectory") if isinstance(r.config, Mapping) else None
    kind = trajectory.get("kind") if isinstance(trajectory, Mapping) else None
    return str(kind) if kind is not None else None


def is_task_space(results: ResultsLike) -> bool:
    """Whether the paper's task-space figures (Figs. 7–10: the two-link arm in the plane and
    its tip in time) describe ``results``: every experiment runs the catching task, or does not
    say which task it runs and has two joints. Otherwise (a joint-space task, or an arm of
    other than two joints) [`cram.plot.save_all()`][cram.plot.save_all] draws the joint-space
    figures and the summary table leads with the RMS joint error."""
    study = as_study(results)
    for r in study.values():
        kind = trajectory_kind(r)
        joints = joint_count(r)
        if kind is not None and kind != "catching":
            return False
        if joints is not None and joints != 2:
            return False
    return True
