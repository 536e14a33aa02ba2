"""Synchronised linear segment with parabolic blends (trapezoidal velocity), eq. (24)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .base import PointToPoint

if TYPE_CHECKING:
    from ..robot import Robot

__all__ = ["LSPB"]


class LSPB(PointToPoint):
    """Multi-joint LSPB: accelerate, cruise, decelerate; all joints arrive together.

    Each joint alone would take ``D/v + v/a`` (trapezoid) or ``2 sqrt(D/a)`` when its cruise
    velocity cannot be reached (triangle). All joints share the slowest joint's time (or a
    longer ``duration``); every joint keeps its acceleration and lowers its cruise velocity to
    ``v_c = (a T - sqrt(a^2 T^2 - 4 a D)) / 2`` so that it arrives on time.

    Arguments as for :class:`~scara_pin.trajectories.base.PointToPoint` (``max_velocity`` is the
    cruise limit, ``acceleration`` the blend acceleration).
    """

    def __init__(
        self, start, goal, max_velocity, acceleration, *, duration: float | None = None, robot: Robot | None = None
    ):
        super().__init__(start, goal, max_velocity, acceleration, duration=duration, robot=robot)
        a, distance = self.acceleration, self._distance
        T = self._duration
        discriminant = np.maximum(a**2 * T**2 - 4.0 * a * distance, 0.0)
        self.cruise_velocity = (a * T - np.sqrt(discriminant)) / 2.0
        self.blend_time = self.cruise_velocity / a
        self._a, self._vc = self.acceleration.tolist(), self.cruise_velocity.tolist()
        self._tb, self._d = self.blend_time.tolist(), distance.tolist()
        self._scale = [1.0 / d if d > 0 else 0.0 for d in self._d]

    def _joint_durations(self, distance):
        v, a = self.max_velocity, self.acceleration
        return np.where(distance >= v**2 / a, distance / v + v / a, 2.0 * np.sqrt(distance / a))

    def _path_at(self, t):
        # The operations of _path, in its order, on Python floats: sample() gives sample_many()'s bits.
        T = self._duration
        s, ds, dds = [], [], []
        for a, vc, tb, d, scale in zip(self._a, self._vc, self._tb, self._d, self._scale, strict=True):
            if d == 0.0:
                values = (0.0, 0.0, 0.0)
            elif t < tb:
                values = (0.5 * a * (t * t) * scale, a * t * scale, a * scale)
            elif t > T - tb:
                r = T - t
                values = ((d - 0.5 * a * (r * r)) * scale, a * r * scale, -a * scale)
            else:
                values = ((0.5 * a * (tb * tb) + vc * (t - tb)) * scale, vc * scale, 0.0)
            s.append(values[0])
            ds.append(values[1])
            dds.append(values[2])
        return s, ds, dds

    def _path(self, tau):
        T, a = self._duration, self.acceleration
        vc, tb = self.cruise_velocity, self.blend_time
        scale = np.where(self._distance > 0, 1.0 / np.where(self._distance > 0, self._distance, 1.0), 0.0)
        t = tau[:, None]
        accelerating = t < tb
        decelerating = t > T - tb
        distance = np.where(
            accelerating,
            0.5 * a * (t * t),
            np.where(decelerating, self._distance - 0.5 * a * ((T - t) * (T - t)), 0.5 * a * (tb * tb) + vc * (t - tb)),
        )
        velocity = np.where(accelerating, a * t, np.where(decelerating, a * (T - t), vc))
        acceleration = np.where(accelerating, a, np.where(decelerating, -a, 0.0))
        acceleration = np.where(self._distance > 0, acceleration, 0.0)
        return distance * scale, velocity * scale, acceleration * scale
