"""What a guard sees of a tick, what it reports when it trips, and the guard interface.

A guard is a small object, one per condition, that looks at one tick of the control loop (the
measured state, the reference, the law's torque) and either passes it or trips. A trip is a
value, :class:`Trip`, not an exception: the loop switches to its safe state, logs the trip and
carries on commanding the safe state until the user resets it.
"""

from __future__ import annotations

import abc
from typing import ClassVar, NamedTuple

import numpy as np

from ..trajectories import Reference

__all__ = ["Guard", "TickView", "Trip"]


class TickView(NamedTuple):
    """What one tick of the loop saw, as the guards get it.

    Attributes:
        t: the measured time since the run started [s].
        dt: time since the previous fresh state [s] (the control period at the first tick).
        fresh: whether a new state arrived this tick (False: the loop has only the last one).
        q: the measured configuration (size nq), the last one when not fresh.
        position: joint coordinates of ``q`` (size nv) [rad or m].
        v: the measured or estimated joint velocity (size nv) [rad/s or m/s].
        reference: the desired motion at ``t``.
        torque: the law's torque this tick [N m or N] (size nv), None where the law was not run
            or refused the state (a non-finite torque).
        last_torque: the torque written at the previous tick (zeros before the first).
    """

    t: float
    dt: float
    fresh: bool
    q: np.ndarray
    position: np.ndarray
    v: np.ndarray
    reference: Reference
    torque: np.ndarray | None
    last_torque: np.ndarray


class Trip(NamedTuple):
    """A guard's verdict that the loop must stop following the law.

    Attributes:
        guard: the guard's name (``position``, ``velocity``, ``tracking``, ``stale``, ``finite``, ...).
        reason: one line saying what was seen.
        joint: the joint concerned, or None (a stale state concerns every joint).
        t: the tick's measured time [s].
        value: the measured value that tripped (position, velocity, error ...) in joint units.
        limit: the bound it crossed, in the same units.
    """

    guard: str
    reason: str
    joint: str | None
    t: float
    value: float
    limit: float

    def __str__(self) -> str:
        where = f" on joint {self.joint}" if self.joint is not None else ""
        return f"{self.guard} guard tripped at t={self.t:.4f} s{where}: {self.reason}"

    def as_dict(self) -> dict:
        """Plain data (saved with a run's log)."""
        return {
            "guard": self.guard,
            "reason": self.reason,
            "joint": self.joint,
            "t": self.t,
            "value": self.value,
            "limit": self.limit,
        }


class Guard(abc.ABC):
    """One safety condition. :meth:`check` is a function of the tick and the guard's own state.

    Subclasses set :attr:`name` and implement :meth:`check`; a guard that shapes the torque
    rather than (or before) tripping overrides :meth:`limit`.
    """

    name: ClassVar[str] = "guard"

    def reset(self) -> None:  # noqa: B027 (a guard without state keeps this)
        """Forget what the last run left (called when a run starts and when a trip is reset)."""

    def limit(self, tick: TickView, torque: np.ndarray) -> np.ndarray:
        """The torque to write instead of ``torque`` (default: unchanged)."""
        return torque

    @abc.abstractmethod
    def check(self, tick: TickView) -> Trip | None:
        """A :class:`Trip` when this tick breaks the guard's condition, else None."""

    def describe(self) -> str:
        """One line: what the guard watches and its bound (for the pre-run summary)."""
        return self.name
