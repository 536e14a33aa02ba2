"""Levant's robust exact differentiator, in its homogeneous discrete form for a sampled loop.

Levant's differentiator of order ``n`` (Levant 1998, 2003; non-recursive form, Levant & Livne)
tracks a signal ``f`` whose ``(n+1)``-th derivative is bounded by ``L`` with states ``z_0 .. z_n``
(``z_i -> f^(i)``), driven by the one error ``e = z_0 - f``:

    z_i' = -lambda_(n-i) L^((i+1)/(n+1)) |e|^((n-i)/(n+1)) sgn(e) + z_(i+1),   i < n
    z_n' = -lambda_0 L sgn(e)

with Levant's gains ``lambda = (1.1, 1.5)`` for ``n = 1`` and ``(1.1, 2.12, 2)`` for ``n = 2``. In
continuous time it is exact after a finite time on every such signal. Euler's discretisation
would lose that: on a sampled signal its prediction ``z_0 + dt z_1`` misses a parabola by
``dt^2 f'' / 2`` every step. The homogeneous discretisation (Livne & Levant, Automatica 50, 2014)
predicts with the Taylor terms of the states it has, ``z_i <- sum_s dt^s / s! z_(i+s)``, so that
the exact derivatives of a polynomial of degree ``n`` are a fixed point, and keeps the
continuous-time accuracy orders: after convergence, with samples ``dt`` apart and position noise
of size ``eps``, ``|z_i - f^(i)| <= mu_i L dt^(n+1-i)`` and ``<= mu_i L^(i/(n+1)) eps^((n+1-i)/(n+1))``.

Here the correction uses the newest sample: each update predicts the states to the sample's time,
takes its error, and corrects, so the estimate returned at a sample already knows it (the scheme
of Livne & Levant corrects with the previous sample's error, one period later); the map is
homogeneous of the same weights, so the same orders hold (tests check them).

Which order, and ``L``: order 1 needs a bound on the joint's acceleration, which a plant has
(its effort limits through its inertia: :func:`acceleration_bound`), and it gives the velocity
to ``O(L dt)``. Order 2 needs a bound on the jerk, which a plant under a switched law does not
have (the torque jumps every tick), and gives the velocity to ``O(L dt^2)`` on smooth motion.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import InvalidArgument
from ..robot import Robot
from .base import VelocityEstimator, per_joint

__all__ = ["LEVANT_GAINS", "LevantDifferentiator", "acceleration_bound"]

LEVANT_GAINS: dict[int, tuple[float, ...]] = {1: (1.1, 1.5), 2: (1.1, 2.12, 2.0)}
"""Levant's gains ``(lambda_0, ..., lambda_n)`` of the non-recursive differentiator, by order."""


