"""Proportional-derivative control, with and without gravity compensation."""

from __future__ import annotations

import pinocchio as pin

from ..robot import Robot
from ..trajectories import Reference
from .base import Controller, per_joint_gain

__all__ = ["PDController", "PDGravityController"]


class PDController(Controller):
    """``u = -Kp e - Kd e'`` with ``e = actual - desired``.

    Args:
        robot: the controller's model.
        kp: proportional gain, scalar or per joint, > 0 [N m/rad or N/m].
        kd: derivative gain, scalar or per joint, >= 0 [N m s/rad or N s/m].
    """

    name = "pd"

    def __init__(self, robot: Robot, *, kp, kd) -> None:
        super().__init__(robot)
        self.kp = per_joint_gain("kp", kp, robot.nv)
        self.kd = per_joint_gain("kd", kd, robot.nv, allow_zero=True)

    def _control(self, t, q, v, ref: Reference):
        return -self.kp * self.robot.position_error(q, ref.q) - self.kd * (v - ref.v)

    def parameters(self):
        """Gains, as plain lists."""
        return {"name": self.name, "kp": self.kp.tolist(), "kd": self.kd.tolist()}


class PDGravityController(PDController):
    """PD plus gravity compensation: ``u = -Kp e - Kd e' + G(q)`` (G by RNEA)."""

    name = "pdg"

    def _control(self, t, q, v, ref: Reference):
        robot = self.robot
        return super()._control(t, q, v, ref) + pin.computeGeneralizedGravity(robot.model, robot.data, q)
