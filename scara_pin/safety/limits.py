"""Guards at the URDF's joint limits: positions (with a braking margin) and velocities."""

from __future__ import annotations

import numpy as np

from ..errors import InvalidArgument
from ..robot import Robot, is_real_number
from .base import Guard, TickView, Trip
from .braking import Braking

__all__ = ["PositionGuard", "VelocityGuard"]


def _fraction(name: str, value, *, upper: float = 1.0) -> float:
    if not (is_real_number(value) and 0 < value <= upper):
        raise InvalidArgument(f"{name} must be a number in (0, {upper}], got {value!r}")
    return float(value)


class PositionGuard(Guard):
    """Trips before a joint reaches its URDF position limit, with room left to brake.

    It asks its :class:`~scara_pin.safety.Braking` (the model the braking safe state follows)
    how far each joint needs to stop (:meth:`Braking.stopping_distance`: for a joint moving
    alone ``D = |v| latency + v^2 / (2 a)``, ``a = f (effort - |G(q)|) / H_ii(q)`` or less where
    holding another joint against the coupling takes more than that fraction of its effort), and
    trips at the last tick from which the stop still fits: when the distance ``d`` to the limit a
    joint is moving towards is no more than

        ``|v| T + max(2 D - D_prev, D_prev)``,

    the next tick's travel (``T`` the control period) plus the stopping distance as it may be at
    the next tick (``D_prev``: the last tick's): growing on as it grew (the joint speeds up, or
    moves to where gravity leaves less effort to brake), or the last tick's where it shrank (a
    measured speed that ripples from tick to tick). ``D`` here is the bound of
    :meth:`Braking.stopping_distances`, which does not jump as the stop rounds up a whole tick.
    The safe state then stops the joint where
    the braking model says, short of the limit by about one tick's travel. A
    joint whose effort cannot beat gravity has no braking room and trips as soon as it moves
    towards a limit. A joint already past a limit trips at once. Continuous joints and joints
    without limits are not watched.

    Args:
        braking: the braking model (:class:`~scara_pin.safety.Braking`), or the controller's
            model (a :class:`~scara_pin.Robot`), from which one is made with ``options``.
        **options: ``control_period``, ``latency``, ``brake_fraction`` for that
            :class:`~scara_pin.safety.Braking` (only with a robot).
    """

    name = "position"

    def __init__(self, braking: Braking | Robot, **options) -> None:
        if isinstance(braking, Robot):
            braking = Braking(braking, **options)
        elif not isinstance(braking, Braking):
            raise InvalidArgument(f"PositionGuard needs a Braking or a Robot, got {type(braking).__name__}")
        elif options:
            raise InvalidArgument(f"PositionGuard takes {sorted(options)} only with a Robot; the Braking has its own")
        self.braking = braking
        robot = braking.robot
        lower, upper = robot.position_lower, robot.position_upper
        self.joints = np.flatnonzero(np.isfinite(lower) & np.isfinite(upper))
        self._names = robot.joint_names
        self._count = len(self.joints)
        self._joint_list = self.joints.tolist()
        self._lower_list, self._upper_list = lower[self.joints].tolist(), upper[self.joints].tolist()
        self._period = braking.control_period
        self._last_stop = [0.0] * self._count

    def reset(self) -> None:
        """Forget the last tick's stopping distances."""
        self._last_stop = [0.0] * self._count

    def braking_distance(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Each watched joint's distance to stop from velocity ``v`` at ``q`` [rad or m] (see :class:`Braking`)."""
        return self.braking.stopping_distance(q, v)[self.joints]

    def check(self, tick: TickView) -> Trip | None:
        """The trip this tick causes, if any (see :meth:`Guard.check`)."""
        if not tick.fresh or self._count == 0:
            return None
        positions = tick.position[self.joints].tolist()
        velocities = tick.v[self.joints].tolist()
        braking, period, last_stop = self.braking, self._period, self._last_stop
        distances: list[float] | None = None  # computed only for a joint moving towards a limit
        bounds: list[float] = []
        for i, (x, v, lower, upper) in enumerate(
            zip(positions, velocities, self._lower_list, self._upper_list, strict=True)
        ):
            if x > upper or x < lower:
                limit = upper if x > upper else lower
                return self._trip(tick, i, x, limit, f"position {x:.6g} is past the limit {limit:.6g}")
            if v == 0.0:
                last_stop[i] = 0.0
                continue
            limit = upper if v > 0.0 else lower
            if distances is None:
                exact, bound = braking.stopping_distances(tick.q, tick.v)
                distances, bounds = exact.tolist(), bound.tolist()
            speed = abs(v)
            stop = bounds[self._joint_list[i]]
            # The stop as it may be at the next tick: growing on as it grew (a joint speeding up, or
            # gravity leaving less effort), or back to the last tick's where it shrank (a measured
            # speed that ripples tick to tick, as a quantised encoder's difference does).
            previous = last_stop[i]
            last_stop[i] = stop
            next_stop = 2.0 * stop - previous if stop > previous else previous
            ahead = abs(limit - x)
            if ahead <= speed * period + next_stop:
                reason = (
                    f"position {x:.6g} moving at {v:.4g} is {ahead:.4g} from the limit {limit:.6g}; "
                    f"it stops in {distances[self._joint_list[i]]:.4g}"  # type: ignore[index]
                )
                return self._trip(tick, i, x, limit, reason)
        return None

    def _trip(self, tick: TickView, i: int, x: float, limit: float, reason: str) -> Trip:
        return Trip(self.name, reason, self._names[self.joints[i]], tick.t, x, limit)

    def describe(self) -> str:
        """One line for the pre-run summary."""
        braking = self.braking
        return (
            f"position: braking margin before the URDF limits of {len(self.joints)} joint(s) "
            f"({braking.brake_fraction:.0%} of the effort over gravity, {braking.latency * 1e3:.3g} ms latency)"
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
