"""What the loop commands once a guard has tripped."""

from __future__ import annotations

import enum
import math

import numpy as np
import pinocchio as pin

from ..errors import InvalidArgument
from ..robot import Robot, is_real_number

__all__ = ["SafeCommand", "SafeState"]


class SafeState(enum.Enum):
    """The safe states a trip puts the loop in.

    * ``DAMPING``: gravity-compensated damping, ``tau = G(q) - H(q) v / T_d`` within the effort
      limits: the arm holds itself against gravity and every joint's velocity decays with the time
      constant ``T_d`` (the model's inertia makes the decay decoupled), as fast as the effort
      limits allow. For drives that hold the arm only while torque is commanded.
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
    """The torque of a :class:`SafeState` for a state.

    Args:
        robot: the controller's model (gravity, inertia, effort limits).
        state: the safe state.
        damping_time: ``T_d`` [s], > 0: the velocity decay's time constant (damping only).
    """

    def __init__(self, robot: Robot, state: SafeState | str = SafeState.DAMPING, *, damping_time=0.02) -> None:
        self.state = SafeState.parse(state)
        if not (is_real_number(damping_time) and 0 < damping_time < math.inf):
            raise InvalidArgument(f"damping_time must be a finite number > 0 [s], got {damping_time!r}")
        self.damping_time = float(damping_time)
        self._model, self._data = robot.model, robot.model.createData()
        self._limit = np.array(robot.effort_limit, dtype=float)
        self._zero = np.zeros(robot.nv)

    def torque(self, q: np.ndarray, v: np.ndarray | None) -> np.ndarray:
        """The safe torque at ``q`` moving at ``v`` (None: unknown, held against gravity only)."""
        if self.state is SafeState.ZERO:
            return self._zero.copy()
        deceleration = self._zero if v is None else -np.asarray(v, dtype=float) / self.damping_time
        # RNEA at zero velocity: H(q) a + G(q), the damping as a commanded deceleration.
        tau = pin.rnea(self._model, self._data, q, self._zero, deceleration)
        return np.clip(tau, -self._limit, self._limit)
