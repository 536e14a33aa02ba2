"""A trajectory played faster or slower: the speed study's scale on the time law."""

from __future__ import annotations

import math

from ..errors import InvalidReference
from ..robot import is_real_number
from .base import Reference, Trajectory, _time, _times

__all__ = ["MAX_SPEED_SCALE", "TimeScaled", "check_speed_scale"]

MAX_SPEED_SCALE = 1e3
"""The largest speed scale: a thousand times the planned speed (a million times its torque)."""


def check_speed_scale(speed, what: str = "speed scale") -> float:
    """``speed`` as a float, or InvalidReference unless it is a number in (0, :data:`MAX_SPEED_SCALE`]."""
    if not is_real_number(speed) or not math.isfinite(speed) or not 0 < speed <= MAX_SPEED_SCALE:
        raise InvalidReference(
            f"{what} must be a finite number > 0 and <= {MAX_SPEED_SCALE:g} (1 = the move as planned), got {speed!r}"
        )
    return float(speed)


class TimeScaled(Trajectory):
    """``trajectory`` run ``speed`` times as fast: ``q(t) = q_0(speed t)``.

    The same path in joint space: velocities times ``speed``, accelerations times ``speed^2``,
    the duration divided by ``speed`` (so the motion torque ``H a + C v`` scales by ``speed^2``).

    Args:
        trajectory: the move as planned.
        speed: the scale, > 0 (< 1 slower, > 1 faster).
    """

    def __init__(self, trajectory: Trajectory, speed: float) -> None:
        self.speed = check_speed_scale(speed)
        super().__init__(trajectory.start, trajectory.goal)
        self.original = trajectory

    @property
    def duration(self) -> float:
        """The original duration divided by the speed [s]."""
        return self.original.duration / self.speed

    def sample(self, t: float) -> Reference:
        """The reference at time ``t`` [s]."""
        ref = self.original.sample(_time(t) * self.speed)
        return Reference(ref.q, ref.v * self.speed, ref.a * self.speed**2)

    def sample_many(self, times) -> Reference:
        """The reference at each of ``times`` [s]."""
        ref = self.original.sample_many(_times(times) * self.speed)
        return Reference(ref.q, ref.v * self.speed, ref.a * self.speed**2)
