"""Super-twisting (second-order sliding mode) on the paper's surface, decoupled through H, implicit.

On the paper's surface ``sigma = k1 e + k2 e'`` the torque is ``u = G(q) + H(q) nu``: the model's
inertia turns a per-joint acceleration command ``nu`` into torques, so that (with ``G`` cancelled
as in the paper) ``sigma' = k2 (nu - a_d) + k1 e' - k2 H^-1 C v`` joint by joint, whatever the
arm's coupling. Each joint's ``nu`` follows the super-twisting law (Levant 1993; gains after
Moreno and Osorio, IEEE TAC 2012)

    nu = -alpha sqrt(|sigma| / k2) sgn(sigma) + z,    z' = -beta sgn(sigma),

a continuous command (the discontinuity is integrated into ``z``) that drives ``sigma`` and
``sigma'`` to zero in finite time against an acceleration disturbance whose rate is bounded by
``L``, with ``alpha = 1.5 sqrt(L)``, ``beta = 1.1 L``.

Explicit Euler of this law chatters at a 1 ms hold. The implicit discretisation of Brogliato,
Polyakov and Efimov (IEEE TAC 2020) evaluates the set-valued sign at the next tick's sigma,
predicted with the model over the tick as for :mod:`scara_pin.controllers.implicit`: with
``u = G + H nu`` the prediction is exactly per joint, ``sigma+ = sigma_free + (k1 T + k2) T nu``,
and with ``x = sqrt(|sigma+|)`` each joint's step is a quadratic with one admissible root, or
exact sliding ``sigma+ = 0`` when ``|-sigma_free / g - z| <= T beta``. Then ``z`` is updated with
the same sign.

Anti-windup under effort limits: each joint's ``|z|`` stays within its effort room over its
inertia (``(effort - |G|) / H_ii``), and ``z`` does not integrate further into a side where the
joint's torque is at its limit.

Friction: ``z`` follows the command that makes the model's ``sigma+`` zero, so where the model
predicts sliding (``z <- nu``) a disturbance the model does not know is never integrated: a joint
that dry friction holds sits in the deadbeat spring ``H k1 / ((k1 T + k2) T)``, which on a light
joint is weak (SO-101's wrist roll 0.69 rad behind on the realistic plant). The law therefore carries
the conditional friction integral of :mod:`scara_pin.controllers.friction_integral` on the measured
sigma (not the one predicted through the delay, which is the model's view of a joint friction
holds); as for ``vs-implicit``, the delay
prediction keeps to the model's view (``G + H nu``).
"""

from __future__ import annotations

import numpy as np

from ..errors import InvalidArgument, InvalidGain
from ..robot import Robot
from ..trajectories import Reference
from .base import Controller, Gain, matrix_times
from .friction_integral import INTEGRAL_GAINS, WithFrictionIntegral

_MAX_SQUARE = 1e300
"""Largest ``(g alpha)^2`` the step takes: a double's range (1.8e308) with room for the ``4 |r|`` beside it."""

__all__ = ["SuperTwistingController"]


def _scalar_step(sigma_free, g, alpha, step, z):
    """Per joint: ``(nu, z+)`` with ``sigma+ = sigma_free + g nu`` and the law at ``sigma+`` (module doc)."""
    nu = -sigma_free / g  # the sliding case: sigma+ = 0
    sliding = np.abs(nu - z) <= step
    positive = ~sliding & (sigma_free + g * (z - step) > 0)
    sign = np.where(sliding, 0.0, np.where(positive, 1.0, -1.0))
    r = sigma_free + g * (z - sign * step)
    x = np.where(sliding, 0.0, 0.5 * (np.sqrt((g * alpha) ** 2 + 4.0 * np.abs(r)) - g * alpha))
    z_next = np.where(sliding, nu, z - step * sign)
    return np.where(sliding, nu, z_next - alpha * x * sign), z_next


