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

    # Both paths make the same operations in the same order (products, no pow): sample() gives
    # sample_many()'s bits.
    def _path_at(self, t):
        T = self._duration
        u = t / T
        w = 1.0 - u
        s = u * u * u * (10.0 - 15.0 * u + 6.0 * (u * u))
        ds = 30.0 * (u * u) * (w * w) / T
        dds = 60.0 * u * w * (1.0 - 2.0 * u) / (T * T)
        n = self.nv
        return [s] * n, [ds] * n, [dds] * n

    def _path(self, tau):
        T = self._duration
        u = (tau / T)[:, None] * np.ones(self.nv)
        w = 1.0 - u
        s = u * u * u * (10.0 - 15.0 * u + 6.0 * (u * u))
        ds = 30.0 * (u * u) * (w * w) / T
        dds = 60.0 * u * w * (1.0 - 2.0 * u) / (T * T)
        return s, ds, dds
