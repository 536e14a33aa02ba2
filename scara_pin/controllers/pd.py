"""Proportional-derivative control, with and without gravity compensation."""

from __future__ import annotations

from ..robot import Robot
from ..trajectories import Reference
from .base import Controller, Gain

__all__ = ["PDController", "PDGravityController"]

_KP = Gain("kp", "kp", "proportional gain, > 0 [N m/rad or N/m; 1/s^2 for ct]")
_KD = Gain("kd", "kd", "derivative gain, >= 0 [N m s/rad or N s/m; 1/s for ct]", allow_zero=True)


class PDController(Controller):
    """``u = -Kp e - Kd e'`` with ``e = actual - desired``.

    Args:
        robot: the controller's model.
        kp: proportional gain, scalar or per joint, > 0 [N m/rad or N/m].
        kd: derivative gain, scalar or per joint, >= 0 [N m s/rad or N s/m].
    """

    name = "pd"
    gains = (_KP, _KD)

    def __init__(self, robot: Robot, *, kp, kd) -> None:
        super().__init__(robot)
        self.kp = self._gain("kp", kp)
        self.kd = self._gain("kd", kd)

    def _control(self, t, q, v, ref: Reference):
        error = q - ref.q if self._plain_error else self.robot.position_error(q, ref.q)
        return -self.kp * error - self.kd * (v - ref.v)


class PDGravityController(PDController):
    """PD plus gravity compensation: ``u = -Kp e - Kd e' + G(q)`` (G by RNEA)."""

    name = "pdg"

    def _control(self, t, q, v, ref: Reference):
        return super()._control(t, q, v, ref) + self._dynamics.gravity(q)
