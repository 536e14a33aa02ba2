"""Can the motors make a move? Inverse dynamics along the reference against the effort limits.

:func:`effort_demand` runs RNEA (with gravity) on the reference every millisecond (at least 200
samples) and keeps each joint's peak torque and when it happens. A default move is slowed in time
until no joint needs more than :data:`EFFORT_SHARE` of its effort limit
(:func:`time_scale_to_fit`); a move the user gives is only reported.

Why half: the reference torque is what the law must produce on the nominal model. The sliding-mode
gain rules (:mod:`scara_pin.tuning`) put a switched term of about twice the motion torque plus the
gravity error of a 30 % model error on top of it, inside 90 % of the limit; with the move at half
the limit that fits on the arms we tried, where a move at 90 % would leave the switched term no
room and the loop saturates.

Slowing by a factor ``s`` (velocities / s, accelerations / s^2, duration x s) divides the motion
torque ``H a + C(q, v) v`` by ``s^2`` and leaves gravity as it is, so
``s^2 = max |tau - G| / (share * limit - |G|)`` over joints and samples fits the move.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .robot import Robot
from .trajectories import Trajectory

__all__ = ["EFFORT_SHARE", "EffortDemand", "effort_demand", "time_scale_to_fit"]

EFFORT_SHARE = 0.5
"""Largest share of a joint's effort limit a default move may need (see the module docstring)."""

_SAMPLE_PERIOD = 1e-3
_MIN_SAMPLES = 200


class EffortDemand(NamedTuple):
    """Peak joint torques along a reference.

    Attributes:
        torque: largest ``|tau_i|`` (inverse dynamics with gravity) [N m or N].
        time: when each joint needs it [s].
        limit: the working effort limits (:meth:`scara_pin.Robot.working_limits`) [N m or N].
        motion: the same samples' largest ``|tau_i - G_i|`` [N m or N].
        gravity: largest ``|G_i|`` [N m or N].
    """

    torque: np.ndarray
    time: np.ndarray
    limit: np.ndarray
    motion: np.ndarray
    gravity: np.ndarray

    @property
    def share(self) -> np.ndarray:
        """Peak torque as a fraction of the effort limit, per joint."""
        return self.torque / self.limit

    def findings(self, joint_names, share: float = EFFORT_SHARE) -> list[str]:
        """One line per joint that needs more than ``share`` of its limit."""
        return [
            f"joint {joint_names[i]} needs {self.torque[i]:.4g} at t = {self.time[i]:.3f} s, "
            f"{self.share[i]:.0%} of its effort limit {self.limit[i]:.4g}"
            + (" (the motors cannot make this move)" if self.share[i] > 1 else "")
            for i in np.flatnonzero(self.share > share)
        ]


def effort_demand(robot: Robot, reference: Trajectory) -> EffortDemand:
    """Inverse dynamics (RNEA, gravity included) along ``reference``, sampled every 1 ms."""
    count = max(_MIN_SAMPLES, math.ceil(reference.duration / _SAMPLE_PERIOD) + 1)
    times = np.linspace(0.0, reference.duration, count)
    samples = reference.sample_many(times)
    model, data = robot.model, robot.model.createData()
    torque = np.empty((count, robot.nv))
    gravity = np.empty((count, robot.nv))
    for k in range(count):
        q = robot.configuration(samples.q[k])
        torque[k] = pin.rnea(model, data, q, samples.v[k], samples.a[k])
        gravity[k] = pin.computeGeneralizedGravity(model, data, q)
    magnitude = np.abs(torque)
    peak = magnitude.argmax(axis=0)
    columns = np.arange(robot.nv)
    return EffortDemand(
        torque=magnitude[peak, columns],
        time=times[peak],
        limit=np.array(robot.working_limits().effort),
        motion=np.abs(torque - gravity).max(axis=0),
        gravity=np.abs(gravity).max(axis=0),
    )


def time_scale_to_fit(robot: Robot, reference: Trajectory, share: float = EFFORT_SHARE) -> float:
    """The factor ``s >= 1`` by which slowing ``reference`` keeps every joint within ``share``.

    Returns ``math.inf`` where gravity alone needs more than ``share`` of a joint's effort.
    """
    demand = effort_demand(robot, reference)
    if np.all(demand.share <= share):
        return 1.0
    room = share * demand.limit - demand.gravity
    if np.any(room <= 0):
        return math.inf
    return max(1.0, math.sqrt(float(np.max(demand.motion / room))))
