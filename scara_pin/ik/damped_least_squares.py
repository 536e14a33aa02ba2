"""Damped least squares on the Pinocchio model: scara_pin's own IK, the default.

Each step is ``dq = J^T (J J^T + lambda^2 I)^-1 e`` on the task rows, with
``lambda^2 = 1e-6 + |e|^2 / 2``, clipped to :data:`MAX_STEP` and halved until it reduces the
error. Joint limits are not held inside the solve: the caller checks the solution against them
(a tool path names the joint), and a redundant arm has no posture task (each step is the smallest
joint motion, so the null-space drift along a path is what the path makes it). For the measured
comparison with pink's QP solve (which holds limits inside it and has a posture task), see
:mod:`scara_pin.ik.qp` and ``scripts/ik_benchmark.py``.
"""

from __future__ import annotations

import numpy as np

from .base import IKSolver
from .targets import IKSolution, ToolTarget, solution, task_error, task_jacobian, within

__all__ = ["DAMPING", "MAX_STEP", "DampedLeastSquares"]

DAMPING = 1e-6
"""Damping of the least-squares step (squared, [m^2]): negligible away from singularities."""

MAX_STEP = 0.3
"""Largest joint step of one iteration [rad or m]: keeps Newton on the seed's branch."""


class DampedLeastSquares(IKSolver):
    """Levenberg-Marquardt Newton steps from the seed; the solution nearest the seed's branch.

    See :class:`~scara_pin.ik.base.IKSolver` for the arguments; ``posture`` must be ``None``
    (this solver has no posture task).
    """

    name = "dls"

    def solve(self, target: ToolTarget, seed) -> IKSolution:
        """Damped least squares from ``seed`` to ``target`` (see the module docstring)."""
        robot, frame, tolerance = self.robot, self.frame, self.tolerance
        coordinates = self._check(target, seed)
        jacobian = task_jacobian(robot, coordinates, target, frame)
        error = task_error(target, robot.data.oMf[frame])
        iterations = 0
        while iterations < self.max_iterations and not within(error, tolerance):
            iterations += 1
            # Damping grows with the error (Sugihara's Levenberg-Marquardt): quick far from a target
            # the arm cannot reach, where a fixed small damping crawls along the workspace boundary.
            damping = DAMPING + 0.5 * float(error @ error)
            step = jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + damping * np.eye(target.rows), error)
            largest = np.abs(step).max()
            if largest > MAX_STEP:
                step *= MAX_STEP / largest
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
        return solution(coordinates, error, iterations, tolerance)
