"""Inverse kinematics of the tool frame: two solvers on the Pinocchio model, one set of task rows.

- ``"dls"`` (:class:`DampedLeastSquares`, the default): scara_pin's own damped least squares.
- ``"pink"`` (:class:`~scara_pin.ik.qp.PinkSolver`, the ``ik`` extra: ``pip install scara_pin[ik]``): pink's QP
  with a maintained QP solver (DAQP through qpsolvers), joint limits held inside the QP and a
  posture task for redundant arms.

Why the default stays ``"dls"`` is measured, by ``scripts/ik_benchmark.py`` (the README's tool-path
section has the table): on the project's six tool paths (knots 1 mm apart, each solved from the
previous one) both build every path, reach every knot to 9.7e-10 m or better and hold every limit,
and the least-squares build is 1.6-2.4x faster (3-8.5x against pink with its posture task); a path
that needs a joint past its limit is refused by both, naming the joint. pink is the better solve
from a far seed (on 100 Panda poses seeded at mid-range it ends inside the limits every time and
succeeds on 79 %, where least squares lands outside them on 37 % and succeeds on 62 %) and when a
redundant arm should keep a posture: ask for it there, ``solve_ik(..., solver="pink",
posture=...)`` or ``ToolPath(..., ik="pink")``.
"""

from __future__ import annotations

from ..errors import InvalidArgument
from ..robot import Robot
from .base import IKSolver
from .damped_least_squares import DampedLeastSquares
from .targets import (
    IK_TOLERANCE,
    IKSolution,
    ToolTarget,
    singular_direction,
    task_error,
    task_jacobian,
    task_rows,
    tool_pose,
    tool_yaw,
)

__all__ = [
    "DEFAULT_IK_SOLVER",
    "IK_SOLVERS",
    "IK_TOLERANCE",
    "DampedLeastSquares",
    "IKSolution",
    "IKSolver",
    "ToolTarget",
    "make_solver",
    "singular_direction",
    "solve_ik",
    "task_error",
    "task_jacobian",
    "task_rows",
    "tool_pose",
    "tool_yaw",
]

IK_SOLVERS = ("dls", "pink")
"""The names :func:`make_solver` knows."""

DEFAULT_IK_SOLVER = "dls"
"""The solver a tool path uses unless told (the module docstring says why, from the measurement)."""


def make_solver(name: str, robot: Robot, frame: int | None = None, **options) -> IKSolver:
    """The IK solver called ``name`` for ``robot``'s tool ``frame`` (see :class:`IKSolver` for ``options``).

    Raises:
        InvalidArgument: an unknown name (the message lists :data:`IK_SOLVERS`), or bad options.
        MissingDependency: ``"pink"`` without the ``ik`` extra (the message gives the pip line).
    """
    if name == "dls":
        return DampedLeastSquares(robot, frame, **options)
    if name == "pink":
        from .qp import PinkSolver  # imports pink only when asked for

        return PinkSolver(robot, frame, **options)
    raise InvalidArgument(f"unknown IK solver {name!r}; known: {', '.join(IK_SOLVERS)}")


def solve_ik(
    robot: Robot,
    target: ToolTarget,
    seed,
    *,
    solver: str = DEFAULT_IK_SOLVER,
    frame: int | None = None,
    tolerance: float = IK_TOLERANCE,
    max_iterations: int = 200,
    posture=None,
) -> IKSolution:
    """One solve from ``seed`` (joint coordinates, size nv) to ``target`` by the solver called ``solver``.

    A solver built by :func:`make_solver` is faster for many solves on one arm. An unreachable
    target ends at the nearest pose the solver gets to, with ``converged=False``.

    Raises:
        InvalidArgument: an unknown solver, a non-finite target or seed, a posture given to a
            solver without a posture task.
        MissingDependency: ``"pink"`` without the ``ik`` extra.
    """
    options = {"tolerance": tolerance, "max_iterations": max_iterations, "posture": posture}
    return make_solver(solver, robot, frame, **options).solve(target, seed)
