"""Jerk-limited point-to-point moves (Ruckig): velocity, acceleration and jerk bounded per joint."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InvalidReference, MissingDependency
from ..robot import is_real_number
from .base import Reference, Trajectory, _per_joint, _time, _times

if TYPE_CHECKING:
    from ..robot import Robot

__all__ = ["JerkLimited"]


_RUCKIG_RESULTS = {
    -1: "ruckig failed",
    -100: "ruckig refused the input (a limit too small or too large for its numerics)",
    -101: (
        "the move would last longer than ruckig can synchronise joints over (about 7e3 s): "
        "the limits are too small for the distance"
    ),
    -102: "a position limit of ruckig's input is violated",
    -104: "a limit is zero",
    -110: "ruckig could not compute the duration of a joint (a limit too small or too large for its numerics)",
    -111: "ruckig could not synchronise the joints",
}
"""What ruckig's error results mean (its ``Result`` enum; the Python binding names only some)."""


def _result_code(error: ValueError) -> int:
    """The code in ``ValueError('-101 is not a valid Result')``; re-raises anything else."""
    head = str(error).split(" ", 1)[0]
    try:
        return int(head)
    except ValueError:
        raise error from None


def _limits(move: JerkLimited) -> str:
    return (
        f"velocity {_listing(move.max_velocity)}, acceleration {_listing(move.acceleration)}, "
        f"jerk {_listing(move.jerk)} over a distance of {_listing(np.abs(move.goal - move.start))}"
    )


def _listing(values: np.ndarray) -> str:
    return "[" + ", ".join(f"{x:.3g}" for x in values) + "]"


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
            if not (is_real_number(duration) and math.isfinite(duration) and duration >= 0):
                raise InvalidReference(f"duration must be a finite number >= 0 [s] or None, got {duration!r}")
            inputs.minimum_duration = float(duration)
        self._profile = ruckig.Trajectory(self.nv)
        try:
            outcome = ruckig.Ruckig(self.nv).calculate(inputs, self._profile)
            code = int(outcome)
        except ruckig.RuckigError:  # ruckig's own input check: limits its numerics cannot take
            raise InvalidReference(
                f"ruckig cannot time this move: {_limits(self)} are outside what its numerics take"
            ) from None
        except ValueError as error:  # a result code the binding has no name for (ruckig 0.19: -101)
            code = _result_code(error)
        if code not in (int(ruckig.Result.Working), int(ruckig.Result.Finished)):
            reason = _RUCKIG_RESULTS.get(code, f"ruckig result {code}")
            raise InvalidReference(f"no jerk-limited move for {_limits(self)}: {reason}")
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
