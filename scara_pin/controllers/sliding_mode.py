"""The paper's variable-structure (sliding-mode) law, eqs. (5), (8)-(10), (14)-(20), for n joints."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..robot import Robot
from ..trajectories import Reference
from .base import Controller, per_joint_gain

__all__ = ["EquivalentControlSlidingMode", "SlidingModeController"]


class SlidingModeController(Controller):
    """Decoupled per-joint sliding-mode control with a boundary layer.

    ``sigma = k1 e + k2 e'`` with ``e = actual - desired`` (18)-(19); ``u = -u0 sat(sigma / eps)``
    (9)-(10), ``sgn`` where ``eps = 0`` (8); plus ``G(q)`` by RNEA when ``gravity_compensation``
    (the paper assumes gravity is computed and cancelled; it is zero in its planar case).
    On the surface the error decays as ``e' = -(k1 / k2) e`` (21)-(22).

    Args:
        robot: the controller's model.
        k1: position weight of the surface, scalar or per joint, > 0 [1/s when k2 = 1].
        k2: velocity weight of the surface, scalar or per joint, > 0.
        switching_gain: ``u0``, the switched torque amplitude, per joint, > 0 [N m or N].
        boundary_layer: ``eps``, the boundary-layer width in units of sigma, >= 0.
        gravity_compensation: add ``G(q)``.
    """

    name = "vs"

    def __init__(
        self,
        robot: Robot,
        *,
        k1,
        k2,
        switching_gain,
        boundary_layer,
        gravity_compensation: bool = True,
    ) -> None:
        super().__init__(robot)
        nv = robot.nv
        self.k1 = per_joint_gain("k1", k1, nv)
        self.k2 = per_joint_gain("k2", k2, nv)
        self.switching_gain = per_joint_gain("switching_gain (u0)", switching_gain, nv)
        self.boundary_layer = per_joint_gain("boundary_layer (eps)", boundary_layer, nv, allow_zero=True)
        self.gravity_compensation = bool(gravity_compensation)
        ideal = self.boundary_layer == 0
        # sat(sigma / eps) = clip(k1/eps e + k2/eps e', -1, 1): the gains are pre-divided by eps.
        # An ideal relay (eps = 0, eq. 8) takes a finite slope large enough to switch on any
        # sigma above 1e-12, which is sgn() for every representable non-zero error.
        inverse_eps = np.where(ideal, 1e12, 1.0 / np.where(ideal, 1.0, self.boundary_layer))
        self._scaled_k1 = self.k1 * inverse_eps
        self._scaled_k2 = self.k2 * inverse_eps
        self._negative_u0 = -self.switching_gain
        self._sigma_scale = np.where(ideal, 1e-12, self.boundary_layer)
        self._scaled_sigma = np.zeros(nv)

    def _control(self, t, q, v, ref: Reference):
        robot = self.robot
        error = q - ref.q if self._plain_error else robot.position_error(q, ref.q)
        scaled_sigma = self._scaled_k1 * error
        scaled_sigma += self._scaled_k2 * (v - ref.v)
        self._scaled_sigma = scaled_sigma
        switch = np.maximum(scaled_sigma, -1.0)
        np.minimum(switch, 1.0, out=switch)
        switch *= self._negative_u0
        if self.gravity_compensation:
            switch += pin.computeGeneralizedGravity(robot.model, robot.data, q)
        return switch

    @property
    def sigma(self) -> np.ndarray:
        """``sigma = k1 e + k2 e'`` at the last call, eq. (14)."""
        return self._scaled_sigma * self._sigma_scale

    def parameters(self):
        """Gains (23) and options, as plain lists."""
        return {
            "name": self.name,
            "k1": self.k1.tolist(),
            "k2": self.k2.tolist(),
            "switching_gain": self.switching_gain.tolist(),
            "boundary_layer": self.boundary_layer.tolist(),
            "gravity_compensation": self.gravity_compensation,
        }


class EquivalentControlSlidingMode(SlidingModeController):
    """Sliding mode with a model-based equivalent control (beyond the paper).

    ``u = H(q) (a_d - (k1/k2) e') + C(q, v) v + G(q) - u0 sat(sigma / eps)``, computed as one
    RNEA call plus the switched term. The model term keeps the state on the surface when the
    model is right; the switched term only has to reject the model error, so a smaller ``u0``
    and a thinner boundary layer give less chattering than the paper's purely switched law.
    Same arguments as :class:`SlidingModeController` (gravity is always in the model term).
    """

    name = "vs-eq"

    def __init__(self, robot: Robot, *, k1, k2, switching_gain, boundary_layer) -> None:
        super().__init__(
            robot,
            k1=k1,
            k2=k2,
            switching_gain=switching_gain,
            boundary_layer=boundary_layer,
            gravity_compensation=False,
        )
        self._lambda = self.k1 / self.k2

    def _control(self, t, q, v, ref: Reference):
        switched = super()._control(t, q, v, ref)
        robot = self.robot
        velocity_error = v - ref.v
        tau = pin.rnea(robot.model, robot.data, q, v, ref.a - self._lambda * velocity_error)
        return tau + switched

    def parameters(self):
        """Gains and options, as plain lists."""
        out = super().parameters()
        out["gravity_compensation"] = True
        return out
