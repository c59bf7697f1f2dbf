"""Old spellings kept for one release: they work as before and warn (`DeprecationWarning`)."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any, TypeVar

T = TypeVar("T")

#: The release after which the old spellings are gone.
UNTIL = "0.2"

#: The controller classes' old names → their names (the controller kind in CamelCase).
CONTROLLER_RENAMES = {
    "ElasticController": "Neuroadaptive",
    "MotorPD": "MotorPd",
    "RigidController": "RigidNeuroadaptive",
    "JointPD": "JointPd",
}
#: The trajectory classes' old names → their names.
TRAJECTORY_RENAMES = {"Task": "Trajectory"}


def warn(old: str, new: str, stacklevel: int = 3) -> None:
    """Warn that ``old`` is deprecated in favour of ``new``."""
    warnings.warn(
        f"{old} is deprecated, use {new} (the old name goes in cram {UNTIL})",
        DeprecationWarning,
        stacklevel=stacklevel,
    )


def module_getattr(module: str, renamed: dict[str, str], namespace: dict[str, Any]) -> Callable[[str], Any]:
    """A module ``__getattr__`` that gives the renamed objects of ``namespace`` under their old
    names (``renamed``: old → new), with a warning."""

    def __getattr__(name: str) -> Any:
        new = renamed.get(name)
        if new is None:
            raise AttributeError(f"module {module!r} has no attribute {name!r}")
        warn(f"{module}.{name}", f"{module}.{new}")
        return namespace[new]

    return __getattr__


def renamed_argument(where: str, old: str, old_value: T | None, new: str, new_value: T | None) -> T | None:
    """The value of an argument renamed from ``old`` to ``new``: ``old`` still works, with a
    warning; giving both is a `TypeError`."""
    if old_value is None:
        return new_value
    if new_value is not None:
        raise TypeError(f"{where}: give `{new}` only (`{old}` is its deprecated name)")
    warn(f"{where}: the argument `{old}`", f"`{new}`", stacklevel=4)
    return old_value
