"""scara_pin: model-based sliding-mode control of robot arms on Pinocchio.

Implements, reproduces and generalises Mendes, Kraus and de Pieri (2002), "Variable
Structure Position Control of an Industrial Robotic Manipulator".
"""

import importlib
from typing import TYPE_CHECKING

from .errors import (
    ClusterError,
    DivergenceError,
    IncompleteModel,
    InvalidArgument,
    InvalidGain,
    InvalidLog,
    InvalidModelFile,
    InvalidReference,
    InvalidScenario,
    InvalidState,
    InvalidURDF,
    MissingDependency,
    NotIdentifiable,
    RobotNotFound,
    ScaraPinError,
    UnknownFrame,
    UnknownJoint,
)

if TYPE_CHECKING:
    from .catalog import CATALOG, known_robot_names
    from .robot import JointKind, ModelProblem, Requirement, Robot, load_robot

__version__ = "0.1.0"

_LAZY = {
    **{name: ".robot" for name in ("JointKind", "ModelProblem", "Requirement", "Robot", "load_robot")},
    **{name: ".catalog" for name in ("CATALOG", "known_robot_names")},
}
"""Names imported on first use: the robot model brings numpy and Pinocchio (0.2 s to 1 s) and the
catalog importlib.metadata, which the ``scara-pin`` command must not load before its Ctrl-C
handling is in place."""


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "CATALOG",
    "ClusterError",
    "DivergenceError",
    "IncompleteModel",
    "InvalidArgument",
    "InvalidGain",
    "InvalidLog",
    "InvalidModelFile",
    "InvalidReference",
    "InvalidScenario",
    "InvalidState",
    "InvalidURDF",
    "JointKind",
    "MissingDependency",
    "ModelProblem",
    "NotIdentifiable",
    "Requirement",
    "Robot",
    "RobotNotFound",
    "ScaraPinError",
    "UnknownFrame",
    "UnknownJoint",
    "known_robot_names",
    "load_robot",
]
