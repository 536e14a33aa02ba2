"""Inverse kinematics of the tool frame: damped least squares on the Pinocchio model.

Why our own solve and not pink: pink needs a QP solver through qpsolvers, and none is installed
with the project's dependencies; a tool path is solved once, when its trajectory is built, from a
seed a fraction of a millimetre away (the previous sample), where Newton steps on the damped
pseudo-inverse converge in two or three iterations. Joint limits are checked on the solution (and
reported by name) rather than enforced inside the solve: a path that needs a joint past its limit
is an error of the path, not something to bend silently.

A target names what the tool must do (:class:`ToolTarget`): its position always [m]; its
orientation fully (a rotation matrix), by its yaw alone (the angle about the world z axis, all a
SCARA's wrist can set), or not at all. The task rows are those and no others, so a 2-DOF SCARA
places x and y (its height is fixed by the locked quill: a target at another height is
unreachable) and a 4-DOF SCARA places x, y, z and yaw.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .errors import InvalidReference
from .robot import Robot, is_real_number

__all__ = [
    "IK_TOLERANCE",
    "IKSolution",
    "ToolTarget",
    "singular_direction",
    "solve_ik",
    "task_error",
    "task_jacobian",
    "tool_pose",
    "tool_yaw",
]

IK_TOLERANCE = 1e-9
"""Largest residual of a solved pose: position [m] and orientation [rad]."""

_DAMPING = 1e-6
"""Damping of the least-squares step (squared, [m^2]): negligible away from singularities."""

_MAX_STEP = 0.3
"""Largest joint step of one iteration [rad or m]: keeps Newton on the seed's branch."""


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
    if target.rotation is not None:
        return jacobian
    if target.yaw is not None:
        return jacobian[[0, 1, 2, 5]]
    return jacobian[:3]


def _check_target(target: ToolTarget) -> None:
    position = np.asarray(target.position, dtype=float)
    if position.shape != (3,) or not np.all(np.isfinite(position)):
        raise InvalidReference(f"a tool target's position must be 3 finite coordinates [m], got {target.position!r}")
    if target.rotation is not None:
        rotation = np.asarray(target.rotation, dtype=float)
        if rotation.shape != (3, 3) or not np.all(np.isfinite(rotation)):
            raise InvalidReference(f"a tool target's rotation must be a finite 3 x 3 matrix, got {target.rotation!r}")
    elif target.yaw is not None and not (is_real_number(target.yaw) and math.isfinite(target.yaw)):
        raise InvalidReference(f"a tool target's yaw must be a finite number [rad], got {target.yaw!r}")


def solve_ik(
    robot: Robot,
    target: ToolTarget,
    seed,
    *,
    frame: int | None = None,
    tolerance: float = IK_TOLERANCE,
    max_iterations: int = 200,
) -> IKSolution:
    """Damped least squares from ``seed`` to ``target``; the solution nearest the seed's branch.

    Each step is ``dq = J^T (J J^T + lambda^2 I)^-1 e`` on the task rows, with
    ``lambda^2 = 1e-6 + |e|^2 / 2``, clipped to :data:`_MAX_STEP` and halved until it reduces the
    error. An unreachable target ends at the nearest pose the arm reaches (not converged); the
    caller reports it.

    Raises:
        InvalidReference: a target that is not 3 finite coordinates (with a 3 x 3 rotation or a
            finite yaw), or a seed that is not one finite coordinate per joint (nothing is broadcast).
    """
    frame = robot.tool_frame() if frame is None else frame
    _check_target(target)
    coordinates = np.array(seed, dtype=float)
    if coordinates.shape != (robot.nv,) or not np.all(np.isfinite(coordinates)):
        raise InvalidReference(f"the IK seed must be {robot.nv} finite joint coordinates, got {seed!r}")
    jacobian = task_jacobian(robot, coordinates, target, frame)
    error = task_error(target, robot.data.oMf[frame])
    iterations = 0
    while iterations < max_iterations and not _within(error, tolerance):
        iterations += 1
        # Damping grows with the error (Sugihara's Levenberg-Marquardt): quick far from a target
        # the arm cannot reach, where a fixed small damping crawls along the workspace boundary.
        damping = _DAMPING + 0.5 * float(error @ error)
        step = jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + damping * np.eye(target.rows), error)
        largest = np.abs(step).max()
        if largest > _MAX_STEP:
            step *= _MAX_STEP / largest
        size = float(np.linalg.norm(error))
        for _ in range(40):  # a step that does not reduce the error is halved (near a stretched arm it overshoots)
            candidate = coordinates + step
            candidate_jacobian = task_jacobian(robot, candidate, target, frame)
            candidate_error = task_error(target, robot.data.oMf[frame])
            if float(np.linalg.norm(candidate_error)) < size:
                break
            step = 0.5 * step
        else:
            break  # no step reduces the error: the nearest the arm gets
        coordinates, jacobian, error = candidate, candidate_jacobian, candidate_error
    position_error = float(np.linalg.norm(error[:3]))
    orientation_error = float(np.linalg.norm(error[3:])) if error.size > 3 else 0.0
    return IKSolution(
        coordinates,
        position_error,
        orientation_error,
        iterations,
        position_error <= tolerance and orientation_error <= tolerance,
    )


def _within(error: np.ndarray, tolerance: float) -> bool:
    return bool(np.linalg.norm(error[:3]) <= tolerance and (error.size == 3 or np.linalg.norm(error[3:]) <= tolerance))


def singular_direction(jacobian: np.ndarray) -> tuple[float, np.ndarray]:
    """The smallest singular value of a task Jacobian and the joint motion it loses (unit vector)."""
    _, values, vt = np.linalg.svd(jacobian)
    count = min(jacobian.shape)
    if count == 0:
        raise InvalidReference("a task Jacobian needs at least one row and one joint")
    return float(values[count - 1]), vt[count - 1]
