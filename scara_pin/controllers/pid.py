"""PID control with anti-windup (conditional integration and a bounded integrator)."""

from __future__ import annotations

import math

import numpy as np

from ..robot import Robot
from ..trajectories import Reference
from .base import Controller, Gain
from .pd import _KD, _KP

__all__ = ["PIDController"]


class PIDController(Controller):
    """``u = -Kp e - Ki integral(e) - Kd e'``.

    Anti-windup: the integral stops growing on a joint whose last command was saturated in
    the direction the error pushes it, and ``|Ki integral(e)|`` never exceeds the effort limit.
    The integration step is the time since the previous call (rectangle rule on the current
    error; none on the first call, nor when time does not advance).

    Args:
        robot: the controller's model.
        kp: proportional gain, > 0.
        ki: integral gain, >= 0.
        kd: derivative gain, >= 0.
    """

    name = "pid"
    gains = (_KP, Gain("ki", "ki", "integral gain, >= 0 [N m/(rad s) or N/(m s)]", allow_zero=True), _KD)

    def __init__(self, robot: Robot, *, kp, ki, kd) -> None:
        super().__init__(robot)
        self.kp = self._gain("kp", kp)
        self.ki = self._gain("ki", ki)
        self.kd = self._gain("kd", kd)
        safe_ki = np.where(self.ki > 0, self.ki, 1.0)
        self._integral_bound = np.where(self.ki > 0, self._limit / safe_ki, 0.0)
        self.reset()

    def reset(self, batch: int | None = None) -> None:
        """Zero the integrator, forget the previous time, torque and saturation (``batch``: see base)."""
        super().reset(batch)
        self._integral = self._zeros()
        self._last_t: float | None = None

    @property
    def integral(self) -> np.ndarray:
        """The integrated position error [rad s or m s] (a copy)."""
        return self._integral.copy()

    @property
    def integral_bound(self) -> np.ndarray:
        """The largest ``|integral|`` per joint: ``effort_limit / ki`` (0 where ``ki = 0``)."""
        return self._integral_bound.copy()

    def _control(self, t, q, v, ref: Reference):
        if not math.isfinite(t):
            from ..errors import InvalidState

            raise InvalidState(f"time must be finite, got {t!r}")
        error = q - ref.q if self._plain_error else self.robot.position_error(q, ref.q)
        if self._last_t is not None and t > self._last_t:
            # Winding further into a saturated side is what windup is: skip those joints.
            pushing = np.sign(-self.ki * error) == np.sign(self._last_tau)
            frozen = self.saturated & pushing
            step = np.where(frozen, 0.0, error * (t - self._last_t))
            self._integral = np.clip(self._integral + step, -self._integral_bound, self._integral_bound)
        self._last_t = t
        return -self.kp * error - self.ki * self._integral - self.kd * (v - ref.v)
