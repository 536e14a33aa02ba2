"""Reference trajectories: the interface every profile implements, and the sampled reference."""

from __future__ import annotations

import abc
import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from ..errors import InvalidReference
from ..robot import is_real_number

if TYPE_CHECKING:
    from ..robot import Robot

__all__ = ["PointToPoint", "Reference", "Trajectory"]


class Reference(NamedTuple):
    """Desired joint motion at one instant (or, as 2-D arrays, at many).

    Attributes:
        q: desired joint coordinates [rad or m], size nv (one angle per continuous joint).
        v: desired joint velocities [rad/s or m/s].
        a: desired joint accelerations [rad/s^2 or m/s^2].
    """

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray


def _per_joint(name: str, value, size: int, *, positive: bool) -> np.ndarray:
    array = np.broadcast_to(np.asarray(value, dtype=float), (size,)).copy() if np.ndim(value) == 0 else None
    if array is None:
        array = np.asarray(value, dtype=float)
        if array.shape != (size,):
            raise InvalidReference(f"{name} must be a scalar or have {size} entries (one per joint), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise InvalidReference(f"{name} must be finite, got {array}")
    if positive and not np.all(array > 0):
        raise InvalidReference(f"{name} must be > 0 for every joint, got {array}")
    return array


def _time(t) -> float:
    """``t`` as a finite float, or InvalidReference."""
    if not is_real_number(t) or not math.isfinite(t):
        raise InvalidReference(f"time must be a finite number [s], got {t!r}")
    return float(t)


def _times(times) -> np.ndarray:
    """``times`` as a finite 1-D float array, or InvalidReference."""
    if isinstance(times, (str, bytes)):
        raise InvalidReference(f"times must be numbers [s], got {times!r}")
    try:
        array = np.asarray(times, dtype=float)
    except (TypeError, ValueError):
        raise InvalidReference("times must be numbers [s]") from None
    if array.ndim != 1:
        raise InvalidReference(f"times must be a 1-D sequence, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise InvalidReference("times must be finite (a NaN or inf was given)")
    return array


class Trajectory(abc.ABC):
    """A joint trajectory from ``start`` to ``goal`` over ``duration`` [s].

    The motion is right-continuous: at ``t = 0`` the move is starting (the first blend's
    acceleration), at ``t >= duration`` it is at rest on the goal; before ``t = 0`` it holds the
    start. :meth:`sample` and :meth:`sample_many` agree at every instant.

    Args:
        start: start joint coordinates, size n.
        goal: goal joint coordinates, size n.
        robot: if given, start and goal must lie inside its position limits.
    """

    def __init__(self, start, goal, robot: Robot | None = None) -> None:
        start = np.asarray(start, dtype=float).copy()
        goal = np.asarray(goal, dtype=float).copy()
        if start.ndim != 1 or start.shape != goal.shape or start.size == 0:
            raise InvalidReference(f"start and goal must be 1-D of equal size, got {start.shape} and {goal.shape}")
        if not (np.all(np.isfinite(start)) and np.all(np.isfinite(goal))):
            raise InvalidReference("start and goal must be finite")
        if robot is not None:
            if start.size != robot.nv:
                raise InvalidReference(f"{robot.name} has {robot.nv} joints; start and goal have {start.size}")
            for label, point in (("start", start), ("goal", goal)):
                outside = (point < robot.position_lower) | (point > robot.position_upper)
                if outside.any():
                    details = ", ".join(
                        f"{robot.joint_names[i]}={point[i]:g} not in [{robot.position_lower[i]:g}, "
                        f"{robot.position_upper[i]:g}]"
                        for i in np.flatnonzero(outside)
                    )
                    raise InvalidReference(f"{label} outside the joint limits: {details}")
        self._start = start
        self._goal = goal
        self._start.flags.writeable = False
        self._goal.flags.writeable = False
        self._delta = goal - start

    @property
    def start(self) -> np.ndarray:
        """Start joint coordinates (read-only)."""
        return self._start

    @property
    def goal(self) -> np.ndarray:
        """Goal joint coordinates (read-only)."""
        return self._goal

    @property
    def nv(self) -> int:
        """Number of joints."""
        return self._start.size

    @property
    @abc.abstractmethod
    def duration(self) -> float:
        """Time from start to goal [s]."""

    def sample(self, t: float) -> Reference:
        """The reference at time ``t`` [s].

        Raises:
            InvalidReference: ``t`` is not a finite number.
        """
        ref = self.sample_many(np.array([_time(t)], dtype=float))
        return Reference(ref.q[0], ref.v[0], ref.a[0])

    def __call__(self, t: float) -> Reference:
        """Same as :meth:`sample`."""
        return self.sample(t)

    @abc.abstractmethod
    def sample_many(self, times) -> Reference:
        """The reference at each of ``times`` [s], as arrays of shape (len(times), n)."""


class PointToPoint(Trajectory):
    """A rest-to-rest move whose joints share one normalised path ``s(t)`` from 0 to 1.

    The duration is the shortest that keeps every joint within ``max_velocity`` and
    ``acceleration`` (the slowest joint's), or a longer ``duration`` if given. A goal equal to the
    start is a hold, not a move: it rests on the start for ``duration`` (0 s if not given).

    Args:
        start: start joint coordinates, size n [rad or m].
        goal: goal joint coordinates, size n.
        max_velocity: velocity limit, scalar or per joint [rad/s or m/s], > 0.
        acceleration: acceleration limit, scalar or per joint [rad/s^2 or m/s^2], > 0.
        duration: optional longer duration [s]; shorter than the minimum is an error.
        robot: if given, start and goal must be inside its limits.
    """

    def __init__(
        self, start, goal, max_velocity, acceleration, *, duration: float | None = None, robot: Robot | None = None
    ) -> None:
        super().__init__(start, goal, robot)
        self.max_velocity = _per_joint("max_velocity", max_velocity, self.nv, positive=True)
        self.acceleration = _per_joint("acceleration", acceleration, self.nv, positive=True)
        self._distance = np.abs(self.goal - self.start)
        self.minimum_duration = float(self._joint_durations(self._distance).max())
        if duration is not None and not (is_real_number(duration) and math.isfinite(duration)):
            raise InvalidReference(f"duration must be a finite number [s] or None, got {duration!r}")
        if duration is None:
            duration = self.minimum_duration
        elif not duration >= self.minimum_duration * (1 - 1e-12):
            raise InvalidReference(
                f"duration {duration} s is shorter than the {self.minimum_duration:.6g} s these limits allow"
            )
        # A move of zero length (goal = start) is a hold: it lasts the duration given, else 0 s.
        self._hold = not np.any(self._distance > 0)
        self._duration = float(duration) if self._hold else max(float(duration), 1e-12)

    @property
    def duration(self) -> float:
        """Time from start to goal [s]."""
        return self._duration

    @abc.abstractmethod
    def _joint_durations(self, distance: np.ndarray) -> np.ndarray:
        """The shortest time each joint alone needs to travel ``distance`` within its limits."""

    @abc.abstractmethod
    def _path(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Normalised path s, ds/dt, d2s/dt2 per joint at times ``tau`` in [0, duration].

        Returns arrays of shape (len(tau), n); s goes from 0 to 1 for each joint.
        """

    def _path_at(self, t: float) -> tuple[list[float], list[float], list[float]]:
        """:meth:`_path` at one time ``t`` in [0, duration], per joint, as Python floats.

        The default goes through :meth:`_path`; profiles override it for a fast online ``sample``.
        """
        s, ds, dds = self._path(np.array([t]))
        return s[0].tolist(), ds[0].tolist(), dds[0].tolist()

    def sample(self, t: float) -> Reference:
        """The reference at time ``t`` [s] (fast path for a control loop).

        Raises:
            InvalidReference: ``t`` is not a finite number.
        """
        t = _time(t)
        if self._hold or t < 0.0 or t >= self.duration:
            return Reference(self._start.copy() if t < 0.0 else self._goal.copy(), np.zeros(self.nv), np.zeros(self.nv))
        s, ds, dds = self._path_at(t)
        delta = self._delta
        return Reference(self._start + np.array(s) * delta, np.array(ds) * delta, np.array(dds) * delta)

    def sample_many(self, times) -> Reference:
        """The reference at each of ``times`` [s], as arrays of shape (len(times), n)."""
        times = _times(times)
        if self._hold:
            rest = np.zeros((times.size, self.nv))
            return Reference(np.tile(self._start, (times.size, 1)), rest, rest.copy())
        tau = np.clip(times, 0.0, self.duration)
        s, ds, dds = self._path(tau)
        moving = ((times >= 0.0) & (times < self.duration))[:, None]
        delta = self._goal - self._start
        before, after = (times < 0.0)[:, None], (times >= self.duration)[:, None]
        return Reference(
            q=np.where(after, self._goal, np.where(before, self._start, self._start + s * delta)),
            v=np.where(moving, ds * delta, 0.0),
            a=np.where(moving, dds * delta, 0.0),
        )
