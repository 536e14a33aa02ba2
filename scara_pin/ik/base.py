"""The interface every IK solver of :mod:`scara_pin.ik` offers: built once for an arm, then ``solve``.

Build and solve are separate, as in pink (``build_ik`` / ``solve_ik``): what depends only on the
arm (the tool frame, the limits, a QP's constant rows) is set up once, and a tool path then solves
its thousands of knots, each from the previous one, without rebuilding it.
"""

from __future__ import annotations

import abc
import math

import numpy as np

from ..errors import InvalidArgument
from ..robot import Robot
from .targets import IK_TOLERANCE, IKSolution, ToolTarget

__all__ = ["IKSolver"]


class IKSolver(abc.ABC):
    """Inverse kinematics of one arm's tool frame.

    Args:
        robot: the arm.
        frame: the tool frame's index (default: :meth:`Robot.tool_frame`).
        tolerance: largest residual of a solved pose, position [m] and orientation [rad].
        max_iterations: iterations before a solve gives up (it returns the pose it got to).
        posture: joint coordinates [rad or m] (size nv) a redundant arm is pulled toward within the
            tool task's null space, or ``None`` for none. Only solvers with a posture task take it.

    Raises:
        InvalidArgument: a tolerance that is not a positive finite number, fewer than one
            iteration, or a posture of the wrong size or not finite.
    """

    name = ""
    """The name :func:`scara_pin.ik.make_solver` knows this solver by."""

    has_posture_task = False
    """Whether the solver takes a ``posture``."""

    def __init__(
        self,
        robot: Robot,
        frame: int | None = None,
        *,
        tolerance: float = IK_TOLERANCE,
        max_iterations: int = 200,
        posture=None,
    ) -> None:
        if not (isinstance(tolerance, (int, float)) and math.isfinite(tolerance) and tolerance > 0):
            raise InvalidArgument(f"IK tolerance must be a positive finite number [m, rad], got {tolerance!r}")
        if not (isinstance(max_iterations, int) and max_iterations >= 1):
            raise InvalidArgument(f"IK max_iterations must be an integer >= 1, got {max_iterations!r}")
        self.robot = robot
        self.frame = robot.tool_frame() if frame is None else frame
        self.tolerance = float(tolerance)
        self.max_iterations = max_iterations
        if posture is not None and not self.has_posture_task:
            raise InvalidArgument(f"the {self.name!r} IK solver has no posture task; use solver='pink' for a posture")
        self.posture = None if posture is None else _coordinates(robot, posture, "IK posture")

    @abc.abstractmethod
    def solve(self, target: ToolTarget, seed) -> IKSolution:
        """Joint coordinates that put the tool on ``target``, searched from ``seed`` (size nv).

        An unreachable target ends at the nearest pose the solver gets to, with
        ``converged=False``; the caller decides what that means.

        Raises:
            InvalidArgument: a seed of the wrong size or not finite, or a target that is not finite.
        """

    def _check(self, target: ToolTarget, seed) -> np.ndarray:
        values = [np.asarray(target.position, dtype=float)]
        if target.rotation is not None:
            values.append(np.asarray(target.rotation, dtype=float))
        if target.yaw is not None:
            values.append(np.asarray([target.yaw], dtype=float))
        if (
            values[0].shape != (3,)
            or (target.rotation is not None and values[1].shape != (3, 3))
            or not all(np.all(np.isfinite(v)) for v in values)
        ):
            raise InvalidArgument(
                "an IK target needs a finite position of 3 numbers [m] and a finite orientation "
                f"(a 3 x 3 rotation or a yaw [rad]), got {target!r}"
            )
        return _coordinates(self.robot, seed, "IK seed")


def _coordinates(robot: Robot, values, what: str) -> np.ndarray:
    coordinates = np.array(values, dtype=float)
    if coordinates.shape != (robot.nv,) or not np.all(np.isfinite(coordinates)):
        raise InvalidArgument(f"{what} must be {robot.nv} finite joint coordinates [rad or m], got {values!r}")
    return coordinates
