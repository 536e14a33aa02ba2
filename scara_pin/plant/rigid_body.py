"""The rigid-body plant: a Pinocchio model integrated over one fixed step under a held torque.

Two integrators:

* :attr:`Integrator.RK4`: classical fourth-order Runge-Kutta on ``(q, v)`` with ABA for the
  acceleration; configurations of continuous joints are advanced on their manifold by
  :func:`pinocchio.integrate`. The torque is held over the step (zero-order hold), so the
  right-hand side is smooth inside it and RK4 keeps its order.
  With viscous friction, :meth:`RigidBodyPlant.step_damped` is the same four stages with the
  stiff linear term ``-H^-1 B v`` integrated exactly (integrating factor): second order on a
  coupled arm (an error ratio of 4.0 per halved step, measured), stable at any ``b h / H``.
* :attr:`Integrator.SEMI_IMPLICIT_EULER`: ``v+ = v + h a(q, v)``, ``q+ = q + h v+`` (first
  order, symplectic for the unforced plant).
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..dynamics import Dynamics
from ..errors import InvalidArgument
from ..robot import Requirement, Robot

if TYPE_CHECKING:
    from .effects import ViscousFlow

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
    """One robot's rigid-body dynamics, or a batch's in lockstep, stepped with a fixed-step integrator.

    The step's arithmetic is elementwise numpy on ``(nq,)``/``(nv,)`` states or on ``(batch, nq)``/
    ``(batch, nv)`` ones alike; only the model calls differ (:class:`~scara_pin.dynamics.Dynamics`),
    so a batch member is stepped by exactly the operations of its run alone.

    Args:
        robot: the simulated arm, or a sequence of arms of one kinematic structure (a batch).
        integrator: :class:`Integrator` or its name.
    """

    def __init__(self, robot: Robot | Sequence[Robot], integrator: Integrator | str = Integrator.RK4) -> None:
        robots = [robot] if isinstance(robot, Robot) else list(robot)
        for member in robots:
            member.check_complete((Requirement.DYNAMICS,))
        self.robot = robots[0]
        self.integrator = Integrator.parse(integrator)
        self.model = self.robot.model
        self.dynamics = Dynamics(self.model) if isinstance(robot, Robot) else Dynamics([r.model for r in robots])
        self._acceleration = self.dynamics.aba
        self._continuous = self.robot.has_continuous
        self._integrate = self.dynamics.integrate
        self._steps: dict[float, tuple[np.ndarray, ...]] = {}
        self.step = self._rk4 if self.integrator is Integrator.RK4 else self._euler

    def acceleration(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Joint acceleration under ``tau``, by ABA."""
        return self._acceleration(q, v, tau)

    def integrate(self, q: np.ndarray, velocity: np.ndarray, h: float) -> np.ndarray:
        """The configuration reached from ``q`` at ``velocity`` over ``h`` [s] (continuous joints on their circle)."""
        if self._continuous:
            return self._integrate(q, velocity * h)
        return q + h * velocity

    def _step_constants(self, h: float) -> tuple[np.ndarray, ...]:
        """``h/2, h, h/6, 2`` as arrays of nv.

        numpy multiplies two arrays ~35 % faster than a Python float and an array, and the
        products are the same doubles.
        """
        constants = self._steps.get(h)
        if constants is None:
            nv = self.robot.nv
            constants = self._steps[h] = tuple(np.full(nv, c) for c in (0.5 * h, h, h / 6.0, 2.0))
        return constants

    def _rk4(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
        """One classical RK4 step of length ``step`` [s] under the held torque ``tau``."""
        aba = self._acceleration
        half, h, sixth, two = self._step_constants(step)
        a1 = aba(q, v, tau)
        v2 = v + half * a1
        if self._continuous:
            integrate = self._integrate
            a2 = aba(integrate(q, v * half), v2, tau)
            v3 = v + half * a2
            a3 = aba(integrate(q, v2 * half), v3, tau)
            v4 = v + h * a3
            a4 = aba(integrate(q, v3 * h), v4, tau)
            q_next = integrate(q, (v + two * (v2 + v3) + v4) * sixth)
        else:
            a2 = aba(q + half * v, v2, tau)
            v3 = v + half * a2
            a3 = aba(q + half * v2, v3, tau)
            v4 = v + h * a3
            a4 = aba(q + h * v3, v4, tau)
            q_next = q + (v + two * (v2 + v3) + v4) * sixth
        return q_next, v + (a1 + two * (a2 + a3) + a4) * sixth

    def step_damped(
        self,
        q: np.ndarray,
        v: np.ndarray,
        tau: np.ndarray,
        step: float,
        viscous: np.ndarray,
        flow: ViscousFlow,
    ) -> tuple[np.ndarray, np.ndarray]:
        """One RK4 step with viscous friction ``B = diag(viscous)``: an integrating-factor RK4.

        ``v' = a(q, v) - A(q) v`` (``a`` frictionless, ``A = H^-1 B``) is split at the step's
        start into the stiff linear part ``-A0 v`` (``A0`` at ``q``, integrated exactly by
        ``flow``, :class:`~scara_pin.plant.effects.ViscousFlow`) and the rest,
        ``N(q, v) = a(q, v) - A(q) v + A0 v`` (ABA under ``tau - B v``, plus ``A0 v``), taken at
        four stages as in :meth:`_rk4`. A stage's velocity is the flow from ``v`` under the
        previous stage's ``N`` held (``e^(-A0 t) v + t phi1(A0 t) N``), and the end velocity is the
        flow under RK4's mean of the four; positions take RK4's mean of the stage velocities.
        Without friction this is :meth:`_rk4`; on a single joint under a held torque ``N`` is
        constant and the velocity exact for any ``b h / H``, so a stiff viscous term cannot make
        it unstable. On a coupled arm, stepping the frictionless body first and damping it after
        left an error of first order in ``h`` (an apparent 0.7 % of the SCARA's
        ``armature[joint2]`` at 1 ms); this one is second order (the stage velocities take
        ``phi1``, not Lawson's ``e^(-A0 t/2)`` weights, which lose stability's damping of a stiff
        forced joint: with ``e^(-A0 h) = 0`` Lawson's end velocity is ``h N / 6``, not ``~0``).
        """
        aba = self._acceleration
        half, h, sixth, two = self._step_constants(step)
        half_flow, full_flow, rate = flow.half, flow.full, flow.rate

        def stage(q_stage: np.ndarray, v_stage: np.ndarray) -> np.ndarray:
            return aba(q_stage, v_stage, tau - viscous * v_stage) + rate(v_stage)

        a1 = stage(q, v)
        v2 = half_flow(v, a1)
        if self._continuous:
            integrate = self._integrate
            a2 = stage(integrate(q, v * half), v2)
            v3 = half_flow(v, a2)
            a3 = stage(integrate(q, v2 * half), v3)
            v4 = full_flow(v, a3)
            a4 = stage(integrate(q, v3 * h), v4)
            q_next = integrate(q, (v + two * (v2 + v3) + v4) * sixth)
        else:
            a2 = stage(q + half * v, v2)
            v3 = half_flow(v, a2)
            a3 = stage(q + half * v2, v3)
            v4 = full_flow(v, a3)
            a4 = stage(q + h * v3, v4)
            q_next = q + (v + two * (v2 + v3) + v4) * sixth
        return q_next, full_flow(v, (a1 + two * (a2 + a3) + a4) / 6.0)

    def _euler(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
        """One semi-implicit Euler step of length ``h`` [s]."""
        v_next = v + h * self._acceleration(q, v, tau)
        return self.integrate(q, v_next, h), v_next
