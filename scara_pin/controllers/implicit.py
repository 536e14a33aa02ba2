"""The paper's law, discretised implicitly (Acary and Brogliato 2010; Acary, Brogliato and Orlov 2012).

The explicit law holds ``u_k = G - u0 sat(sigma_k / eps)`` for a tick; where the boundary layer's
gain is past the hold's stability limit it chatters. The implicit law takes the switched torque
of tick k consistent with the sliding variable it produces at tick k + 1, predicted with the
model over one tick (Brogliato and Polyakov, Int. J. Robust Nonlinear Control 2021, tutorial):

* Prediction. With ``u = G(q) + w`` held for the period ``T``, the model gives
  ``v+ = v + T H(q)^-1 (w - C(q, v) v)``; the desired velocity at the next tick is
  ``v_d + T a_d``; the position error advances by the new velocity error (implicit Euler),
  ``e+ = e + T e'+``. So ``sigma+ = k1 e+ + k2 e'+ = sigma_free + M w`` with
  ``sigma_free = k1 e + (k1 T + k2) e'_free``, ``e'_free = v - T H^-1 C v - v_d - T a_d`` and
  ``M = diag(k1 T + k2) T H^-1``. This is where the model enters: ``H`` and ``C v`` (and ``G``,
  cancelled, as in the paper).
* The law at the next tick. ``w_i = -u0_i sat(sigma+_i / eps_i)``, or ``w_i in -u0_i Sgn(sigma+_i)``
  for the ideal relay ``eps_i = 0`` (8).
* The projection. Dividing row i by ``c_i = k1_i T + k2_i`` (which leaves the set-valued law as
  it is), ``w`` solves the box problem ``(T H^-1 + D) w + sigma_free / c in -N_[-u0, u0](w)``,
  ``D = diag(eps_i / (u0_i c_i))``: the minimiser of ``1/2 w' A w + b' w`` over the box, ``A``
  symmetric positive definite. Per joint (``H^-1`` diagonal) it has the closed form
  ``w_i = -u0_i sat(sigma_free_i / (eps_i + c_i T (H^-1)_ii u0_i))``; coupled, it is solved by an
  active-set method (exact, a few small solves), :func:`solve_box_qp`.

Friction on light joints (``integral_rate``, ``integral_bound``, ``integral_deadband``): the shared
conditional integral of :mod:`scara_pin.controllers.friction_integral`. Sigma and the error are the
ones the law acts on, predicted through the delay. The torque is ``G + w + I``; the delay prediction
keeps to the model's view (``G + w``), as if ``I`` cancels the friction it estimates (with ``I`` in it, the model, which
knows no friction, has the joint moving under a torque that friction holds, and the integral stalls:
SO-101's wrist roll 0.12 rad off).

With ``eps = 0`` the law reaches ``sigma+ = 0`` whenever ``u0`` can, and otherwise saturates: the
relay's sliding without its chattering. ``coupled=False`` uses the per-joint closed form with the
diagonal of ``H^-1`` (an approximation, kept to measure what the coupling is worth).
"""

from __future__ import annotations

import numpy as np

from ..boxqp import solve_box_qp
from ..errors import InvalidArgument
from ..robot import Robot
from ..trajectories import Reference
from .base import Gain, matrix_times
from .sliding_mode import SlidingModeController

__all__ = ["ImplicitSlidingMode", "solve_box_qp"]


