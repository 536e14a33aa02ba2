"""A fixed-base arm in Pinocchio: loading, joint coordinates, limits and rigid-body dynamics.

:func:`load_robot` takes a catalog name (``"scara"``, ``"ur5"``, ``"panda"`` ...) or a URDF path,
locks any joints with :func:`pinocchio.buildReducedModel` and returns a :class:`Robot`.

The package, upstream first: ``values`` (checked numbers), ``joints`` (joint kinds), ``checks``
(what a model lacks), ``limits`` (working limits), ``locking`` (the gripper and lock rules),
``friction`` (the friction a model believes in), ``variants`` (mass scale, link scales, payload,
armature, inertials, friction), ``model`` (the
:class:`Robot`), ``loading`` (:func:`load_robot`).
"""

from .checks import ALL_REQUIREMENTS, LinkInertial, ModelProblem, Requirement
from .friction import FEEDFORWARD_VELOCITY, Friction
from .joints import JointKind
from .limits import (
    LARGE_EFFORT,
    PLAUSIBLE_ACCELERATION,
    PLAUSIBLE_VELOCITY,
    SENSIBLE_ACCELERATION,
    SENSIBLE_VELOCITY,
    WorkingLimits,
)
from .loading import load_robot
from .locking import gripper_joints
from .model import Robot
from .values import is_real_number, wrap_angle
from .variants import BodyInertial

__all__ = [
    "ALL_REQUIREMENTS",
    "FEEDFORWARD_VELOCITY",
    "LARGE_EFFORT",
    "PLAUSIBLE_ACCELERATION",
    "PLAUSIBLE_VELOCITY",
    "SENSIBLE_ACCELERATION",
    "SENSIBLE_VELOCITY",
    "BodyInertial",
    "Friction",
    "JointKind",
    "LinkInertial",
    "ModelProblem",
    "Requirement",
    "Robot",
    "WorkingLimits",
    "gripper_joints",
    "is_real_number",
    "load_robot",
    "wrap_angle",
]