class SuperTwistingController(WithFrictionIntegral, Controller):
    """Super-twisting on the paper's surface, decoupled through the model's ``H``, implicit.

    Args:
        robot: the controller's model.
        k1: the surface, as for :class:`~scara_pin.controllers.SlidingModeController`.
        k2: the surface, as for :class:`~scara_pin.controllers.SlidingModeController`.
        alpha: square-root gain, > 0 [rad/s^2 per sqrt(rad/s)].
        beta: integral gain, > 0 [rad/s^3] (m for prismatic joints).
        gravity_compensation: add ``G(q)``.
        control_period: ``T`` [s].
        delay_ticks: whole ticks between measuring and the torque acting in the controller's own
            loop; the law then acts on the state the model predicts for when its torque acts
            (driven by the torques still in flight), as ``vs-implicit`` does.
        integral_rate: ``R``, the friction integral's rate per joint, >= 0 (0: none) [N m/s or N/s].
        integral_bound: ``B``, its bound per joint, >= 0 [N m or N].
        integral_deadband: ``delta``, the position error below which it holds, >= 0 [rad or m].
    """

    name = "sta"
    gains = (
        Gain("k1", "k1", "position weight of sigma, > 0"),
        Gain("k2", "k2", "velocity weight of sigma, > 0"),
        Gain("alpha", "alpha", "sta: square-root gain, > 0 [rad/s^2 / sqrt(rad/s)]"),
        Gain("beta", "beta", "sta: integral gain, > 0 [rad/s^3]"),
        Gain("gravity_compensation", "gravity-compensation", "add G(q) by RNEA", flag=True),
        *INTEGRAL_GAINS,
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
        delay_ticks: int = 0,
        integral_rate=0.0,
        integral_bound=0.0,
        integral_deadband=0.0,
    ) -> None:
        super().__init__(robot)
        if isinstance(delay_ticks, bool) or not isinstance(delay_ticks, (int, np.integer)) or delay_ticks < 0:
            raise InvalidArgument(f"delay_ticks must be a whole number >= 0, got {delay_ticks!r}")
        self.delay_ticks = int(delay_ticks)
        self.k1 = self._gain("k1", k1)
        self.k2 = self._gain("k2", k2)
        self.alpha = self._gain("alpha", alpha)
        self.beta = self._gain("beta", beta)
        self.gravity_compensation = self._flag("gravity_compensation", gravity_compensation)
        self.control_period = self._period(control_period)
        self._init_friction_integral(integral_rate, integral_bound, integral_deadband)
        self._c = self.k1 * self.control_period + self.k2
        self._g = self._c * self.control_period
        self._alpha = self.alpha / np.sqrt(self.k2)
        self._step = self.control_period * self.beta
        # The step solves x^2 + g alpha x = |r| by (sqrt((g alpha)^2 + 4 |r|) - g alpha) / 2: past this
        # (g alpha)^2 overflows and the first torque is NaN. Said here, not at t = 0.
        with np.errstate(over="ignore"):
            squared = (self._g * self._alpha) ** 2
        if not np.all(squared < _MAX_SQUARE):
            largest = np.sqrt(_MAX_SQUARE) * np.sqrt(self.k2) / self._g
            i = int(np.argmax(~(squared < _MAX_SQUARE)))
            raise InvalidGain(
                f"alpha {self.alpha[i]:g} on joint {robot.joint_names[i]} is too large for this law's step at a "
                f"{self.control_period:g} s period: it must be below {largest[i]:.3g} (the square of "
                "(k1 T + k2) T alpha / sqrt(k2) overflows)"
            )
        self.reset()

    def reset(self, batch: int | None = None) -> None:
        """Zero ``z`` and the friction integral; forget sigma, torque and saturation (``batch``: see base)."""
        super().reset(batch)
        self._z = self._zeros()
        self._sigma = self._zeros()
        self._pending: list[np.ndarray] = []
        self._friction_integral.reset(self._zeros())

    @property
    def sigma(self) -> np.ndarray:
        """``sigma = k1 e + k2 e'`` at the last call (a copy)."""
        return self._sigma.copy()

    @property
    def integral(self) -> np.ndarray:
        """The integral term ``z`` [rad/s^2 or m/s^2] (a copy)."""
        return self._z.copy()

    def _control(self, t, q, v, ref: Reference):
        dynamics, period = self._dynamics, self.control_period
        measured = (q, v, ref)
        if self.delay_ticks:  # act on the state and reference of when this torque will act
            q, v = self._predict_through_delay(q, v, self._pending, period)
            shift = self.delay_ticks * period
            ref = Reference(ref.q + shift * ref.v, ref.v + shift * ref.a, ref.a)
        error = q - ref.q if self._plain_error else self.robot.position_error(q, ref.q)
        self._sigma = self.k1 * error + self.k2 * (v - ref.v)
        model_gravity = dynamics.gravity(q)
        drift = -dynamics.aba(q, v, model_gravity)  # H^-1 C v: ABA with G applied cancels gravity
        inertia = dynamics.mass_matrix(q)
        sigma_free = self.k1 * error + self._c * (v - ref.v - period * (drift + ref.a))
        z = self._z
        nu, z_next = _scalar_step(sigma_free, self._g, self._alpha, self._step, z)
        gravity = model_gravity if self.gravity_compensation else np.zeros_like(v)
        torque = matrix_times(inertia, nu) + gravity
        # Anti-windup: z inside each joint's effort room over its inertia, frozen into a saturated side.
        room = np.maximum(self._limit - np.abs(gravity), 0.0) / np.diagonal(inertia, axis1=-2, axis2=-1)
        saturated = np.abs(torque) >= self._limit
        pushing_out = saturated & (np.sign(z_next - z) == np.sign(torque - gravity))
        self._z = np.clip(np.where(pushing_out, z, z_next), -room, room)
        if self.delay_ticks:  # what the plant will feel: the torque as compute() will clamp it
            self._pending = [*self._pending, np.clip(torque, -self._limit, self._limit)][-self.delay_ticks :]
        if not self._friction_integral.enabled:
            return torque
        # On the measured state: the prediction through the delay is the model's, which has a joint
        # that friction holds moving under the torque in flight (SO-101's wrist roll held 0.035 rad
        # ahead, its predicted sigma of the other sign winding the integral the wrong way).
        q, v, ref = measured
        error = q - ref.q if self._plain_error else self.robot.position_error(q, ref.q)
        sigma = self.k1 * error + self.k2 * (v - ref.v)
        return self._friction_integral.add(t, torque, sigma, error, self._limit)