class ImplicitSlidingMode(SlidingModeController):
    """The paper's law (surface, ``u0``, ``eps``, ``G`` cancelled) with the implicit discretisation.

    Same arguments as :class:`SlidingModeController`, plus:

    Args:
        control_period: ``T`` [s], the hold the prediction spans (the loop's period).
        coupled: solve the coupled projection (True) or the per-joint approximation (False).
        delay_ticks: the loop's own computation delay in ticks: the state is first predicted with
            the model through the torques still in flight, so the prediction starts when this
            tick's torque acts.
        integral_rate: ``R``, the rate of the friction integral per joint, >= 0 (0: none) [N m/s or N/s].
        integral_bound: ``B``, its bound per joint, >= 0 [N m or N] (module doc).
        integral_deadband: ``delta``, the position error below which it holds, >= 0 [rad or m].
    """

    name = "vs-implicit"
    gains = (
        *SlidingModeController.gains,
        Gain("coupled", "coupled", "vs-implicit: solve the projection through H (not per joint)", flag=True),
    )

    def __init__(
        self,
        robot: Robot,
        *,
        k1,
        k2,
        switching_gain,
        boundary_layer,
        gravity_compensation: bool = True,
        control_period: float = 1e-3,
        coupled: bool = True,
        delay_ticks: int = 0,
        integral_rate=0.0,
        integral_bound=0.0,
        integral_deadband=0.0,
    ) -> None:
        super().__init__(
            robot,
            k1=k1,
            k2=k2,
            switching_gain=switching_gain,
            boundary_layer=boundary_layer,
            gravity_compensation=gravity_compensation,
            integral_rate=integral_rate,
            integral_bound=integral_bound,
            integral_deadband=integral_deadband,
        )
        if isinstance(delay_ticks, bool) or not isinstance(delay_ticks, (int, np.integer)) or delay_ticks < 0:
            raise InvalidArgument(f"delay_ticks must be a whole number >= 0, got {delay_ticks!r}")
        self.control_period = self._period(control_period)
        self.coupled = self._flag("coupled", coupled)
        self.delay_ticks = int(delay_ticks)
        self._pending: list[np.ndarray] = []
        self._parts: tuple | None = None
        period = self.control_period
        self._c = self.k1 * period + self.k2
        self._damping_matrix = np.diag(self.boundary_layer / (self.switching_gain * self._c))

    def reset(self, batch: int | None = None) -> None:
        """Forget sigma, the last torque, the friction integral and the torques in flight (``batch``: see base)."""
        super().reset(batch)
        self._pending = []
        self._parts = None

    @property
    def integral(self) -> np.ndarray:
        """The friction integral ``I`` [N m or N] (a copy): :attr:`friction_integral`."""
        return self.friction_integral

    def _control(self, t, q, v, ref: Reference):
        robot, dynamics = self.robot, self._dynamics
        period = self.control_period
        if self.delay_ticks:
            q, v = self._predict_through_delay(q, v, self._pending, period)
            shift = self.delay_ticks * period
            ref = Reference(ref.q + shift * ref.v, ref.v + shift * ref.a, ref.a)
        error = q - ref.q if self._plain_error else robot.position_error(q, ref.q)
        inverse = dynamics.inverse_inertia(q)
        gravity = dynamics.gravity(q)
        coriolis = dynamics.nonlinear_effects(q, v) - gravity
        free_velocity_error = v - ref.v - period * (matrix_times(inverse, coriolis) + ref.a)
        sigma_free = self.k1 * error + self._c * free_velocity_error
        u0 = self.switching_gain
        if self.coupled:
            matrix, linear = period * inverse + self._damping_matrix, sigma_free / self._c
            if matrix.ndim == 2:
                switched = solve_box_qp(matrix, linear, u0)
            else:
                switched = np.array([solve_box_qp(a, b, u0) for a, b in zip(matrix, linear, strict=True)])
        else:
            denominator = self.boundary_layer + self._c * period * np.diagonal(inverse, axis1=-2, axis2=-1) * u0
            switched = -u0 * np.clip(sigma_free / denominator, -1.0, 1.0)
        # sigma and the predicted sigma+ are kept as their parts; the properties assemble them.
        self._parts = (error, v - ref.v, sigma_free, inverse, switched)
        torque = switched + gravity if self.gravity_compensation else switched
        if self.delay_ticks:  # what the model will feel: the torque as compute() will clamp it, without I
            self._pending = [*self._pending, np.clip(torque, -self._limit, self._limit)][-self.delay_ticks :]
        if not self._friction_integral.enabled:
            return torque
        sigma = self.k1 * error + self.k2 * (v - ref.v)
        return self._friction_integral.add(t, torque, sigma, error, self._limit)

    @property
    def sigma(self) -> np.ndarray:
        """``sigma = k1 e + k2 e'`` at the last call."""
        if self._parts is None:
            return self._zeros()
        error, velocity_error = self._parts[:2]
        return self.k1 * error + self.k2 * velocity_error

    def sigma_record(self) -> np.ndarray:
        """This tick's sigma itself (the explicit law's scaled record is not this law's)."""
        return self.sigma

    def sigma_history(self, records: list) -> np.ndarray:
        """Sigma per tick from the records."""
        return np.array(records)

    @property
    def predicted_sigma(self) -> np.ndarray:
        """``sigma+`` the last call's torque leads to, by the model."""
        if self._parts is None:
            return self._zeros()
        _, _, sigma_free, inverse, switched = self._parts
        return sigma_free + self._c * self.control_period * matrix_times(inverse, switched)