class LevantDifferentiator(VelocityEstimator):
    """Levant's robust exact differentiator of order 1 or 2, per joint, discretised homogeneously.

    Args:
        nv: the number of joint coordinates.
        lipschitz: ``L`` per joint, > 0: the bound on ``|q^(order+1)|`` (the acceleration
            [rad/s^2 or m/s^2] for order 1, the jerk [rad/s^3 or m/s^3] for order 2).
        order: 1 (position and velocity) or 2 (and acceleration).
        continuous: indices of the continuous joints (the error is wrapped to [-pi, pi)).

    Raises:
        InvalidArgument: an order other than 1 or 2, or ``lipschitz`` not finite and > 0 per joint.
    """

    name = "levant"

    def __init__(
        self, nv: int, lipschitz: Any = None, *, order: int = 1, continuous: Sequence[int] | np.ndarray = ()
    ) -> None:
        super().__init__(nv, continuous=continuous)
        if isinstance(order, bool) or order not in LEVANT_GAINS:
            raise InvalidArgument(f"Levant's differentiator order must be one of {sorted(LEVANT_GAINS)}, got {order!r}")
        self.order = int(order)
        if lipschitz is None:
            what = "acceleration" if self.order == 1 else "jerk"
            raise InvalidArgument(f"Levant's differentiator of order {self.order} needs lipschitz: a bound on |{what}|")
        self.lipschitz = per_joint("Levant's lipschitz", lipschitz, self.nv)
        self._coefficients()
        self.reset()

    @classmethod
    def for_robot(cls, robot: Robot, **parameters: Any) -> LevantDifferentiator:
        """For ``robot``; order 1 takes ``lipschitz`` from :func:`acceleration_bound` unless given."""
        if parameters.get("order", 1) == 1 and parameters.get("lipschitz") is None:
            parameters["lipschitz"] = acceleration_bound(robot)
        return cls(robot.nv, continuous=robot.continuous_joints, **parameters)

    def _coefficients(self) -> None:
        n = self.order
        gains = LEVANT_GAINS[n]
        # z_i's correction: k_i |e|^p_i sgn(e), k_i = lambda_(n-i) L^((i+1)/(n+1)), p_i = (n-i)/(n+1).
        self._gain = [gains[n - i] * self.lipschitz ** ((i + 1) / (n + 1)) for i in range(n + 1)]
        self._power = [(n - i) / (n + 1) for i in range(n + 1)]

    @classmethod
    def _stacked(cls, members: list[LevantDifferentiator]) -> LevantDifferentiator:
        if len({member.order for member in members}) != 1:
            raise InvalidArgument("a batch's Levant differentiators must all have one order")
        out = copy.copy(members[0])
        out.lipschitz = np.array([member.lipschitz for member in members])
        out._coefficients()
        return out

    def _reset(self, position: np.ndarray | None) -> None:
        self._state: list[np.ndarray] | None = None
        if position is not None:
            self._state = [position] + [np.zeros_like(position) for _ in range(self.order)]

    @property
    def state(self) -> tuple[np.ndarray, ...]:
        """``(z_0, ..., z_n)``: the estimates of the position and its derivatives (copies; empty before a sample)."""
        return () if self._state is None else tuple(z.copy() for z in self._state)

    def _update(self, position: np.ndarray, dt: float) -> np.ndarray:
        if self._state is None:
            self._reset(position.copy())
            return np.zeros_like(position)
        z = self._state
        n = self.order
        # Predict to the sample's time by the Taylor terms of the states (exact on degree-n polynomials).
        predicted = [
            z[i] + sum(dt**s / math.factorial(s) * z[i + s] for s in range(1, n + 1 - i)) for i in range(n + 1)
        ]
        error = self._difference(predicted[0], position)
        sign = np.sign(error)
        size = np.abs(error)
        self._state = [
            predicted[i] - dt * self._gain[i] * (size ** self._power[i] if self._power[i] else 1.0) * sign
            for i in range(n + 1)
        ]
        return self._state[1]


def acceleration_bound(robot: Robot, *, samples: int = 256, seed: int = 0) -> np.ndarray:
    """A bound on each joint's acceleration [rad/s^2 or m/s^2] within the effort and velocity limits.

    ``|qdd| = |H^-1 (tau - n(q, v))| <= |H^-1| tau_max + |H^-1 n(q, v)|`` elementwise, maximised
    over ``samples`` configurations drawn in the position limits (continuous and unlimited joints
    over a turn, or +-1 m) at velocities of the velocity limits' size with random signs. Friction
    only brakes a moving joint and is left out. A sampled maximum, not a proof: a
    differentiator given it has Levant's gain margin (``lambda_0 = 1.1``) beyond it.

    Raises:
        InvalidArgument: a joint without a finite effort limit > 0.
    """
    effort = np.asarray(robot.effort_limit, dtype=float)
    if not np.all(np.isfinite(effort) & (effort > 0)):
        raise InvalidArgument(f"an acceleration bound needs effort limits > 0 on every joint, got {effort.tolist()}")
    velocity_limit = np.asarray(robot.velocity_limit, dtype=float)
    speed = np.where(np.isfinite(velocity_limit) & (velocity_limit > 0), velocity_limit, 0.0)
    lower = np.array(robot.position_lower, dtype=float)
    upper = np.array(robot.position_upper, dtype=float)
    unlimited = ~(np.isfinite(lower) & np.isfinite(upper) & (lower < upper))
    lower[unlimited], upper[unlimited] = -math.pi, math.pi
    rng = np.random.default_rng(seed)
    data = robot.model.createData()
    bound = np.zeros(robot.nv)
    for _ in range(samples):
        q = robot.configuration(rng.uniform(lower, upper))
        v = speed * rng.choice((-1.0, 1.0), robot.nv)
        bound = np.maximum(bound, _acceleration_bound_at(robot, data, q, v, effort))
    bound.flags.writeable = False
    return bound


def _acceleration_bound_at(robot: Robot, data: pin.Data, q: np.ndarray, v: np.ndarray, effort: np.ndarray):
    """``max |H^-1 (tau - n(q, v))|`` over ``|tau| <= effort``: ``|H^-1| effort + |H^-1 n|``, reached at a corner."""
    inverse = pin.computeMinverse(robot.model, data, q)
    inverse = np.triu(inverse) + np.triu(inverse, 1).T  # Pinocchio fills the upper triangle
    bias = pin.nonLinearEffects(robot.model, data, q, v)
    return np.abs(inverse) @ effort + np.abs(inverse @ bias)
