"""Guards at the URDF's joint limits: positions (with a braking margin) and velocities."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ..errors import InvalidArgument
from ..robot import Robot, is_real_number
from .base import Guard, TickView, Trip

__all__ = ["PositionGuard", "VelocityGuard"]


def _fraction(name: str, value, *, upper: float = 1.0) -> float:
    if not (is_real_number(value) and 0 < value <= upper):
        raise InvalidArgument(f"{name} must be a number in (0, {upper}], got {value!r}")
    return float(value)


class PositionGuard(Guard):
    """Trips before a joint reaches its URDF position limit, with room left to brake.

    A joint moving at ``v`` towards a limit ``d`` away trips when ``d`` is no more than its
    braking distance

        ``|v| t_r + v^2 / (2 a_brake)``,   ``a_brake = f (effort - |G(q)|) / H_ii(q)``,

    the distance covered during the reaction time ``t_r`` (``reaction_ticks`` control periods:
    the tick that sees it and the ticks before the safe torque acts) plus the distance the joint
    needs to stop at the deceleration a fraction ``f`` of its effort limit gives, once gravity
    is held, against its own inertia ``H_ii`` (the diagonal of the joint-space inertia matrix,
    the inertia the joint feels with the others held; the fraction leaves room for the coupling
    to the other joints and a model error). A joint whose effort cannot beat gravity has no
    braking room and trips as soon as it moves towards a limit. A joint already past a limit
    trips at once. Continuous joints and joints without limits are not watched.

    Args:
        robot: the controller's model (limits, inertia, gravity).
        control_period: the loop's period [s].
        reaction_ticks: control periods between the state that shows the danger and the safe
            torque acting, >= 1 (default 2: this tick and one of computation delay).
        brake_fraction: the part of the effort limit the braking is assumed to get, in (0, 1].
    """

    name = "position"

    def __init__(self, robot: Robot, *, control_period: float, reaction_ticks: int = 2, brake_fraction=0.5) -> None:
        if not (is_real_number(control_period) and 0 < control_period < math.inf):
            raise InvalidArgument(f"control_period must be a finite number > 0 [s], got {control_period!r}")
        if isinstance(reaction_ticks, bool) or not isinstance(reaction_ticks, int) or reaction_ticks < 1:
            raise InvalidArgument(f"reaction_ticks must be a whole number >= 1, got {reaction_ticks!r}")
        self.brake_fraction = _fraction("brake_fraction", brake_fraction)
        self.reaction_time = reaction_ticks * float(control_period)
        lower, upper = robot.position_lower, robot.position_upper
        self.joints = np.flatnonzero(np.isfinite(lower) & np.isfinite(upper))
        self._names = robot.joint_names
        self._lower, self._upper = lower[self.joints], upper[self.joints]
        self._effort = robot.effort_limit[self.joints]
        self._count = len(self.joints)
        self._lower_list, self._upper_list = self._lower.tolist(), self._upper.tolist()
        self._effort_list = self._effort.tolist()
        self._model = robot.model
        self._data = robot.model.createData()

    def braking_distance(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Each watched joint's distance to stop from velocity ``v`` at configuration ``q`` [rad or m]."""
        inertia, gravity = self._inertia_and_gravity(q)
        speed = np.abs(v[self.joints])
        return np.array(
            [self._distance(s, m, g, e) for s, m, g, e in zip(speed, inertia, gravity, self._effort, strict=True)]
        )

    def _inertia_and_gravity(self, q: np.ndarray) -> tuple[list[float], list[float]]:
        inertia = pin.crba(self._model, self._data, q).diagonal()[self.joints]
        gravity = pin.computeGeneralizedGravity(self._model, self._data, q)[self.joints]
        return inertia.tolist(), gravity.tolist()

    def _distance(self, speed: float, inertia: float, gravity: float, effort: float) -> float:
        """``|v| t_r + v^2 / (2 a_brake)`` for one joint (infinite where it has no room to brake)."""
        if speed == 0.0:
            return 0.0
        room = self.brake_fraction * (effort - abs(gravity))
        if room <= 0.0:
            return math.inf
        return speed * self.reaction_time + speed * speed * inertia / (2.0 * room)

    def check(self, tick: TickView) -> Trip | None:
        """The trip this tick causes, if any (see :meth:`Guard.check`)."""
        if not tick.fresh or self._count == 0:
            return None
        positions = tick.position[self.joints].tolist()
        velocities = tick.v[self.joints].tolist()
        dynamics = None  # H_ii and G_i, computed only for a joint moving towards a limit
        for i, (x, v, lower, upper) in enumerate(
            zip(positions, velocities, self._lower_list, self._upper_list, strict=True)
        ):
            if x > upper or x < lower:
                limit = upper if x > upper else lower
                return self._trip(tick, i, x, limit, f"position {x:.6g} is past the limit {limit:.6g}")
            if v == 0.0:
                continue
            limit = upper if v > 0.0 else lower
            if dynamics is None:
                dynamics = self._inertia_and_gravity(tick.q)
            needed = self._distance(abs(v), dynamics[0][i], dynamics[1][i], self._effort_list[i])
            ahead = abs(limit - x)
            if ahead <= needed:
                reason = (
                    f"position {x:.6g} moving at {v:.4g} is {ahead:.4g} from the limit {limit:.6g}, "
                    f"within its braking distance {needed:.4g}"
                )
                return self._trip(tick, i, x, limit, reason)
        return None

    def _trip(self, tick: TickView, i: int, x: float, limit: float, reason: str) -> Trip:
        return Trip(self.name, reason, self._names[self.joints[i]], tick.t, x, limit)

    def describe(self) -> str:
        """One line for the pre-run summary."""
        return (
            f"position: braking margin before the URDF limits of {len(self.joints)} joint(s) "
            f"({self.brake_fraction:.0%} of effort to brake, {self.reaction_time * 1e3:.3g} ms reaction)"
        )


class VelocityGuard(Guard):
    """Trips when a joint's speed exceeds ``factor`` times its URDF velocity limit.

    Joints whose URDF gives no (or a zero) velocity limit are not watched.

    Args:
        robot: the controller's model.
        factor: the fraction of the velocity limit that trips, in (0, 10] (default 1: the limit).
    """

    name = "velocity"

    def __init__(self, robot: Robot, *, factor=1.0) -> None:
        self.factor = _fraction("factor", factor, upper=10.0)
        limit = np.asarray(robot.velocity_limit, dtype=float)
        self.joints = np.flatnonzero(np.isfinite(limit) & (limit > 0))
        self._limit = self.factor * limit[self.joints]
        self._names = robot.joint_names

    def check(self, tick: TickView) -> Trip | None:
        """The trip this tick causes, if any (see :meth:`Guard.check`)."""
        if not tick.fresh or self.joints.size == 0:
            return None
        speed = np.abs(tick.v[self.joints])
        over = speed > self._limit
        if not over.any():
            return None
        i = int(np.flatnonzero(over)[0])
        return Trip(
            self.name,
            f"speed {speed[i]:.4g} exceeds {self._limit[i]:.4g}",
            self._names[self.joints[i]],
            tick.t,
            float(tick.v[self.joints[i]]),
            float(self._limit[i]),
        )

    def describe(self) -> str:
        """One line for the pre-run summary."""
        return f"velocity: {self.factor:g} x the URDF velocity limits of {len(self.joints)} joint(s)"
