"""The guards a loop gets unless told otherwise, and the registry of guards by name."""

from __future__ import annotations

import numpy as np

from ..controllers import Controller
from ..trajectories import Trajectory
from .base import Guard
from .braking import Braking
from .limits import PositionGuard, VelocityGuard
from .torque_rate import TorqueRateLimit
from .tracking import TrackingGuard, tracking_tolerance
from .watchdog import FiniteGuard, StaleStateGuard

__all__ = ["GUARDS", "default_guards"]

_KINDS = (FiniteGuard, StaleStateGuard, PositionGuard, VelocityGuard, TrackingGuard, TorqueRateLimit)
GUARDS: dict[str, type[Guard]] = {cls.name: cls for cls in _KINDS}
"""Guards by name (the name a :class:`~scara_pin.safety.Trip` carries)."""


def default_guards(
    controller: Controller,
    reference: Trajectory,
    control_period: float,
    *,
    stale_periods: int = 3,
    braking: Braking | None = None,
) -> list[Guard]:
    """Every guard whose bound the URDF or the law gives, in the order the loop checks them.

    Finite state and torque; stale state (``stale_periods``); positions with a braking margin
    (joints with both position limits; ``braking``, the model the safe state follows, default a
    :class:`~scara_pin.safety.Braking` with one period of latency); velocities (joints with a
    velocity limit); the tracking fault at :func:`~scara_pin.safety.tracking_tolerance` (ten
    times what the gains promise, or 10 % of the travel). The torque-rate limit is not a default:
    add a :class:`~scara_pin.safety.TorqueRateLimit` for a law that switches hard.
    """
    robot = controller.robot
    guards: list[Guard] = [FiniteGuard(robot.joint_names), StaleStateGuard(stale_periods)]
    if (np.isfinite(robot.position_lower) & np.isfinite(robot.position_upper)).any():
        guards.append(PositionGuard(braking or Braking(robot, control_period=control_period)))
    velocity = np.asarray(robot.velocity_limit, dtype=float)
    if (np.isfinite(velocity) & (velocity > 0)).any():
        guards.append(VelocityGuard(robot))
    guards.append(TrackingGuard(robot, tracking_tolerance(controller, reference, control_period)))
    return guards
