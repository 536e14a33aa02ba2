"""Computed-torque (inverse-dynamics) control: exact linearisation with the controller's model."""

from __future__ import annotations

from ..robot import Robot
from ..trajectories import Reference
from .base import Controller
from .pd import _KD, _KP

__all__ = ["ComputedTorqueController"]


class ComputedTorqueController(Controller):
    """``u = H(q) (a_d - Kd e' - Kp e) + C(q, v) v + G(q) + f(v_d)``, one RNEA call.

    With an exact model each joint's error obeys ``e'' + Kd e' + Kp e = 0``; the paper's
    criticism is that the model is never exact. Gains are in acceleration units. ``f`` is the
    model's joint friction at the desired velocity (:meth:`~scara_pin.robot.Friction.feedforward`;
    zero on the nominal URDF model).

    Args:
        robot: the controller's model.
        kp: [1/s^2], > 0.
        kd: [1/s], >= 0.
    """

    name = "ct"
    gains = (_KP, _KD)

    def __init__(self, robot: Robot, *, kp, kd) -> None:
        super().__init__(robot)
        self.kp = self._gain("kp", kp)
        self.kd = self._gain("kd", kd)

    def _control(self, t, q, v, ref: Reference):
        robot = self.robot
        error = q - ref.q if self._plain_error else robot.position_error(q, ref.q)
        command = ref.a - self.kd * (v - ref.v) - self.kp * error
        return self._add_friction_feedforward(self._dynamics.rnea(q, v, command), ref)
