"""Named robots: the paper's SCARA and the arms `example-robot-data` ships.

`example-robot-data` 6 ships only data (URDF, SRDF, meshes) and no Python loader, so this module
keeps its own table of arm names and the files they live in, found through the installed
distribution's file list.
"""

from __future__ import annotations

import functools
import importlib.metadata
from pathlib import Path
from typing import NamedTuple

from .errors import MissingDependency

__all__ = ["CATALOG", "SCARA_2DOF_LOCK", "CatalogEntry", "example_robot_data_root", "known_robot_names"]

SCARA_2DOF_LOCK = {"joint3": 0.14, "joint4": 0.0}
"""Where the paper's 2-DOF case holds the quill (top of stroke [m]) and the wrist [rad]."""


class CatalogEntry(NamedTuple):
    """One named robot.

    Attributes:
        description: one line for `scara-pin robots`.
        urdf: path of the URDF inside example-robot-data's ``robots/`` folder; ``None`` for the
            SCARA, which the package generates.
        locked_joints: joints locked by default, with the value they are held at.
    """

    description: str
    urdf: str | None
    locked_joints: dict[str, float]


CATALOG: dict[str, CatalogEntry] = {
    "scara": CatalogEntry("the paper's SCARA, joints 1-2 (3 and 4 locked)", None, SCARA_2DOF_LOCK),
    "scara-4dof": CatalogEntry("the paper's SCARA, all four joints", None, {}),
    "ur3": CatalogEntry("Universal Robots UR3", "ur_description/urdf/ur3_robot.urdf", {}),
    "ur5": CatalogEntry("Universal Robots UR5", "ur_description/urdf/ur5_robot.urdf", {}),
    "ur10": CatalogEntry("Universal Robots UR10", "ur_description/urdf/ur10_robot.urdf", {}),
    "panda": CatalogEntry(
        "Franka Emika Panda (fingers locked)",
        "panda_description/urdf/panda.urdf",
        {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0},
    ),
    "kinova": CatalogEntry("Kinova Jaco 2 (three continuous joints)", "kinova_description/robots/kinova.urdf", {}),
    "z1": CatalogEntry("Unitree Z1 (gripper locked)", "z1_description/urdf/z1.urdf", {"jointGripper": 0.0}),
    "xarm7": CatalogEntry("UFactory xArm 7", "xarm_description/urdf/xarm7.urdf", {}),
    "so101": CatalogEntry("SO-101 hobby arm (gripper locked)", "so_arm_description/urdf/so101.urdf", {"gripper": 0.0}),
}


def known_robot_names() -> list[str]:
    """Names :func:`scara_pin.load_robot` accepts besides a URDF path."""
    return list(CATALOG)


@functools.cache
def example_robot_data_root() -> Path:
    """The folder holding ``example-robot-data/robots/``: the ``package://`` root.

    Raises:
        MissingDependency: the package is not installed.
    """
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        raise MissingDependency("example-robot-data is not installed; pip install example-robot-data") from None
    for file in dist.files or ():
        parts = file.parts
        if "robots" in parts and parts[parts.index("robots") - 1] == "example-robot-data":
            robots = Path(str(dist.locate_file(file))).resolve()
            while robots.name != "robots":
                robots = robots.parent
            return robots.parent.parent
    raise MissingDependency(
        "example-robot-data is installed but ships no robots/ folder; pip install --force-reinstall example-robot-data"
    )
