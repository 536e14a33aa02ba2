"""An optional torque-rate limit for laws that switch hard (the paper's ``vs`` at 1 kHz)."""

from __future__ import annotations

import numpy as np

from ..controllers.base import per_joint_gain
from ..errors import InvalidGain
from .base import Guard, TickView, Trip

__all__ = ["TorqueRateLimit"]


class TorqueRateLimit(Guard):
    """Limits how fast the written torque may change: ``|u[k] - u[k-1]| <= rate dt``.

    It shapes the torque rather than tripping (a switching law held to a rate no longer chatters
    between its bounds every tick); with ``trip=True`` it trips instead when the law asks for more.

    Args:
        rate: the largest torque rate per joint (or one for all), > 0 [N m/s or N/s].
        joint_names: names for the trip message.
        trip: trip instead of limiting.
    """

    name = "torque-rate"

    def __init__(self, rate, joint_names, *, trip: bool = False) -> None:
        self._names = tuple(joint_names)
        try:
            self.rate = per_joint_gain("torque rate", rate, len(self._names))
        except InvalidGain as exc:
            raise InvalidGain(str(exc).replace("gain torque rate", "torque rate")) from None
        if not isinstance(trip, bool):
            raise InvalidGain(f"torque rate trip must be true or false, got {trip!r}")
        self.trip = trip

    def limit(self, tick: TickView, torque: np.ndarray) -> np.ndarray:
        """The torque held to the rate limit from the last written torque."""
        if self.trip:
            return torque
        step = self.rate * tick.dt
        return np.clip(torque, tick.last_torque - step, tick.last_torque + step)

    def check(self, tick: TickView) -> Trip | None:
        """The trip this tick causes, if any (see :meth:`Guard.check`)."""
        if not self.trip or tick.torque is None:
            return None
        change = np.abs(tick.torque - tick.last_torque)
        over = change > self.rate * tick.dt
        if not over.any():
            return None
        i = int(np.flatnonzero(over)[0])
        return Trip(
            self.name,
            f"torque change {change[i]:.4g} in {tick.dt:.4g} s exceeds {self.rate[i] * tick.dt:.4g}",
            self._names[i],
            tick.t,
            float(change[i] / tick.dt),
            float(self.rate[i]),
        )

    def describe(self) -> str:
        """One line for the pre-run summary."""
        action = "trips above" if self.trip else "limited to"
        return f"torque-rate: {action} {np.array2string(self.rate, precision=4)} per second"
