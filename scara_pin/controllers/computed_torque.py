"""Computed-torque (inverse-dynamics) control: exact linearisation with the controller's model."""

from __future__ import annotations

import pinocchio as pin

from ..robot import Robot
from ..trajectories import Reference
from .base import Controller, per_joint_gain

__all__ = ["ComputedTorqueController"]


class ComputedTorqueController(Controller):
    """``u = H(q) (a_d - Kd e' - Kp e) + C(q, v) v + G(q)``, one RNEA call.

    With an exact model each joint's error obeys ``e'' + Kd e' + Kp e = 0``; the paper's
    criticism is that the model is never exact. Gains are in acceleration units.

    Args:
        robot: the controller's model.
        kp: [1/s^2], > 0. kd: [1/s], >= 0.
    """

    name = "ct"

    def __init__(self, robot: Robot, *, kp, kd) -> None:
        super().__init__(robot)
        self.kp = per_joint_gain("kp", kp, robot.nv)
        self.kd = per_joint_gain("kd", kd, robot.nv, allow_zero=True)

    def _control(self, t, q, v, ref: Reference):
        robot = self.robot
        command = ref.a - self.kd * (v - ref.v) - self.kp * robot.position_error(q, ref.q)
        return pin.rnea(robot.model, robot.data, q, v, command)

    def parameters(self):
        """Gains, as plain lists."""
        return {"name": self.name, "kp": self.kp.tolist(), "kd": self.kd.tolist()}
