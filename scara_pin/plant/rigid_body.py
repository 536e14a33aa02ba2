"""The rigid-body plant: a Pinocchio model integrated over one fixed step under a held torque.

Two integrators:

* :attr:`Integrator.RK4`: classical fourth-order Runge-Kutta on ``(q, v)`` with ABA for the
  acceleration; configurations of continuous joints are advanced on their manifold by
  :func:`pinocchio.integrate`. The torque is held over the step (zero-order hold), so the
  right-hand side is smooth inside it and RK4 keeps its order.
* :attr:`Integrator.SEMI_IMPLICIT_EULER`: ``v+ = v + h a(q, v)``, ``q+ = q + h v+`` (first
  order, symplectic for the unforced plant).
"""

from __future__ import annotations

import enum

import numpy as np
import pinocchio as pin

from ..errors import InvalidArgument
from ..robot import Requirement, Robot

__all__ = ["Integrator", "RigidBodyPlant"]


class Integrator(enum.Enum):
    """Fixed-step plant integrators."""

    RK4 = "rk4"
    SEMI_IMPLICIT_EULER = "euler"

    @classmethod
    def parse(cls, value: Integrator | str) -> Integrator:
        """The integrator named ``value``.

        Raises:
            InvalidArgument: unknown name (the message lists the known ones).
        """
        try:
            return cls(value)
        except ValueError:
            raise InvalidArgument(f"unknown integrator {value!r}; known: {[i.value for i in cls]}") from None


class RigidBodyPlant:
    """One robot's rigid-body dynamics, stepped with a fixed-step integrator.

    Args:
        robot: the simulated arm (its own Pinocchio data is created here).
        integrator: :class:`Integrator` or its name.
    """

    def __init__(self, robot: Robot, integrator: Integrator | str = Integrator.RK4) -> None:
        robot.check_complete((Requirement.DYNAMICS,))
        self.robot = robot
        self.integrator = Integrator.parse(integrator)
        self.model = robot.model
        self.data = robot.model.createData()
        self.step = self._rk4 if self.integrator is Integrator.RK4 else self._euler

    def acceleration(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Joint acceleration under ``tau``, by ABA."""
        return pin.aba(self.model, self.data, q, v, tau)

    def _advance(self, q: np.ndarray, velocity: np.ndarray, h: float) -> np.ndarray:
        if self.robot.has_continuous:
            return pin.integrate(self.model, q, velocity * h)
        return q + h * velocity

    def _rk4(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
        """One classical RK4 step of length ``h`` [s] under the held torque ``tau``."""
        model, data, aba = self.model, self.data, pin.aba
        half = 0.5 * h
        a1 = aba(model, data, q, v, tau)
        v2 = v + half * a1
        if self.robot.has_continuous:
            integrate = pin.integrate
            a2 = aba(model, data, integrate(model, q, v * half), v2, tau)
            v3 = v + half * a2
            a3 = aba(model, data, integrate(model, q, v2 * half), v3, tau)
            v4 = v + h * a3
            a4 = aba(model, data, integrate(model, q, v3 * h), v4, tau)
            q_next = integrate(model, q, (v + 2.0 * (v2 + v3) + v4) * (h / 6.0))
        else:
            a2 = aba(model, data, q + half * v, v2, tau)
            v3 = v + half * a2
            a3 = aba(model, data, q + half * v2, v3, tau)
            v4 = v + h * a3
            a4 = aba(model, data, q + h * v3, v4, tau)
            q_next = q + (v + 2.0 * (v2 + v3) + v4) * (h / 6.0)
        return q_next, v + (a1 + 2.0 * (a2 + a3) + a4) * (h / 6.0)

    def _euler(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
        """One semi-implicit Euler step of length ``h`` [s]."""
        v_next = v + h * pin.aba(self.model, self.data, q, v, tau)
        return self._advance(q, v_next, h), v_next
