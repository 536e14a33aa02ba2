"""A Kalman filter per joint on a constant-acceleration model: the linear, model-based alternative.

Each joint's state ``x = (q, v, a)`` moves as a triple integrator of white jerk of spectral
density ``S`` [rad^2/s^5 or m^2/s^5]; the encoder reads ``q`` with white noise of standard
deviation ``sigma`` [rad or m] (a quantised encoder: ``resolution / sqrt(12)``). Over a sample
``dt`` the exact discretisation is ``x <- F x`` with ``F = [[1, dt, dt^2/2], [0, 1, dt], [0, 0, 1]]``
and process covariance ``S [[dt^5/20, dt^4/8, dt^3/6], [dt^4/8, dt^3/3, dt^2/2], [dt^3/6, dt^2/2,
dt]]``; each sample then corrects by the usual gain. The covariance is carried per joint (a real
loop's ``dt`` varies, so the gain is not frozen at its steady state). In steady state it is a
linear filter of bandwidth about ``(S / sigma^2)^(1/6)`` [rad/s]: ``S`` trades lag against noise
as the difference's cutoff does, but on a model that is exact for a parabola. Joints are
filtered independently: the coupling lives in the arm's dynamics, which this model leaves out.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import InvalidArgument
from .base import VelocityEstimator, per_joint

__all__ = ["ConstantAccelerationKalman"]


class ConstantAccelerationKalman(VelocityEstimator):
    """A per-joint Kalman filter on ``(q, v, a)`` with white jerk, started at rest (``v = a = 0`` known).

    Args:
        nv: the number of joint coordinates.
        jerk_density: ``S`` per joint, > 0 [rad^2/s^5 or m^2/s^5].
        position_noise: ``sigma`` per joint, > 0 [rad or m].
        continuous: indices of the continuous joints (the innovation is wrapped to [-pi, pi)).

    Raises:
        InvalidArgument: a parameter missing, not finite or not > 0 per joint.
    """

    name = "kalman"

    def __init__(
        self,
        nv: int,
        jerk_density: Any = None,
        position_noise: Any = None,
        *,
        continuous: Sequence[int] | np.ndarray = (),
    ) -> None:
        super().__init__(nv, continuous=continuous)
        if jerk_density is None or position_noise is None:
            raise InvalidArgument(
                "the Kalman filter needs jerk_density (of the joints' jerk [rad^2/s^5]) and position_noise "
                '(of the positions it reads [rad]), e.g. velocity_estimator = {name = "kalman", '
                "jerk_density = 1e4, position_noise = 5e-6} in a scenario's [plant], or "
                "--estimator kalman:jerk_density=1e4:position_noise=5e-6 on ros-controller"
            )
        self.jerk_density = per_joint("the Kalman filter's jerk_density", jerk_density, self.nv)
        self.position_noise = per_joint("the Kalman filter's position_noise", position_noise, self.nv)
        self.reset()

    @classmethod
    def _stacked(cls, members: list[ConstantAccelerationKalman]) -> ConstantAccelerationKalman:
        out = copy.copy(members[0])
        out.jerk_density = np.array([member.jerk_density for member in members])
        out.position_noise = np.array([member.position_noise for member in members])
        return out

    def _reset(self, position: np.ndarray | None) -> None:
        self._mean: np.ndarray | None = None
        self._covariance: np.ndarray | None = None
        if position is not None:
            self._mean = np.zeros((*position.shape, 3))
            self._mean[..., 0] = position
            self._covariance = np.zeros((*position.shape, 3, 3))
            self._covariance[..., 0, 0] = self.position_noise**2

    @property
    def state(self) -> tuple[np.ndarray, ...]:
        """``(q, v, a)`` estimates and their covariance ``(..., 3, 3)`` (copies; empty before a sample)."""
        if self._mean is None or self._covariance is None:
            return ()
        return (*np.moveaxis(self._mean, -1, 0).copy(), self._covariance.copy())

    def _update(self, position: np.ndarray, dt: float) -> np.ndarray:
        if self._mean is None or self._covariance is None:
            self._reset(position.copy())
            return np.zeros_like(position)
        transition = np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
        d2, d3 = dt * dt, dt * dt * dt
        unit_noise = np.array(
            [[d2 * d3 / 20.0, d2 * d2 / 8.0, d3 / 6.0], [d2 * d2 / 8.0, d3 / 3.0, d2 / 2.0], [d3 / 6.0, d2 / 2.0, dt]]
        )
        mean = self._mean @ transition.T
        covariance = transition @ self._covariance @ transition.T + self.jerk_density[..., None, None] * unit_noise
        innovation = self._difference(position, mean[..., 0])
        spread = covariance[..., 0, 0] + self.position_noise**2
        gain = covariance[..., :, 0] / spread[..., None]
        mean = mean + gain * innovation[..., None]
        # Joseph's form keeps the covariance symmetric positive semi-definite in floating point.
        keep = np.eye(3) - gain[..., :, None] * np.array([1.0, 0.0, 0.0])
        covariance = keep @ covariance @ np.swapaxes(keep, -1, -2)
        covariance = covariance + (self.position_noise**2)[..., None, None] * gain[..., :, None] * gain[..., None, :]
        self._mean, self._covariance = mean, covariance
        return mean[..., 1]
