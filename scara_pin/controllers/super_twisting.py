"""Super-twisting (second-order sliding mode) control on the paper's surface, discretised implicitly.

On the paper's surface ``sigma = k1 e + k2 e'`` the torque ``u = G(q) + w`` with the
super-twisting law (Levant 1993; gains after Moreno and Osorio, IEEE TAC 2012)

    w = -alpha sqrt(|sigma| / b) sgn(sigma) + z,    z' = -beta sgn(sigma),

is continuous (the discontinuity is integrated into ``z``) and drives ``sigma`` and ``sigma'`` to
zero in finite time against a disturbance torque whose rate is bounded by ``L``, with
``alpha = 1.5 sqrt(L)``, ``beta = 1.1 L``. ``b = k2 (H^-1)_ii`` is how the joint's torque moves its
sigma, so ``sigma / b`` is in the units of a torque impulse and the gains in those of the torque.

Explicit Euler of this law chatters at a 1 ms hold. The implicit discretisation of Brogliato,
Polyakov and Efimov (IEEE TAC 2020) evaluates the set-valued sign at the next tick's sigma,
predicted with the model over the tick as for :mod:`scara_pin.controllers.implicit`
(``sigma+ = sigma_free + g w``, ``g = (k1 T + k2) T (H^-1)_ii``, per joint): with ``x = sqrt(|sigma+|)``
it is a quadratic with one admissible root, or ``sigma+ = 0`` exactly (the sliding case)
when ``|-sigma_free / g - z| <= T beta``. Then ``z`` is updated with the same sign.

Anti-windup under effort limits: ``|z|`` stays within the effort room (``effort - |G|``), and ``z``
does not integrate further into a side where the whole command is at the limit.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ..errors import InvalidArgument
from ..robot import Robot, is_real_number
from ..trajectories import Reference
from .base import Controller, Gain

__all__ = ["SuperTwistingController"]


class SuperTwistingController(Controller):
    """Super-twisting on the paper's surface, implicit discretisation, gravity cancelled.

    Args:
        robot: the controller's model.
        k1, k2: the surface, as for :class:`~scara_pin.controllers.SlidingModeController`.
        alpha: proportional (square-root) gain, > 0 [N m / sqrt(N m s)].
        beta: integral gain, > 0 [N m / s].
        gravity_compensation: add ``G(q)``.
        control_period: ``T`` [s].
    """

    name = "sta"
    gains = (
        Gain("k1", "k1", "position weight of sigma, > 0"),
        Gain("k2", "k2", "velocity weight of sigma, > 0"),
        Gain("alpha", "alpha", "sta: square-root gain, > 0"),
        Gain("beta", "beta", "sta: integral gain, > 0 [N m/s]"),
        Gain("gravity_compensation", "gravity-compensation", "add G(q) by RNEA", flag=True),
    )

    def __init__(
        self,
        robot: Robot,
        *,
        k1,
        k2,
        alpha,
        beta,
        gravity_compensation: bool = True,
        control_period: float = 1e-3,
    ) -> None:
        super().__init__(robot)
        self.k1 = self._gain("k1", k1)
        self.k2 = self._gain("k2", k2)
        self.alpha = self._gain("alpha", alpha)
        self.beta = self._gain("beta", beta)
        if not isinstance(gravity_compensation, (bool, np.bool_)):
            raise InvalidArgument(f"gravity_compensation must be true or false, got {gravity_compensation!r}")
        self.gravity_compensation = bool(gravity_compensation)
        if not (is_real_number(control_period) and 0 < control_period < math.inf):
            raise InvalidArgument(f"control_period must be a finite number > 0 [s], got {control_period!r}")
        self.control_period = float(control_period)
        self._c = self.k1 * self.control_period + self.k2
        self._lower = np.tril_indices(robot.nv, -1)
        self.reset()

    def reset(self) -> None:
        """Zero the integral state ``z``; forget sigma, torque and saturation."""
        super().reset()
        self._z = np.zeros(self.robot.nv)
        self._sigma = np.zeros(self.robot.nv)

    @property
    def sigma(self) -> np.ndarray:
        """``sigma = k1 e + k2 e'`` at the last call (a copy)."""
        return self._sigma.copy()

    @property
    def integral(self) -> np.ndarray:
        """The integral term ``z`` [N m or N] (a copy)."""
        return self._z.copy()

    def _control(self, t, q, v, ref: Reference):
        model, data, period = self.robot.model, self.data, self.control_period
        error = q - ref.q if self._plain_error else self.robot.position_error(q, ref.q)
        self._sigma = self.k1 * error + self.k2 * (v - ref.v)
        inverse = pin.computeMinverse(model, data, q).copy()
        inverse[self._lower] = inverse.T[self._lower]  # Pinocchio fills the upper triangle
        model_gravity = pin.computeGeneralizedGravity(model, data, q)
        gravity = model_gravity if self.gravity_compensation else np.zeros(v.size)
        coriolis = pin.nonLinearEffects(model, data, q, v) - model_gravity
        free_velocity_error = v - period * (inverse @ coriolis) - ref.v - period * ref.a
        sigma_free = self.k1 * error + self._c * free_velocity_error
        mobility = np.diag(inverse)
        g = self._c * period * mobility
        alpha = self.alpha / np.sqrt(self.k2 * mobility)  # alpha sqrt(|sigma| / b), b = k2 (H^-1)_ii
        step = period * self.beta
        z = self._z
        w = -sigma_free / g  # the sliding case: sigma+ = 0
        sliding = np.abs(w - z) <= step
        positive = ~sliding & (sigma_free + g * (z - step) > 0)
        negative = ~sliding & ~positive
        sign = np.where(positive, 1.0, np.where(negative, -1.0, 0.0))
        r = sigma_free + g * (z - sign * step)
        root = np.sqrt(np.maximum((g * alpha) ** 2 + 4.0 * np.abs(r), 0.0))
        x = np.where(sliding, 0.0, 0.5 * (root - g * alpha))
        z_next = np.where(sliding, w, z - step * sign)
        w = np.where(sliding, w, z_next - alpha * x * sign)
        room = np.maximum(self._limit - np.abs(gravity), 0.0)
        # Anti-windup: z stays inside the effort room, and does not wind further into a saturated side.
        pushing_out = (np.abs(w) >= room) & (np.sign(z_next - z) == np.sign(w))
        self._z = np.clip(np.where(pushing_out, z, z_next), -room, room)
        return w + gravity
