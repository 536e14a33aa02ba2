"""What an IK solve aims at and how its error is measured: the tool target, its task rows and Jacobian.

A target names what the tool must do (:class:`ToolTarget`): its position always [m]; its
orientation fully (a rotation matrix), by its yaw alone (the angle about the world z axis, all a
SCARA's wrist can set), or not at all. The task rows are those and no others, so a 2-DOF SCARA
places x and y (its height is fixed by the locked quill: a target at another height is
unreachable) and a 4-DOF SCARA places x, y, z and yaw. Every solver in :mod:`scara_pin.ik` solves
these same rows, so they differ only in how they step, not in what they aim at.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..errors import InvalidReference
from ..robot import Robot

__all__ = [
    "IK_TOLERANCE",
    "IKSolution",
    "ToolTarget",
    "singular_direction",
    "task_error",
    "task_jacobian",
    "task_rows",
    "tool_pose",
    "tool_yaw",
]

IK_TOLERANCE = 1e-9
"""Largest residual of a solved pose: position [m] and orientation [rad]."""


class ToolTarget(NamedTuple):
    """What the tool frame must reach.

    Attributes:
        position: tool origin in the world frame [m], size 3.
        rotation: tool orientation (3 x 3 rotation matrix, world frame), or ``None``.
        yaw: the tool's angle about the world z axis [rad] (used when ``rotation`` is ``None``), or ``None``.
    """

    position: np.ndarray
    rotation: np.ndarray | None = None
    yaw: float | None = None

    @property
    def rows(self) -> int:
        """Number of task rows: 3 for position, plus 3 (rotation) or 1 (yaw)."""
        return 3 + (3 if self.rotation is not None else 1 if self.yaw is not None else 0)


class IKSolution(NamedTuple):
    """A solved pose.

    Attributes:
        coordinates: joint coordinates [rad or m], size nv.
        position_error: distance of the tool from the target [m].
        orientation_error: angle between the tool's and the target's orientation (or yaw) [rad].
        iterations: Newton iterations taken.
        converged: both errors within the tolerance.
    """

    coordinates: np.ndarray
    position_error: float
    orientation_error: float
    iterations: int
    converged: bool


def tool_pose(robot: Robot, coordinates, frame: int | None = None) -> pin.SE3:
    """Pose of ``frame`` (default: :meth:`Robot.tool_frame`) in the world at joint ``coordinates``."""
    frame = robot.tool_frame() if frame is None else frame
    data = robot.data
    pin.framesForwardKinematics(robot.model, data, robot.configuration(coordinates))
    return data.oMf[frame].copy()


def tool_yaw(rotation: np.ndarray) -> float:
    """The angle about world z of a tool orientation: the heading of its x axis in the xy plane [rad]."""
    return math.atan2(rotation[1, 0], rotation[0, 0])


def task_error(target: ToolTarget, pose: pin.SE3) -> np.ndarray:
    """``target - pose`` on the target's task rows: position [m], then rotation vector or yaw [rad].

    The rotation error is the world-frame rotation vector ``log3(R_target R^T)``: the angular
    velocity, held for one second, that turns the tool onto the target.
    """
    rows = [np.asarray(target.position) - pose.translation]
    if target.rotation is not None:
        rows.append(pin.log3(target.rotation @ pose.rotation.T))
    elif target.yaw is not None:
        rows.append(np.array([math.remainder(target.yaw - tool_yaw(pose.rotation), 2 * math.pi)]))
    return np.concatenate(rows)


def task_jacobian(robot: Robot, coordinates, target: ToolTarget, frame: int | None = None) -> np.ndarray:
    """Rows of the tool's world-aligned Jacobian the target uses, (rows x nv).

    Computed at ``coordinates`` (``framesForwardKinematics`` is run first).
    """
    frame = robot.tool_frame() if frame is None else frame
    model, data = robot.model, robot.data
    q = robot.configuration(coordinates)
    jacobian = pin.computeFrameJacobian(model, data, q, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    return task_rows(jacobian, target)


def task_rows(jacobian: np.ndarray, target: ToolTarget) -> np.ndarray:
    """The rows of a world-aligned 6 x nv frame Jacobian (linear, then angular) that ``target`` uses."""
    if target.rotation is not None:
        return jacobian
    if target.yaw is not None:
        return jacobian[[0, 1, 2, 5]]
    return jacobian[:3]


def within(error: np.ndarray, tolerance: float) -> bool:
    """Whether a :func:`task_error` is solved: position rows and orientation rows each within ``tolerance``."""
    return bool(np.linalg.norm(error[:3]) <= tolerance and (error.size == 3 or np.linalg.norm(error[3:]) <= tolerance))


def solution(coordinates: np.ndarray, error: np.ndarray, iterations: int, tolerance: float) -> IKSolution:
    """The :class:`IKSolution` at ``coordinates`` whose :func:`task_error` is ``error``."""
    position_error = float(np.linalg.norm(error[:3]))
    orientation_error = float(np.linalg.norm(error[3:])) if error.size > 3 else 0.0
    converged = position_error <= tolerance and orientation_error <= tolerance
    return IKSolution(coordinates, position_error, orientation_error, iterations, converged)


def singular_direction(jacobian: np.ndarray) -> tuple[float, np.ndarray]:
    """The smallest singular value of a task Jacobian and the joint motion it loses (unit vector)."""
    _, values, vt = np.linalg.svd(jacobian)
    count = min(jacobian.shape)
    if count == 0:
        raise InvalidReference("a task Jacobian needs at least one row and one joint")
    return float(values[count - 1]), vt[count - 1]
