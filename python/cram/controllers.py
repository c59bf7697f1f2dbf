"""Controllers as plain configuration: the neuroadaptive schemes A–E (presets of independent
modifications), the rigid-robot controller of Section 2 and the baselines.

A controller object is only its ``[controller]`` config section; the native controller is
built inside a :class:`cram.Learner`, so a config file reproduces it exactly.
"""

from __future__ import annotations

from typing import Any

from . import _cram
from ._config import merge

SCHEMES = ("A", "B", "C", "D", "E")


class Controller:
    """A controller config section; ``name`` labels it in plots and tables."""

    arm_kind = "elastic"

    def __init__(self, config: dict[str, Any], name: str):
        self.config = config
        self.name = name

    def with_overrides(self, **overrides: Any) -> Controller:
        """A copy with some fields replaced (nested dicts merge)."""
        return type(self)(merge(self.config, overrides), self.name)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r}, kind={self.config.get('kind')!r})"


def _preset_controller(preset: str) -> dict[str, Any]:
    return _cram.default_config(preset)["controller"]


class ElasticController(Controller):
    """Neuroadaptive backstepping (85)–(88) for the elastic-joint arm."""

    @classmethod
    def paper(cls, scheme: str = "E", **overrides: Any) -> ElasticController:
        """Scheme ``A`` … ``E`` of Table II with the paper's gains; keyword arguments override
        fields (``beta=0.5``, ``modifications={"robust_term": False}``,
        ``networks=[{...}, {...}, {...}]``)."""
        label = scheme.strip().upper()
        if label not in SCHEMES:
            raise ValueError(f"`scheme` must be one of A, B, C, D, E, got {scheme!r}")
        base = _preset_controller(label)
        return cls(merge(base, overrides), label)


class ModelBased(Controller):
    """Model-based backstepping with the true functions (63)–(65): the tracking a perfect
    network would give."""

    def __init__(self, config: dict[str, Any] | None = None, name: str = "model-based", **overrides: Any):
        super().__init__(merge(config or _preset_controller("model_based"), overrides), name)


class MotorPD(Controller):
    """PD on the motor angles: the industrial baseline."""

    def __init__(self, config: dict[str, Any] | None = None, name: str = "PD", **overrides: Any):
        super().__init__(merge(config or _preset_controller("pd"), overrides), name)


class RigidController(Controller):
    """Neuroadaptive control of the rigid arm (Section 2) with its variants as options:
    ``robust={"kind": "saturation", "d_max": 1.0}``, ``dead_band=0.5``, ``online_learning=False``…"""

    arm_kind = "rigid"

    def __init__(self, config: dict[str, Any] | None = None, name: str = "rigid", **overrides: Any):
        super().__init__(merge(config or _preset_controller("rigid"), overrides), name)


class JointPD(Controller):
    """PD on the joint angles of the rigid arm."""

    arm_kind = "rigid"

    def __init__(self, config: dict[str, Any] | None = None, name: str = "rigid PD", **overrides: Any):
        super().__init__(merge(config or _preset_controller("rigid_pd"), overrides), name)


__all__ = [
    "Controller",
    "ElasticController",
    "ModelBased",
    "MotorPD",
    "RigidController",
    "JointPD",
    "SCHEMES",
]
