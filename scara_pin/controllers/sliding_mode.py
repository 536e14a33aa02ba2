"""The paper's variable-structure (sliding-mode) law, eqs. (5), (8)-(10), (14)-(20), for n joints."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ..robot import Robot
from ..trajectories import Reference
from .base import Controller, Gain
from .friction_integral import INTEGRAL_GAINS, WithFrictionIntegral

__all__ = ["EquivalentControlSlidingMode", "SlidingModeController"]

_SURFACE_GAINS = (
    Gain("k1", "k1", "position weight of sigma, > 0 (on the surface e decays at k1/k2 [1/s])"),
    Gain("k2", "k2", "velocity weight of sigma, > 0"),
    Gain("switching_gain", "u0", "switched torque amplitude u0, > 0 [N m or N]"),
    Gain("boundary_layer", "eps", "boundary layer eps in units of sigma, >= 0 (0 = ideal relay)", allow_zero=True),
)


class SlidingModeController(WithFrictionIntegral, Controller):
    """Decoupled per-joint sliding-mode control with a boundary layer.

    ``sigma = k1 e + k2 e'`` with ``e = actual - desired`` (18)-(19); ``u = -u0 sat(sigma / eps)``
    (9)-(10), ``sgn`` where ``eps = 0`` (8); plus ``G(q)`` by RNEA when ``gravity_compensation``
    (the paper assumes gravity is computed and cancelled; it is zero in its planar case).
    On the surface the error decays as ``e' = -(k1 / k2) e`` (21)-(22). Beyond the paper, a
    conditional friction integral (:mod:`~scara_pin.controllers.friction_integral`; off at its
    default rate 0, as in the paper's gains) rejects the friction the layer's spring cannot beat.

    Args:
        robot: the controller's model.
        k1: position weight of the surface, scalar or per joint, > 0.
        k2: velocity weight of the surface, scalar or per joint, > 0 [s when k1 is 1].
        switching_gain: ``u0``, the switched torque amplitude, per joint, > 0 [N m or N].
        boundary_layer: ``eps``, the boundary-layer width in units of sigma, >= 0.
        gravity_compensation: add ``G(q)``.
        integral_rate: ``R``, the friction integral's rate per joint, >= 0 (0: none) [N m/s or N/s].
        integral_bound: ``B``, its bound per joint, >= 0 [N m or N].
        integral_deadband: ``delta``, the position error below which it holds, >= 0 [rad or m].
    """

    name = "vs"
    gains: ClassVar[tuple[Gain, ...]] = (
        *_SURFACE_GAINS,
        Gain("gravity_compensation", "gravity-compensation", "add G(q) by RNEA", flag=True),
        *INTEGRAL_GAINS,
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
        integral_rate=0.0,
        integral_bound=0.0,
        integral_deadband=0.0,
    ) -> None:
        super().__init__(robot)
        self.k1 = self._gain("k1", k1)
        self.k2 = self._gain("k2", k2)
        self.switching_gain = self._gain("switching_gain", switching_gain)
        self.boundary_layer = self._gain("boundary_layer", boundary_layer)
        self.gravity_compensation = self._flag("gravity_compensation", gravity_compensation)
        self._init_friction_integral(integral_rate, integral_bound, integral_deadband)
        ideal = self.boundary_layer == 0
        # sat(sigma / eps) = clip(k1/eps e + k2/eps e', -1, 1): the gains are pre-divided by eps.
        # An ideal relay (eps = 0, eq. 8) takes a finite slope large enough to switch on any
        # sigma above 1e-12, which is sgn() for every representable non-zero error.
        inverse_eps = np.where(ideal, 1e12, 1.0 / np.where(ideal, 1.0, self.boundary_layer))
        self._scaled_k1 = self.k1 * inverse_eps
        self._scaled_k2 = self.k2 * inverse_eps
        self._negative_u0 = -self.switching_gain
        self._ones, self._negative_ones = np.ones(robot.nv), -np.ones(robot.nv)  # arrays: faster than floats
        self._sigma_scale = np.where(ideal, 1e-12, self.boundary_layer)
        self.reset()

    def reset(self, batch: int | None = None) -> None:
        """Forget the last sigma, torque, saturation and friction integral (``batch``: see the base class)."""
        super().reset(batch)
        self._scaled_sigma = self._zeros()
        self._error = self._zeros()
        self._friction_integral.reset(self._zeros())

    def _switched(self, q, v, ref: Reference) -> np.ndarray:
        """``-u0 sat(sigma / eps)``; records sigma."""
        error = q - ref.q if self._plain_error else self.robot.position_error(q, ref.q)
        self._error = error
        scaled_sigma = self._scaled_k1 * error
        scaled_sigma += self._scaled_k2 * (v - ref.v)
        self._scaled_sigma = scaled_sigma
        switch = np.maximum(scaled_sigma, self._negative_ones)
        np.minimum(switch, self._ones, out=switch)
        switch *= self._negative_u0
        return switch

    def _control(self, t, q, v, ref: Reference):
        switch = self._switched(q, v, ref)
        if self.gravity_compensation:
            switch += self._dynamics.gravity(q)
        return self._integrated(t, switch)

    def _integrated(self, t, torque: np.ndarray) -> np.ndarray:
        """``torque`` plus the friction integral (on the sign of sigma: the scaled one has it)."""
        if not self._friction_integral.enabled:
            return torque
        return self._friction_integral.add(t, torque, self._scaled_sigma, self._error, self._limit)

    @property
    def sigma(self) -> np.ndarray:
        """``sigma = k1 e + k2 e'`` at the last call, eq. (14) (a copy)."""
        return self._scaled_sigma * self._sigma_scale

    def sigma_record(self) -> np.ndarray:
        """The scaled sigma of the last call (a fresh array each call, never changed afterwards)."""
        return self._scaled_sigma

    def sigma_history(self, records: list) -> np.ndarray:
        """Sigma per tick: the scaled records times eps, each product the one :attr:`sigma` gives."""
        return np.array(records) * self._sigma_scale


class EquivalentControlSlidingMode(SlidingModeController):
    """Sliding mode with a model-based equivalent control (beyond the paper).

    ``u = H(q) (a_d - (k1/k2) e') + C(q, v) v + G(q) + f(v_d) - u0 sat(sigma / eps)``, computed as
    one RNEA call plus the switched term; ``f`` is the model's joint friction at the desired
    velocity (:meth:`~scara_pin.robot.Friction.feedforward`; zero on the nominal URDF model).
    With an exact model the state then obeys ``sigma' = k2 H(q)^-1 (-u0 sat(sigma / eps))``: the
    model term keeps the state on the surface, the switched term only has to reject the model
    error, so a smaller ``u0`` and a thinner boundary layer give less chattering than the paper's
    purely switched law.
    Same arguments as :class:`SlidingModeController` (gravity is always in the model term), the
    friction integral included.
    """

    name = "vs-eq"
    gains = (*_SURFACE_GAINS, *INTEGRAL_GAINS)

    def __init__(
        self,
        robot: Robot,
        *,
        k1,
        k2,
        switching_gain,
        boundary_layer,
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
            gravity_compensation=False,
            integral_rate=integral_rate,
            integral_bound=integral_bound,
            integral_deadband=integral_deadband,
        )
        self._lambda = self.k1 / self.k2

    def _control(self, t, q, v, ref: Reference):
        switched = self._switched(q, v, ref)
        velocity_error = v - ref.v
        tau = self._dynamics.rnea(q, v, ref.a - self._lambda * velocity_error)
        tau += switched
        return self._integrated(t, self._add_friction_feedforward(tau, ref))
