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
