"""Guards on the state itself: it must keep coming (stale-state watchdog) and be finite."""

from __future__ import annotations

import math

import numpy as np

from ..errors import InvalidArgument
from .base import Guard, TickView, Trip

__all__ = ["FiniteGuard", "StaleStateGuard"]


class StaleStateGuard(Guard):
    """Trips when no fresh state has come for ``periods`` control periods in a row.

    A tick is stale when the driver had no new state for it (a read that timed out, or a state
    whose time stamp did not advance). In a loop paced by the driver each timed-out read is one
    period; in a fixed-rate loop each tick is.

    Args:
        periods: consecutive stale ticks that trip, a whole number >= 1 (default 3).
    """

    name = "stale"

    def __init__(self, periods: int = 3) -> None:
        if isinstance(periods, bool) or not isinstance(periods, int) or periods < 1:
            raise InvalidArgument(f"stale periods must be a whole number >= 1, got {periods!r}")
        self.periods = periods
        self._stale = 0

    def reset(self) -> None:
        """Forget the count of stale ticks."""
        self._stale = 0

    def check(self, tick: TickView) -> Trip | None:
        """The trip this tick causes, if any (see :meth:`Guard.check`)."""
        if tick.fresh:
            self._stale = 0
            return None
        self._stale += 1
        if self._stale < self.periods:
            return None
        return Trip(self.name, f"no fresh state for {self._stale} periods", None, tick.t, self._stale, self.periods)

    def describe(self) -> str:
        """One line for the pre-run summary."""
        return f"stale: no fresh state for {self.periods} periods"


class FiniteGuard(Guard):
    """Trips on a non-finite state (position or velocity) or a torque the law could not give."""

    name = "finite"

    def __init__(self, joint_names) -> None:
        self._names = tuple(joint_names)

    def check(self, tick: TickView) -> Trip | None:
        """The trip this tick causes, if any (see :meth:`Guard.check`)."""
        if not tick.fresh:
            return None
        # The sum of squares is the fast test (finite sums mean finite entries); it may overflow
        # on a large finite state, which the element-wise look below then clears.
        if tick.torque is not None and math.isfinite(np.dot(tick.v, tick.v) + np.dot(tick.position, tick.position)):
            return None
        for label, values in (("velocity", tick.v), ("position", tick.position)):
            bad = ~np.isfinite(values)
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                return Trip(self.name, f"the {label} is {values[i]}", self._names[i], tick.t, float(values[i]), 0.0)
        if tick.torque is None:
            return Trip(self.name, "the law gave no finite torque for this state", None, tick.t, float("nan"), 0.0)
        return None

    def describe(self) -> str:
        """One line for the pre-run summary."""
        return "finite: state and torque"
