"""The speed study: how fast each controller can run a move before the tool leaves a tolerance.

The rows are :func:`scara_pin.studies.compare` rows over several speed scales (the move's time law
run that many times as fast, the controller's gains those of the move as planned). Two summaries:

* :func:`fastest_within`: per controller, plant mass and plant, the fastest tested speed up to
  which every tested speed keeps the tool within a tolerance [mm];
* :func:`motor_speed_limits`: how fast the motors allow the planned move: the speed scale at
  which its planned torque (RNEA, gravity included, sampled at the control period) reaches
  :data:`scara_pin.feasibility.EFFORT_SHARE` of a joint's effort limit or its speed
  :data:`scara_pin.planning.VELOCITY_SHARE` of the velocity limit (the margins the time-optimal
  reference plans with), and where either reaches 100 % (no controller can follow faster).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

from ..errors import InvalidArgument
from ..feasibility import EFFORT_SHARE, speed_scale_to_fit
from ..planning import VELOCITY_SHARE
from ..robot import Robot, is_real_number
from ..scenario import Scenario

__all__ = ["DEFAULT_TOLERANCE_MM", "MotorSpeedLimits", "fastest_within", "motor_speed_limits"]

DEFAULT_TOLERANCE_MM = 1.0
"""Default tolerance of the tool's position error in the speed study [mm]."""

TOOL_ERROR_KEY = "tool_max_position_error_mm"


class MotorSpeedLimits(NamedTuple):
    """How fast the motors allow a planned move.

    Attributes:
        duration: the move as planned (speed scale 1) [s].
        at_share: the speed scale at which the planned torque reaches ``share`` of a joint's
            effort, or a joint's speed :data:`~scara_pin.planning.VELOCITY_SHARE` of its limit.
        at_limit: the speed scale at which either reaches its limit.
        share: the effort share of :attr:`at_share`.
        binding: what sets :attr:`at_share`, e.g. ``"effort of joint1"``.
    """

    duration: float
    at_share: float
    at_limit: float
    share: float
    binding: str


def motor_speed_limits(scenario: Scenario, robot: Robot | None = None, share: float = EFFORT_SHARE) -> MotorSpeedLimits:
    """The speed scales at which the scenario's planned move (speed scale 1) meets the effort limits."""
    robot = scenario.load_robot() if robot is None else robot
    plan = scenario.plan_reference(robot)
    planned = plan.planned or plan.trajectory
    period = scenario.control_period
    at_share, binding = speed_scale_to_fit(robot, planned, share, VELOCITY_SHARE, period)
    at_limit, _ = speed_scale_to_fit(robot, planned, 1.0, 1.0, period)
    return MotorSpeedLimits(planned.duration, at_share, at_limit, share, binding)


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
