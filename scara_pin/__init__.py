"""scara_pin: model-based sliding-mode control of robot arms on Pinocchio.

Implements, reproduces and generalises Mendes, Kraus and de Pieri (2002), "Variable
Structure Position Control of an Industrial Robotic Manipulator".
"""

from .catalog import CATALOG, known_robot_names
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
from .robot import JointKind, ModelProblem, Requirement, Robot, load_robot

__version__ = "0.1.0"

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
