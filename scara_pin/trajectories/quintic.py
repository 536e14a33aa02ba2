"""Minimum-jerk (quintic) point-to-point profile: zero velocity and acceleration at both ends."""

from __future__ import annotations

import math

import numpy as np

from .base import PointToPoint

__all__ = ["Quintic"]

_PEAK_VELOCITY = 1.875  # max ds/dtau of 10 t^3 - 15 t^4 + 6 t^5
_PEAK_ACCELERATION = 10.0 / math.sqrt(3.0)  # max d2s/dtau2 (5.7735)


class Quintic(PointToPoint):
    """Minimum-jerk profile ``s = 10 u^3 - 15 u^4 + 6 u^5``, ``u = t / T``, for every joint.

    Arguments as for :class:`~scara_pin.trajectories.base.PointToPoint`.
    """

    def _joint_durations(self, distance):
        return np.maximum(
            _PEAK_VELOCITY * distance / self.max_velocity, np.sqrt(_PEAK_ACCELERATION * distance / self.acceleration)
        )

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
