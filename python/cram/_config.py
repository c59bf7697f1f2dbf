"""Helpers for config dicts shared by the controller and experiment wrappers."""

from __future__ import annotations

import copy
from typing import Any


def merge(base: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``overrides`` applied: nested dicts merge field by field, except a dict
    carrying its own ``kind`` (a tagged section such as ``robust`` or ``controller``), which
    replaces the old one whole so no field of the previous kind is left behind."""
    out = copy.deepcopy(base)
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict) and "kind" not in value:
            out[key] = merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out
