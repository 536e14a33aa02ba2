"""Jerk-limited point-to-point moves (Ruckig): velocity, acceleration and jerk bounded per joint."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..errors import InvalidReference, MissingDependency
from .base import Reference, Trajectory, _per_joint, _time, _times

if TYPE_CHECKING:
    from ..robot import Robot

__all__ = ["JerkLimited"]


class JerkLimited(Trajectory):
    """A rest-to-rest move within velocity, acceleration and jerk limits, all joints arriving together.

    Ruckig computes the time-optimal jerk-limited profile of the slowest joint and synchronises
    the others in phase (the joints move on the straight line from start to goal, as with LSPB,
    where Ruckig can; else in time). The acceleration is continuous (it ramps at the jerk limit),
    so the torque has no steps for the controller to chase.

    Args:
        start: start joint coordinates, size n [rad or m].
        goal: goal joint coordinates, size n.
        max_velocity: velocity limit, scalar or per joint [rad/s or m/s], > 0.
        acceleration: acceleration limit, scalar or per joint [rad/s^2 or m/s^2], > 0.
        jerk: jerk limit, scalar or per joint [rad/s^3 or m/s^3], > 0.
        duration: optional longer duration [s].
        robot: if given, start and goal must be inside its limits.
    """

    def __init__(
        self,
        start,
        goal,
        max_velocity,
        acceleration,
        jerk,
        *,
        duration: float | None = None,
        robot: Robot | None = None,
    ) -> None:
        super().__init__(start, goal, robot)
        try:
            import ruckig
        except ImportError:
            raise MissingDependency("ruckig is not installed; pip install 'scara_pin[motion]'") from None
        self.max_velocity = _per_joint("max_velocity", max_velocity, self.nv, positive=True)
        self.acceleration = _per_joint("acceleration", acceleration, self.nv, positive=True)
        self.jerk = _per_joint("jerk", jerk, self.nv, positive=True)
        inputs = ruckig.InputParameter(self.nv)
        inputs.current_position = self.start.tolist()
        inputs.target_position = self.goal.tolist()
        inputs.max_velocity = self.max_velocity.tolist()
        inputs.max_acceleration = self.acceleration.tolist()
        inputs.max_jerk = self.jerk.tolist()
        inputs.synchronization = ruckig.Synchronization.Phase
        if duration is not None:
            inputs.minimum_duration = float(duration)
        self._profile = ruckig.Trajectory(self.nv)
        outcome = ruckig.Ruckig(self.nv).calculate(inputs, self._profile)
        if outcome != ruckig.Result.Working:
            raise InvalidReference(f"ruckig found no jerk-limited move for these limits ({outcome.name})")
        self._duration = float(self._profile.duration)

    @property
    def duration(self) -> float:
        """Time from start to goal [s] (the time-optimal one within the limits, or the longer one given)."""
        return self._duration

    def sample(self, t: float) -> Reference:
        """The reference at time ``t`` [s]."""
        t = _time(t)
        if t < 0.0 or t >= self._duration:
            return Reference(self._start.copy() if t < 0.0 else self._goal.copy(), np.zeros(self.nv), np.zeros(self.nv))
        q, v, a = self._profile.at_time(t)
        return Reference(np.array(q), np.array(v), np.array(a))

    def sample_many(self, times) -> Reference:
        """The reference at each of ``times`` [s], (len(times), n) each."""
        times = _times(times)
        q, v, a = (np.zeros((times.size, self.nv)) for _ in range(3))
        for k, t in enumerate(times):
            if t < 0.0:
                q[k] = self._start
            elif t >= self._duration:
                q[k] = self._goal
            else:
                q[k], v[k], a[k] = self._profile.at_time(float(t))
        return Reference(q, v, a)
