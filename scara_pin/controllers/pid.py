"""PID control with anti-windup (conditional integration and a bounded integrator)."""

from __future__ import annotations

import numpy as np

from ..robot import Robot
from ..trajectories import Reference
from .base import Controller, per_joint_gain

__all__ = ["PIDController"]


class PIDController(Controller):
    """``u = -Kp e - Ki integral(e) - Kd e'``.

    Anti-windup: the integral stops growing on a joint whose last command was saturated in
    the direction the error pushes it, and ``|Ki integral(e)|`` never exceeds the effort limit.
    The integration step is the time since the previous call (none on the first call).

    Args:
        robot: the controller's model.
        kp: proportional gain, > 0. ki: integral gain, >= 0. kd: derivative gain, >= 0.
    """

    name = "pid"

    def __init__(self, robot: Robot, *, kp, ki, kd) -> None:
        super().__init__(robot)
        nv = robot.nv
        self.kp = per_joint_gain("kp", kp, nv)
        self.ki = per_joint_gain("ki", ki, nv, allow_zero=True)
        self.kd = per_joint_gain("kd", kd, nv, allow_zero=True)
        safe_ki = np.where(self.ki > 0, self.ki, 1.0)
        self._integral_bound = np.where(self.ki > 0, self._limit / safe_ki, 0.0)
        self.reset()

    def reset(self) -> None:
        """Zero the integrator and forget the previous time."""
        self._integral = np.zeros(self.robot.nv)
        self._last_t: float | None = None
        self._last_tau = np.zeros(self.robot.nv)

    @property
    def integral(self) -> np.ndarray:
        """The integrated position error [rad s or m s] (a copy)."""
        return self._integral.copy()

    def _control(self, t, q, v, ref: Reference):
        error = self.robot.position_error(q, ref.q)
        if self._last_t is not None and t > self._last_t:
            # Winding further into a saturated side is what windup is: skip those joints.
            pushing = np.sign(-self.ki * error) == np.sign(self._last_tau)
            frozen = self.saturated & pushing
            step = np.where(frozen, 0.0, error * (t - self._last_t))
            self._integral = np.clip(self._integral + step, -self._integral_bound, self._integral_bound)
        self._last_t = t
        return -self.kp * error - self.ki * self._integral - self.kd * (v - ref.v)

    def parameters(self):
        """Gains, as plain lists."""
        return {"name": self.name, "kp": self.kp.tolist(), "ki": self.ki.tolist(), "kd": self.kd.tolist()}
