"""pink's QP inverse kinematics (a maintained QP solver through qpsolvers): limits held inside the solve.

Each iteration is one call of :func:`pink.solve_ik`: a quadratic program over the joint step
``dq`` whose cost is the tool task ``|J dq + e|^2`` (the same task rows as
:mod:`scara_pin.ik.targets`, so this solver and :mod:`scara_pin.ik.damped_least_squares` aim at
the same thing) with the same Levenberg-Marquardt damping ``1e-6 + |e|^2 / 2``, plus, on request, a
posture task; and whose constraints are pink's ``ConfigurationLimit`` (every bounded joint stays
inside its limits: each step covers at most half the way left to a limit) and ``VelocityLimit``
(each joint steps at most its velocity limit times :attr:`PinkSolver.step_time`, which bounds the
largest step to :data:`~scara_pin.ik.damped_least_squares.MAX_STEP`, as the least-squares solve's
clip does).

The posture task is projected onto the tool task's null space (error ``N (q - q_posture)``,
Jacobian ``N = I - J^+ J``), so it moves only the joints the tool does not need: pink's plain
``PostureTask`` in the same cost pulls the tool off its target in proportion to its weight
(``scripts/ik_benchmark.py`` measures it: about 1e-5 m on Panda at a posture cost of 1e-3), which
a tool path held to 1e-9 m cannot take. ``project_posture=False`` uses the plain task, for that
measurement.

Needs the ``ik`` extra: ``pip install scara_pin[ik]`` (pin-pink, qpsolvers, daqp).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import InvalidArgument, MissingDependency
from ..robot import Robot
from .base import IKSolver
from .damped_least_squares import DAMPING, MAX_STEP
from .targets import IK_TOLERANCE, IKSolution, ToolTarget, solution, task_error, task_rows, within

__all__ = ["DEFAULT_QP_SOLVER", "POSTURE_COST", "PinkSolver"]

DEFAULT_QP_SOLVER = "daqp"
"""The QP solver qpsolvers is asked for: DAQP, a dual active-set solver for small dense problems."""

POSTURE_COST = 1e-2
"""Weight of the posture task against the tool task's 1 [cost/rad against cost/m]."""

POSTURE_SETTLED = 1e-6
"""Largest joint step [rad or m] below which the posture has settled and the tool task finishes alone."""

_STALLED = 1e-13
"""A step smaller than this [rad or m] on every joint: the solve has got as near as it will."""

INSTALL = "pip install scara_pin[ik]"


def _import_pink():
    try:
        import pink
        import qpsolvers
        from pink.limits import ConfigurationLimit, VelocityLimit
        from pink.tasks import PostureTask, Task
    except ImportError as exc:
        raise MissingDependency(
            f"the 'pink' IK solver needs pin-pink and qpsolvers ({exc.name} is missing); {INSTALL}"
        ) from None
    return pink, qpsolvers, ConfigurationLimit, VelocityLimit, PostureTask, Task


