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


def _scalar_step(sigma_free, g, alpha, step, z):
    """Per joint: ``(w, z+)`` with ``sigma+ = sigma_free + g w`` and the law at ``sigma+`` (module docstring)."""
    w = -sigma_free / g  # the sliding case: sigma+ = 0
    sliding = np.abs(w - z) <= step
    positive = ~sliding & (sigma_free + g * (z - step) > 0)
    sign = np.where(sliding, 0.0, np.where(positive, 1.0, -1.0))
    r = sigma_free + g * (z - sign * step)
    x = np.where(sliding, 0.0, 0.5 * (np.sqrt((g * alpha) ** 2 + 4.0 * np.abs(r)) - g * alpha))
    z_next = np.where(sliding, w, z - step * sign)
    return np.where(sliding, w, z_next - alpha * x * sign), z_next


def _coupled_step(stiffness, sigma_free, c, alpha, step, z):
    """The implicit step through the full ``H``: a strongly convex problem, solved by coordinate descent.

    With ``sigma+ = c y`` the inclusion becomes ``(H/T) y + phi(y) = (H/T)(sigma_free / c) + z``,
    ``phi_i(y) = (alpha_i sqrt(c_i |y|) + T beta_i) sgn(y)``: the optimality condition of
    ``1/2 y' (H/T) y - b' y + sum (2/3 alpha_i sqrt(c_i) |y_i|^(3/2) + T beta_i |y_i|)``, whose
    coordinate minimisers have a closed form (zero, or the root of a quadratic in ``sqrt|y_i|``).
    Coordinate descent decreases it monotonically and converges (Tseng 2001).
    """
    n = sigma_free.size
    b = stiffness @ (sigma_free / c) + z
    a = (alpha * np.sqrt(c)).tolist()
    tau, diagonal = step.tolist(), np.diag(stiffness).tolist()
    rows, target = stiffness.tolist(), b.tolist()
    y = [0.0] * n
    for _ in range(200):
        change = 0.0
        for i in range(n):
            row = rows[i]
            r = target[i] - sum(row[j] * y[j] for j in range(n) if j != i)
            if abs(r) <= tau[i]:
                new = 0.0
            else:
                d = diagonal[i]
                x = (-a[i] + math.sqrt(a[i] * a[i] + 4.0 * d * (abs(r) - tau[i]))) / (2.0 * d)
                new = math.copysign(x * x, r)
            change = max(change, abs(new - y[i]))
            y[i] = new
        if change <= 1e-15 * (1.0 + max(abs(v) for v in y)):
            break
    y_array = np.array(y)
    w = stiffness @ (y_array - sigma_free / c)
    z_next = np.where(y_array == 0.0, w, z - step * np.sign(y_array))
    return w, z_next


class SuperTwistingController(Controller):
    """Super-twisting on the paper's surface, implicit discretisation, gravity cancelled.

    Args:
        robot: the controller's model.
        k1, k2: the surface, as for :class:`~scara_pin.controllers.SlidingModeController`.
        alpha: proportional (square-root) gain, > 0 [N m / sqrt(N m s)].
        beta: integral gain, > 0 [N m / s].
        gravity_compensation: add ``G(q)``.
        control_period: ``T`` [s].
        coupled: solve the implicit step through the full ``H`` (:func:`_coupled_step`) instead of
            per joint with ``(H^-1)_ii``. Experimental, off by default: on UR5 it cuts the error 4x
            (6.3e-5 rad) and the torque variation 8x, but on Panda joints 1 and 3 (parallel at the
            default start) drift apart slowly and the run diverges.
    """

    name = "sta"
    gains = (
        Gain("k1", "k1", "position weight of sigma, > 0"),
        Gain("k2", "k2", "velocity weight of sigma, > 0"),
        Gain("alpha", "alpha", "sta: square-root gain, > 0"),
        Gain("beta", "beta", "sta: integral gain, > 0 [N m/s]"),
        Gain("gravity_compensation", "gravity-compensation", "add G(q) by RNEA", flag=True),
        Gain("coupled", "coupled", "sta: solve the implicit step through H (experimental)", flag=True),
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
        coupled: bool = False,
    ) -> None:
        super().__init__(robot)
        if not isinstance(coupled, (bool, np.bool_)):
            raise InvalidArgument(f"coupled must be true or false, got {coupled!r}")
        self.coupled = bool(coupled)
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
        alpha = self.alpha / np.sqrt(self.k2 * mobility)  # alpha sqrt(|sigma| / b), b = k2 (H^-1)_ii
        step = period * self.beta
        z = self._z
        if self.coupled and v.size > 1:
            inertia = pin.crba(model, data, q)
            inertia = np.triu(inertia) + np.triu(inertia, 1).T
            w, z_next = _coupled_step(inertia / period, sigma_free, self._c, alpha, step, z)
        else:
            w, z_next = _scalar_step(sigma_free, self._c * period * mobility, alpha, step, z)
        room = np.maximum(self._limit - np.abs(gravity), 0.0)
        # Anti-windup: z stays inside the effort room, and does not wind further into a saturated side.
        pushing_out = (np.abs(w) >= room) & (np.sign(z_next - z) == np.sign(w))
        self._z = np.clip(np.where(pushing_out, z, z_next), -room, room)
        return w + gravity
