"""Synchronised linear segment with parabolic blends (trapezoidal velocity), eq. (24)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InvalidReference
from .base import PointToPoint, _per_joint

if TYPE_CHECKING:
    from ..robot import Robot

__all__ = ["LSPB"]


class LSPB(PointToPoint):
    """Multi-joint LSPB: accelerate, cruise, decelerate; all joints arrive together.

    Each joint alone would take ``D/v + v/a`` (trapezoid) or ``2 sqrt(D/a)`` when its cruise
    velocity cannot be reached (triangle). All joints share the slowest joint's time (or a
    longer ``duration``); every joint keeps its acceleration and lowers its cruise velocity to
    ``v_c = (a T - sqrt(a^2 T^2 - 4 a D)) / 2`` so that it arrives on time.

    Args:
        start: start joint coordinates, size n [rad or m].
        goal: goal joint coordinates, size n.
        max_velocity: cruise velocity limit, scalar or per joint [rad/s or m/s], > 0.
        acceleration: blend acceleration, scalar or per joint [rad/s^2 or m/s^2], > 0.
        duration: optional longer duration [s]; shorter than the minimum is an error.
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
        v, a = self.max_velocity, self.acceleration
        trapezoid = distance >= v**2 / a
        alone = np.where(trapezoid, distance / v + v / a, 2.0 * np.sqrt(distance / a))
        self.minimum_duration = float(alone.max())
        if duration is None:
            duration = self.minimum_duration
        elif not (math.isfinite(duration) and duration >= self.minimum_duration * (1 - 1e-12)):
            raise InvalidReference(
                f"duration {duration} s is shorter than the {self.minimum_duration:.6g} s these limits allow"
            )
        self._duration = max(float(duration), 1e-12)
        T = self._duration
        discriminant = np.maximum(a**2 * T**2 - 4.0 * a * distance, 0.0)
        self.cruise_velocity = (a * T - np.sqrt(discriminant)) / 2.0
        self.blend_time = self.cruise_velocity / a
        self._distance = distance
        self._a, self._vc = self.acceleration.tolist(), self.cruise_velocity.tolist()
        self._tb, self._d = self.blend_time.tolist(), distance.tolist()

    @property
    def duration(self) -> float:
        """Time from start to goal [s]."""
        return self._duration

    def _path_at(self, t):
        T = self._duration
        s, ds, dds = [], [], []
        for a, vc, tb, d in zip(self._a, self._vc, self._tb, self._d, strict=True):
            if d == 0.0:
                s.append(0.0), ds.append(0.0), dds.append(0.0)
            elif t < tb:
                s.append(0.5 * a * t * t / d), ds.append(a * t / d), dds.append(a / d)
            elif t > T - tb:
                r = T - t
                s.append(1.0 - 0.5 * a * r * r / d), ds.append(a * r / d), dds.append(-a / d)
            else:
                s.append((0.5 * a * tb * tb + vc * (t - tb)) / d), ds.append(vc / d), dds.append(0.0)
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
            0.5 * a * t**2,
            np.where(decelerating, self._distance - 0.5 * a * (T - t) ** 2, 0.5 * a * tb**2 + vc * (t - tb)),
        )
        velocity = np.where(accelerating, a * t, np.where(decelerating, a * (T - t), vc))
        acceleration = np.where(accelerating, a, np.where(decelerating, -a, 0.0))
        acceleration = np.where(self._distance > 0, acceleration, 0.0)
        return distance * scale, velocity * scale, acceleration * scale
