"""Robot models from URDF files: :class:`UrdfArm` (an elastic-joint arm of 1 to 7 joints) and
the path of a model shipped by ``example-robot-data`` (the ``robots`` extra).

>>> from cram.robots import UrdfArm, example_robot
>>> arm = UrdfArm.from_urdf(example_robot("panda"), stiffness=1e4, motor_inertia=0.5)
>>> arm.joints, arm.links
(7, ('panda_link0', 'panda_hand'))
"""

from __future__ import annotations

import sys
from pathlib import Path

from ._cram import UrdfArm

__all__ = ["EXAMPLE_ROBOTS", "UrdfArm", "example_robot"]

#: URDF files of ``example-robot-data`` by short name, relative to its ``robots`` folder.
EXAMPLE_ROBOTS = {
    "ur5": "ur_description/urdf/ur5_robot.urdf",
    "panda": "panda_description/urdf/panda.urdf",
}


def _robots_dir() -> Path:
    """The ``robots`` folder of an installed ``example-robot-data``."""
    for entry in sys.path:
        candidate = Path(entry) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(
        "example-robot-data is not installed; install the robots extra (pip install 'cram-control[robots]')"
    )


def example_robot(name: str) -> Path:
    """The URDF file of ``example-robot-data``'s model ``name`` (a key of
    :data:`EXAMPLE_ROBOTS`, or a path relative to its ``robots`` folder)."""
    path = _robots_dir() / EXAMPLE_ROBOTS.get(name, name)
    if not path.is_file():
        raise FileNotFoundError(f"no model {name!r} in example-robot-data ({path})")
    return path
