"""The library's errors: one root, each kind also a subclass of the matching built-in."""

from __future__ import annotations

__all__ = [
    "ClusterError",
    "DivergenceError",
    "IncompleteModel",
    "InvalidArgument",
    "InvalidGain",
    "InvalidReference",
    "InvalidScenario",
    "InvalidState",
    "InvalidURDF",
    "MissingDependency",
    "RobotNotFound",
    "ScaraPinError",
    "UnknownFrame",
    "UnknownJoint",
]


class ScaraPinError(Exception):
    """Root of every error raised by scara_pin."""


class InvalidArgument(ScaraPinError, ValueError):
    """A value passed to the library has the wrong shape, sign or is not finite."""


class InvalidState(InvalidArgument):
    """A joint state (q, v) or torque has the wrong size or is not finite."""


class InvalidGain(InvalidArgument):
    """A controller gain has the wrong length, sign or is not finite."""


class InvalidReference(InvalidArgument):
    """A reference trajectory asks for a goal or limit that is not allowed."""


class InvalidScenario(InvalidArgument):
    """A scenario file is malformed or inconsistent with the robot."""


class InvalidURDF(ScaraPinError, ValueError):
    """A URDF file is malformed or describes no usable robot."""


class IncompleteModel(ScaraPinError, ValueError):
    """A robot model lacks data (inertials, limits) a simulation needs."""


class RobotNotFound(ScaraPinError, LookupError):
    """A robot name is not known and is not a path to an existing file."""


class UnknownJoint(ScaraPinError, LookupError):
    """A joint name does not exist in the robot model."""


class UnknownFrame(ScaraPinError, LookupError):
    """A frame name does not exist in the robot model."""


class DivergenceError(ScaraPinError, RuntimeError):
    """A simulation left the physically meaningful region (non-finite or far past a limit)."""


class MissingDependency(ScaraPinError, ImportError):
    """An optional dependency is not installed; the message gives the pip line."""


class ClusterError(ScaraPinError, ConnectionError):
    """A study's cluster cannot be reached, or lost what the study needs (its workers, its scheduler)."""


class InvalidLog(InvalidArgument):
    """A recorded move is too short, truncated, not finite or not uniformly sampled."""


class NotIdentifiable(ScaraPinError, ValueError):
    """A log does not excite some parameters enough to estimate them; the message names them."""


class InvalidModelFile(ScaraPinError, ValueError):
    """A model file does not parse, is for another arm, or holds non-physical values."""