class PinkSolver(IKSolver):
    """Inverse kinematics by pink's QP, joint limits held inside it (see the module docstring).

    Args:
        robot: the arm.
        frame: the tool frame's index (default: :meth:`Robot.tool_frame`).
        tolerance: largest residual of a solved pose, position [m] and orientation [rad].
        max_iterations: QP iterations before a solve gives up.
        posture: joint coordinates [rad or m] a redundant arm is pulled toward in the tool task's
            null space, or ``None``.
        posture_cost: the posture task's weight [cost/rad], > 0.
        qp_solver: the qpsolvers backend (default :data:`DEFAULT_QP_SOLVER`).
        project_posture: project the posture task onto the tool task's null space (the default);
            ``False`` is pink's plain ``PostureTask``, which trades tool error for posture.

    Raises:
        MissingDependency: pink or qpsolvers is not installed, or the QP solver is not (the
            message gives the pip line).
        InvalidArgument: an unknown QP solver (the message lists the installed ones), a posture
            cost that is not positive, or a bad tolerance, iteration count or posture.
    """

    name = "pink"
    has_posture_task = True

    def __init__(
        self,
        robot: Robot,
        frame: int | None = None,
        *,
        tolerance: float = IK_TOLERANCE,
        max_iterations: int = 200,
        posture=None,
        posture_cost: float = POSTURE_COST,
        qp_solver: str = DEFAULT_QP_SOLVER,
        project_posture: bool = True,
    ) -> None:
        super().__init__(robot, frame, tolerance=tolerance, max_iterations=max_iterations, posture=posture)
        pink, qpsolvers, ConfigurationLimit, VelocityLimit, PostureTask, Task = _import_pink()
        if qp_solver not in qpsolvers.available_solvers:
            known = ", ".join(sorted(qpsolvers.available_solvers)) or "none"
            if qp_solver == DEFAULT_QP_SOLVER:
                raise MissingDependency(f"the 'pink' IK solver's QP solver {qp_solver} is not installed; {INSTALL}")
            raise InvalidArgument(f"unknown or uninstalled QP solver {qp_solver!r}; installed: {known}")
        if not (isinstance(posture_cost, (int, float)) and np.isfinite(posture_cost) and posture_cost > 0):
            raise InvalidArgument(f"posture_cost must be a positive finite number, got {posture_cost!r}")
        self._pink = pink
        self.qp_solver = qp_solver
        # DAQP holds constraints to 1e-6 by default: a joint would end up to 1e-6 rad past its
        # limit (measured on Panda), which the caller's check (1e-12) refuses.
        self._qp_settings = {"primal_tol": 1e-12} if qp_solver == "daqp" else {}
        model = robot.model
        velocity_limit = np.asarray(robot.velocity_limit, dtype=float)
        usable = np.isfinite(velocity_limit) & (velocity_limit > 0)
        fastest = float(velocity_limit[usable].max()) if usable.any() else 1.0
        self.step_time = MAX_STEP / fastest
        """The QP's time step [s]: the fastest joint's velocity limit times it is MAX_STEP."""
        # A joint the URDF gives no velocity limit still steps at most MAX_STEP per iteration.
        velocity_limit = np.where(usable, velocity_limit, fastest)
        self.limits = [ConfigurationLimit(model), VelocityLimit(model, velocity_limit)]
        self._lower = np.where(np.isfinite(robot.position_lower), robot.position_lower, -np.inf)
        self._upper = np.where(np.isfinite(robot.position_upper), robot.position_upper, np.inf)
        neutral = robot.configuration(robot.neutral_coordinates())
        self._configuration = pink.Configuration(model, model.createData(), neutral)
        self._tool = _tool_task(Task, model, self.frame)
        self._tasks: list = [self._tool]
        # pink's plain PostureTask is measured as pink runs it: both tasks to the end, no finish.
        self._polish = project_posture
        if self.posture is not None:
            if project_posture:
                self._tasks.append(_null_space_posture_task(Task, self._tool, self.posture, posture_cost))
            else:
                plain = PostureTask(cost=float(posture_cost))
                plain.set_target(robot.configuration(self.posture))
                self._tasks.append(plain)

    def solve(self, target: ToolTarget, seed) -> IKSolution:
        """QP steps from ``seed`` (moved inside the joint limits first) to ``target``.

        With a posture, the steps first serve both tasks until they settle (the largest step below
        :data:`POSTURE_SETTLED`, or half the iterations spent), then the tool task alone finishes:
        the posture's null-space motion is linearised, so while it moves far the tool strays from
        the target by the square of the step. With ``project_posture=False`` both tasks run to
        the end (until the steps settle), as pink runs them.
        """
        coordinates = np.clip(self._check(target, seed), self._lower, self._upper)
        configuration, robot, tool = self._configuration, self.robot, self._tool
        tool.target = target
        configuration.update(robot.configuration(coordinates))
        tool.coordinates = coordinates
        error = task_error(target, configuration.data.oMf[self.frame])
        tasks = self._tasks
        iterations = 0
        while iterations < self.max_iterations:
            if (len(tasks) == 1 or not self._polish) and within(error, self.tolerance):
                break
            iterations += 1
            try:
                velocity = self._pink.solve_ik(
                    configuration,
                    tasks,
                    self.step_time,
                    solver=self.qp_solver,
                    damping=1e-12,
                    limits=self.limits,
                    safety_break=False,
                    **self._qp_settings,
                )
            except self._pink.exceptions.NoSolutionFound:
                break  # the QP is infeasible only if the limits are: reported as not converged
            step = velocity * self.step_time
            largest = float(np.abs(step).max())
            if (
                self._polish
                and len(tasks) > 1
                and (largest < POSTURE_SETTLED or iterations >= self.max_iterations // 2)
            ):
                tasks = tasks[:1]
            elif not largest > (_STALLED if self._polish else POSTURE_SETTLED):
                break  # the nearest the arm gets inside its limits
            coordinates = coordinates + step
            configuration.update(robot.configuration(coordinates))
            tool.coordinates = coordinates
            error = task_error(target, configuration.data.oMf[self.frame])
        return solution(coordinates, error, iterations, self.tolerance)


def _tool_task(task_base, model: pin.Model, frame: int):
    """A pink task on the tool target's rows: error ``pose - target``, Jacobian the task rows."""

    class ToolTask(task_base):
        def __init__(self) -> None:
            # pink's Levenberg-Marquardt term mu = lm_damping |e|^2 plus the solve's damping: the
            # least-squares solve's lambda^2 = 1e-6 + |e|^2 / 2 (the Tikhonov part is added below).
            super().__init__(cost=1.0, gain=1.0, lm_damping=0.5)
            self.target: ToolTarget | None = None
            self.coordinates: np.ndarray | None = None

        def compute_error(self, configuration) -> np.ndarray:
            assert self.target is not None  # set by PinkSolver.solve before any QP
            return -task_error(self.target, configuration.data.oMf[frame])

        def compute_jacobian(self, configuration) -> np.ndarray:
            assert self.target is not None
            jacobian = pin.getFrameJacobian(model, configuration.data, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            return task_rows(jacobian, self.target)

        def compute_qp_objective(self, configuration):
            hessian, linear = super().compute_qp_objective(configuration)
            return hessian + DAMPING * np.eye(hessian.shape[0]), linear

        def __repr__(self) -> str:
            return f"ToolTask(frame={frame}, target={self.target!r})"

    return ToolTask()


def _null_space_posture_task(task_base, tool, posture: np.ndarray, cost: float):
    """A posture task ``N (q - posture)`` in the null space ``N = I - J^+ J`` of the tool task."""

    class NullSpacePostureTask(task_base):
        def __init__(self) -> None:
            super().__init__(cost=float(cost), gain=1.0, lm_damping=0.0)

        def _projector(self, configuration) -> np.ndarray:
            jacobian = tool.compute_jacobian(configuration)
            return np.eye(jacobian.shape[1]) - np.linalg.pinv(jacobian, rcond=1e-6) @ jacobian

        def compute_error(self, configuration) -> np.ndarray:
            return self._projector(configuration) @ (tool.coordinates - posture)

        def compute_jacobian(self, configuration) -> np.ndarray:
            return self._projector(configuration)

        def __repr__(self) -> str:
            return f"NullSpacePostureTask(cost={cost}, posture={posture!r})"

    return NullSpacePostureTask()
