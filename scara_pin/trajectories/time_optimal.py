"""Time-optimal time laws along a joint path: TOPP-RA with torque and velocity limits.

:func:`time_optimal_law` asks ``toppra`` for the fastest path velocity ``u'(u)`` that keeps every
joint's torque (Pinocchio's RNEA, gravity included) within ``effort_share`` of its effort limit
and its velocity within ``velocity_share`` of its velocity limit, at rest at both ends. The
result is the profile of reachability analysis: constant path acceleration between grid points,
so the joints' positions and velocities are continuous and their accelerations step at the grid
points. The margins are the room left for the controller: see
:func:`scara_pin.planning.time_optimal_reference`, which also checks the torque at every control
period and slows the law where the grid's collocation let a sample through above the share.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InvalidReference, MissingDependency
from ..robot import is_real_number
from .base import Reference, Trajectory, _times
from .path import JointPath

if TYPE_CHECKING:
    from ..robot import Robot

__all__ = ["GRID_POINTS", "TimeOptimalLaw", "check_share", "time_optimal_law"]

GRID_POINTS = 400
"""Grid intervals of the TOPP-RA parameterisation along a path."""


class TimeOptimalLaw(Trajectory):
    """The path parameter ``u(t)`` from grid velocities: constant ``u''`` between grid points.

    Args:
        grid: path parameters, increasing from 0 to 1.
        path_velocity: ``u'`` at each grid point [1/s], zero at both ends, > 0 inside.
    """

    def __init__(self, grid, path_velocity) -> None:
        grid = np.asarray(grid, dtype=float)
        speed = np.asarray(path_velocity, dtype=float)
        if grid.shape != speed.shape or grid.size < 2 or not np.all(np.isfinite(speed)):
            raise InvalidReference("a time-optimal law needs one finite path velocity per grid point")
        if np.any(speed[1:-1] <= 0):
            raise InvalidReference("the path stops inside the move: no time-optimal law through it")
        super().__init__([0.0], [1.0])
        step = np.diff(grid)
        interval = 2.0 * step / (speed[:-1] + speed[1:])
        self._grid = grid
        self._speed = speed
        self._acceleration = (speed[1:] ** 2 - speed[:-1] ** 2) / (2.0 * step)
        self._times = np.concatenate([[0.0], np.cumsum(interval)])

    @property
    def duration(self) -> float:
        """Time from rest at the start to rest at the end [s]."""
        return float(self._times[-1])

    def sample_many(self, times) -> Reference:
        """``u``, ``u'``, ``u''`` at each of ``times`` [s], (len(times), 1) each."""
        times = _times(times)
        clipped = np.clip(times, 0.0, self.duration)
        k = np.clip(np.searchsorted(self._times, clipped, side="right") - 1, 0, self._grid.size - 2)
        tau = clipped - self._times[k]
        acceleration = self._acceleration[k]
        u = self._grid[k] + self._speed[k] * tau + 0.5 * acceleration * tau**2
        du = self._speed[k] + acceleration * tau
        moving = (times >= 0.0) & (times < self.duration)
        u = np.where(times >= self.duration, 1.0, np.minimum(u, 1.0))
        du = np.where(moving, np.maximum(du, 0.0), 0.0)
        return Reference(u[:, None], du[:, None], np.where(moving, acceleration, 0.0)[:, None])


def check_share(name: str, value) -> float:
    """``value`` as a float, or InvalidReference unless it is a share of a limit in (0, 1]."""
    if not (is_real_number(value) and math.isfinite(value) and 0 < value <= 1):
        raise InvalidReference(f"{name} must be a number in (0, 1] (a share of the URDF's limit), got {value!r}")
    return float(value)


def time_optimal_law(
    robot: Robot, path: JointPath, effort_share: float, velocity_share: float, grid_points: int = GRID_POINTS
) -> TimeOptimalLaw:
    """The fastest rest-to-rest law along ``path`` within the shares of the URDF's limits.

    Args:
        robot: the arm; every joint needs a finite effort and velocity limit > 0.
        path: the joint path; it must move (a path that ends where it starts has no time law).
        effort_share: share of each joint's effort limit the torque may use, in (0, 1].
        velocity_share: share of each joint's velocity limit the speed may use, in (0, 1].
        grid_points: TOPP-RA grid intervals, a whole number >= 2.

    Raises:
        InvalidReference: a share outside (0, 1], a path that does not move or of the wrong
            size, a joint without usable limits, or no law exists (gravity alone needs more than
            the share somewhere).
        MissingDependency: toppra is not installed.
    """
    effort_share = check_share("effort_share", effort_share)
    velocity_share = check_share("velocity_share", velocity_share)
    if isinstance(grid_points, bool) or not isinstance(grid_points, (int, np.integer)) or grid_points < 2:
        raise InvalidReference(f"grid_points must be a whole number >= 2, got {grid_points!r}")
    if path.nv != robot.nv:
        raise InvalidReference(f"{robot.name} has {robot.nv} joints; the path has {path.nv}")
    if not np.any(np.abs(path.q - path.q[0]) > 0):
        raise InvalidReference("a time-optimal move needs a path that moves; this one ends where it starts")
    for label, limits in (("effort", robot.effort_limit), ("velocity", robot.velocity_limit)):
        unusable = ~(np.isfinite(limits) & (np.asarray(limits) > 0))
        if unusable.any():
            i = int(np.flatnonzero(unusable)[0])
            raise InvalidReference(
                f"a time-optimal move needs every joint's {label} limit finite and > 0; "
                f"joint {robot.joint_names[i]} has {limits[i]:g}"
            )
    try:
        import toppra
        import toppra.algorithm
        import toppra.constraint
    except ImportError:
        raise MissingDependency("toppra is not installed; pip install 'scara_pin[motion]'") from None
    toppra.setup_logging("CRITICAL")
    effort = effort_share * np.asarray(robot.effort_limit, dtype=float)
    velocity = velocity_share * np.asarray(robot.velocity_limit, dtype=float)
    geometric = toppra.SplineInterpolator(path.u, path.q)

    def inverse_dynamics(q, v, a):
        return robot.inverse_dynamics(robot.configuration(q), v, a)

    constraints = [
        toppra.constraint.JointVelocityConstraint(np.column_stack([-velocity, velocity])),
        toppra.constraint.JointTorqueConstraint(
            inverse_dynamics, np.column_stack([-effort, effort]), np.zeros(robot.nv)
        ),
    ]
    grid = np.linspace(0.0, 1.0, grid_points + 1)
    solver = toppra.algorithm.TOPPRA(constraints, geometric, gridpoints=grid, solver_wrapper="seidel")
    _, path_velocity, _ = solver.compute_parameterization(0.0, 0.0)
    if path_velocity is None or not np.all(np.isfinite(path_velocity)):
        gravity = np.array([np.abs(robot.gravity(robot.configuration(q))) for q in path(grid)]).max(axis=0)
        weak = [robot.joint_names[i] for i in np.flatnonzero(gravity >= effort)]
        because = (
            f"gravity alone needs more than {effort_share:.0%} of the effort of {weak}" if weak else "TOPP-RA failed"
        )
        raise InvalidReference(f"no time-optimal move along this path: {because}")
    return TimeOptimalLaw(grid, np.maximum(path_velocity, 0.0))
