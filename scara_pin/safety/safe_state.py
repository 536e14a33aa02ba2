"""What the loop commands once a guard has tripped."""

from __future__ import annotations

import enum

import numpy as np

from ..errors import InvalidArgument
from ..robot import Robot
from .braking import Braking, BrakingPlan

__all__ = ["SafeCommand", "SafeState"]


class SafeState(enum.Enum):
    """The safe states a trip puts the loop in.

    * ``DAMPING``: braked and held, gravity compensated: from the first state after the trip,
      every joint follows the stop its :class:`~scara_pin.safety.Braking` plans (the deceleration
      the position guard assumes, within the effort limits), then is held where it stopped by the
      plan's damped feedback. For drives that hold the arm only while torque is commanded.
    * ``ZERO``: zero torque, for drives that brake themselves when the command stops.
    """

    DAMPING = "damping"
    ZERO = "zero"

    @classmethod
    def parse(cls, value: SafeState | str) -> SafeState:
        """The safe state named ``value``, or InvalidArgument listing them."""
        try:
            return cls(value)
        except ValueError:
            raise InvalidArgument(f"unknown safe state {value!r}; known: {[s.value for s in cls]}") from None


class SafeCommand:
    """The torque of a :class:`SafeState`, tick by tick after a trip.

    The braking state plans its stop at the first state with a known velocity after
    :meth:`reset` (the loop resets it at each trip) and follows that plan from then on. A state
    whose velocity is unknown (None or not finite) gets gravity held at ``q``; a torque that
    would not be finite (a non-finite ``q``) is zero: nothing non-finite is ever commanded.

    Args:
        robot: the controller's model (gravity, inertia, effort limits).
        state: the safe state.
        braking: the braking model (the position guard's, so that both agree); default a
            :class:`~scara_pin.safety.Braking` for ``control_period`` with its default latency.
        control_period: the loop's period [s] (only without ``braking``).
    """

    def __init__(
        self,
        robot: Robot,
        state: SafeState | str = SafeState.DAMPING,
        *,
        braking: Braking | None = None,
        control_period: float = 1e-3,
    ) -> None:
        self.state = SafeState.parse(state)
        if braking is None:
            braking = Braking(robot, control_period=control_period)
        elif not isinstance(braking, Braking):
            raise InvalidArgument(f"braking must be a scara_pin.safety Braking, got {type(braking).__name__}")
        elif braking.robot.joint_names != robot.joint_names:
            raise InvalidArgument(
                f"the braking model's joints {list(braking.robot.joint_names)} differ from {list(robot.joint_names)}"
            )
        self.braking = braking
        self._zero = np.zeros(robot.nv)
        self.plan: BrakingPlan | None = None
        self._last: tuple[float, np.ndarray] | None = None

    def reset(self) -> None:
        """Forget the plan: the next state with a velocity plans a new stop (the loop calls this at a trip)."""
        self.plan = None
        self._last = None

    def torque(self, t: float, q: np.ndarray, v: np.ndarray | None) -> np.ndarray:
        """The safe torque at time ``t`` [s] for the measured ``q`` moving at ``v`` (None: unknown)."""
        if self.state is SafeState.ZERO or not np.isfinite(q).all():
            return self._zero.copy()
        braking = self.braking
        if v is None or not np.isfinite(v).all():
            tau = braking.hold(q)
        else:
            if self.plan is None:
                self.plan = braking.plan(t, q, v)
            position = braking.robot.coordinates(q)
            damped = v
            if self._last is not None and t > self._last[0]:
                # The positions' difference: it lags a drive's filtered velocity less.
                damped = braking.robot.position_error(q, self._last[1]) / (t - self._last[0])
            self._last = (t, position)
            tau = braking.torque(self.plan, t, q, v, damped)
        return tau if np.isfinite(tau).all() else self._zero.copy()

    def hold(self, q: np.ndarray | None) -> np.ndarray:
        """The one command a run ends on after a fault: gravity held at ``q``.

        Zero torque for ``ZERO``, and when ``q`` is None or not finite.
        """
        if self.state is SafeState.ZERO or q is None or not np.isfinite(q).all():
            return self._zero.copy()
        tau = self.braking.hold(q)
        return tau if np.isfinite(tau).all() else self._zero.copy()
