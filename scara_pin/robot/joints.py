"""The kinds of movable joint the library supports, and which Pinocchio joint models they are."""

from __future__ import annotations

import enum

__all__ = ["JointKind"]


class JointKind(enum.Enum):
    """The kinds of movable joint the library supports."""

    REVOLUTE = "revolute"
    CONTINUOUS = "continuous"
    PRISMATIC = "prismatic"


JOINT_KINDS = {
    "JointModelRX": JointKind.REVOLUTE,
    "JointModelRY": JointKind.REVOLUTE,
    "JointModelRZ": JointKind.REVOLUTE,
    "JointModelRevoluteUnaligned": JointKind.REVOLUTE,
    "JointModelRUBX": JointKind.CONTINUOUS,
    "JointModelRUBY": JointKind.CONTINUOUS,
    "JointModelRUBZ": JointKind.CONTINUOUS,
    "JointModelRevoluteUnboundedUnaligned": JointKind.CONTINUOUS,
    "JointModelPX": JointKind.PRISMATIC,
    "JointModelPY": JointKind.PRISMATIC,
    "JointModelPZ": JointKind.PRISMATIC,
    "JointModelPrismaticUnaligned": JointKind.PRISMATIC,
}
"""Pinocchio's joint model short name -> the kind of joint it is."""
