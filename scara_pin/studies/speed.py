"""The speed study: how fast each controller can run a move before the tool leaves a tolerance.

The rows are :func:`scara_pin.studies.compare` rows over several speed scales (the move's time law
run that many times as fast, the controller's gains those of the move as planned). Two summaries:

* :func:`fastest_within`: per controller, plant mass and plant, the fastest tested speed up to
  which every tested speed keeps the tool within a tolerance [mm];
* :func:`motor_speed_limits`: how fast the motors allow the planned move: the speed scale at
  which its planned torque (RNEA, gravity included, sampled at the control period) reaches
  :data:`scara_pin.feasibility.EFFORT_SHARE` of a joint's effort limit (what the time-optimal
  reference plans to), and 100 % of it (no controller can follow faster).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from ..errors import InvalidArgument
from ..feasibility import EFFORT_SHARE
from ..robot import Robot, is_real_number
from ..scenario import Scenario
from ..trajectories import Trajectory

__all__ = ["DEFAULT_TOLERANCE_MM", "MotorSpeedLimits", "fastest_within", "motor_speed_limits"]

DEFAULT_TOLERANCE_MM = 1.0
"""Default tolerance of the tool's position error in the speed study [mm]."""

TOOL_ERROR_KEY = "tool_max_position_error_mm"


class MotorSpeedLimits(NamedTuple):
    """How fast the motors allow a planned move.

    Attributes:
        duration: the move as planned (speed scale 1) [s].
        at_share: the speed scale at which the planned torque reaches ``share`` of a joint's effort.
        at_limit: the speed scale at which it reaches the effort limit.
        share: the share of :attr:`at_share`.
    """

    duration: float
    at_share: float
    at_limit: float
    share: float


def _largest_speed(robot: Robot, trajectory: Trajectory, share: float, sample_period: float) -> float:
    """The largest speed scale ``k`` keeping every joint's torque within ``share`` of its limit.

    At speed ``k`` the same path point needs ``G(q) + k^2 (tau - G(q))`` (velocities scale by
    ``k``, accelerations by ``k^2``, so ``H a + C(q, v) v`` by ``k^2``): sampling the planned move
    once at the control period, ``k^2`` is the least, over samples and joints, of the room
    ``(+-share limit - G) / (tau - G)`` on the side the motion torque pushes.
    """
    count = max(2, math.ceil(trajectory.duration / sample_period) + 1)
    samples = trajectory.sample_many(np.linspace(0.0, trajectory.duration, count))
    model, data = robot.model, robot.model.createData()
    torque, gravity = np.empty((count, robot.nv)), np.empty((count, robot.nv))
    for k in range(count):
        q = robot.configuration(samples.q[k])
        torque[k] = pin.rnea(model, data, q, samples.v[k], samples.a[k])
        gravity[k] = pin.computeGeneralizedGravity(model, data, q)
    bound = share * np.asarray(robot.effort_limit, dtype=float)
    if np.any(np.abs(gravity) > bound):
        return 0.0
    motion = torque - gravity
    pushing = np.abs(motion) > 1e-12 * bound
    room = (np.sign(motion) * bound - gravity)[pushing] / motion[pushing]
    return math.inf if room.size == 0 else math.sqrt(float(room.min()))


def motor_speed_limits(scenario: Scenario, robot: Robot | None = None, share: float = EFFORT_SHARE) -> MotorSpeedLimits:
    """The speed scales at which the scenario's planned move (speed scale 1) meets the effort limits."""
    robot = scenario.load_robot() if robot is None else robot
    plan = scenario.plan_reference(robot)
    planned = plan.planned or plan.trajectory
    period = scenario.control_period
    return MotorSpeedLimits(
        duration=planned.duration,
        at_share=_largest_speed(robot, planned, share, period),
        at_limit=_largest_speed(robot, planned, 1.0, period),
        share=share,
    )


def fastest_within(rows: Sequence[dict[str, Any]], tolerance_mm: float = DEFAULT_TOLERANCE_MM) -> list[dict[str, Any]]:
    """Per controller, plant mass and plant: the fastest speed up to which the tool keeps ``tolerance_mm``.

    A speed counts only if every slower tested speed kept the tolerance too. Returns dicts with
    ``controller``, ``mass_scale``, ``plant``, ``fastest_speed`` (``None``: not even the slowest),
    ``tool_error_mm`` at that speed, and ``tolerance_mm``.

    Raises:
        InvalidArgument: ``tolerance_mm`` is not a finite number > 0, or rows lack the tool's error.
    """
    if not (is_real_number(tolerance_mm) and math.isfinite(tolerance_mm) and tolerance_mm > 0):
        raise InvalidArgument(f"the tolerance must be a finite number > 0 [mm], got {tolerance_mm!r}")
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for row in rows:
        if TOOL_ERROR_KEY not in row:
            raise InvalidArgument(f"speed study rows need {TOOL_ERROR_KEY!r}; got keys {sorted(row)}")
        groups.setdefault((row["controller"], row["mass_scale"], row["plant"]), []).append(row)
    out = []
    for (controller, mass, plant), cells in groups.items():
        best = None
        for row in sorted(cells, key=lambda r: r["speed_scale"]):
            if not row[TOOL_ERROR_KEY] <= tolerance_mm:
                break
            best = row
        out.append(
            {
                "controller": controller,
                "mass_scale": mass,
                "plant": plant,
                "fastest_speed": None if best is None else best["speed_scale"],
                "tool_error_mm": None if best is None else best[TOOL_ERROR_KEY],
                "tolerance_mm": float(tolerance_mm),
            }
        )
    return out
