"""Minimum-jerk (quintic) point-to-point profile: zero velocity and acceleration at both ends."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InvalidReference
from .base import PointToPoint, _per_joint

if TYPE_CHECKING:
    from ..robot import Robot

__all__ = ["Quintic"]

_PEAK_VELOCITY = 1.875  # max ds/dtau of 10 t^3 - 15 t^4 + 6 t^5
_PEAK_ACCELERATION = 10.0 / math.sqrt(3.0)  # max d2s/dtau2 (5.7735)


class Quintic(PointToPoint):
    """Minimum-jerk profile ``s = 10 u^3 - 15 u^4 + 6 u^5``, ``u = t / T``, for every joint.

    The duration is the shortest that keeps every joint within ``max_velocity`` and
    ``acceleration`` (or a longer ``duration`` if given).

    Args:
        start: start joint coordinates, size n.
        goal: goal joint coordinates, size n.
        max_velocity: velocity limit, scalar or per joint, > 0.
        acceleration: acceleration limit, scalar or per joint, > 0.
        duration: optional longer duration [s].
        robot: if given, start and goal must be inside its limits.
    """

    def __init__(
        self, start, goal, max_velocity, acceleration, *, duration: float | None = None, robot: Robot | None = None
    ):
        super().__init__(start, goal, robot)
        n = self.nv
        self.max_velocity = _per_joint("max_velocity", max_velocity, n, positive=True)
        self.acceleration = _per_joint("acceleration", acceleration, n, positive=True)
        distance = np.abs(self.goal - self.start)
        need = np.maximum(
            _PEAK_VELOCITY * distance / self.max_velocity, np.sqrt(_PEAK_ACCELERATION * distance / self.acceleration)
        )
        self.minimum_duration = float(need.max())
        if duration is None:
            duration = self.minimum_duration
        elif not (math.isfinite(duration) and duration >= self.minimum_duration * (1 - 1e-12)):
            raise InvalidReference(
                f"duration {duration} s is shorter than the {self.minimum_duration:.6g} s these limits allow"
            )
        self._duration = max(float(duration), 1e-12)

    @property
    def duration(self) -> float:
        """Time from start to goal [s]."""
        return self._duration

    def _path_at(self, t):
        T = self._duration
        u = t / T
        s = u**3 * (10 - 15 * u + 6 * u * u)
        ds = 30 * u * u * (1 - u) ** 2 / T
        dds = 60 * u * (1 - u) * (1 - 2 * u) / (T * T)
        n = self.nv
        return [s] * n, [ds] * n, [dds] * n

    def _path(self, tau):
        T = self._duration
        u = (tau / T)[:, None] * np.ones(self.nv)
        s = u**3 * (10 - 15 * u + 6 * u**2)
        ds = 30 * u**2 * (1 - u) ** 2 / T
        dds = 60 * u * (1 - u) * (1 - 2 * u) / T**2
        return s, ds, dds
