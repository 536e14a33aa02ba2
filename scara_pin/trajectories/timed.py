"""A trajectory through points at given times: what a ``trajectory_msgs/JointTrajectory`` carries."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..errors import InvalidReference
from .base import Reference, Trajectory, _time, _times

if TYPE_CHECKING:
    from ..robot import Robot

__all__ = ["TimedPoints"]


class TimedPoints(Trajectory):
    """Joint points at given times, joined as ``joint_trajectory_controller`` joins them.

    Between two points the motion is the lowest-order polynomial that matches what the points
    give: linear in positions alone, cubic (Hermite) with velocities, quintic with velocities and
    accelerations. It passes through every point with the given velocity and acceleration; before
    ``times[0] = 0`` it holds the first point and after the last it rests on the last.

    Args:
        times: the points' times [s], from 0, strictly increasing (one point: a hold).
        positions: (points, n) joint coordinates [rad or m].
        velocities: (points, n) joint velocities, or None.
        accelerations: (points, n) joint accelerations, or None (needs velocities).
        robot: if given, every point must lie inside its position limits.

    Raises:
        InvalidReference: shapes, a time that does not increase or does not start at 0, a non-finite
            value, accelerations without velocities, or a point outside the robot's limits.
    """

    def __init__(self, times, positions, velocities=None, accelerations=None, *, robot: Robot | None = None) -> None:
        times = _times(times)
        positions = np.asarray(positions, dtype=float)
        if positions.ndim != 2 or positions.shape[0] != times.size or positions.shape[0] == 0:
            raise InvalidReference(
                f"positions must be (points, joints) with one row per time ({times.size}), got {positions.shape}"
            )
        if times[0] != 0.0 or np.any(np.diff(times) <= 0):
            raise InvalidReference(f"times must start at 0 and increase strictly, got {times.tolist()}")
        if accelerations is not None and velocities is None:
            raise InvalidReference("accelerations need velocities too")
        rates = []
        for label, values in (("velocities", velocities), ("accelerations", accelerations)):
            if values is None:
                break
            values = np.asarray(values, dtype=float)
            if values.shape != positions.shape:
                raise InvalidReference(f"{label} must have the positions' shape {positions.shape}, got {values.shape}")
            rates.append(values)
        for label, values in (("positions", positions), *zip(("velocities", "accelerations"), rates, strict=False)):
            if not np.isfinite(values).all():
                raise InvalidReference(f"{label} must be finite")
        super().__init__(positions[0], positions[-1], robot)
        if robot is not None:
            outside = (positions < robot.position_lower) | (positions > robot.position_upper)
            if outside.any():
                point, joint = np.argwhere(outside)[0]
                raise InvalidReference(
                    f"point {point} puts joint {robot.joint_names[joint]} at {positions[point, joint]:g}, outside "
                    f"[{robot.position_lower[joint]:g}, {robot.position_upper[joint]:g}]"
                )
        self.times = times.copy()
        self.order = (1, 3, 5)[len(rates)]
        self._coefficients = _coefficients(positions, *rates, span=np.diff(times))
        self._span = np.diff(times)
        for array in (self.times, self._coefficients, self._span):
            array.flags.writeable = False

    @property
    def duration(self) -> float:
        """The last point's time [s]."""
        return float(self.times[-1])

    def sample(self, t: float) -> Reference:
        """The reference at time ``t`` [s]."""
        ref = self.sample_many(np.array([_time(t)]))
        return Reference(ref.q[0], ref.v[0], ref.a[0])

    def sample_many(self, times) -> Reference:
        """The reference at each of ``times`` [s], as (len(times), n) arrays."""
        times = _times(times)
        n = times.size
        if self._span.size == 0:  # one point: a hold
            return Reference(np.tile(self.start, (n, 1)), np.zeros((n, self.nv)), np.zeros((n, self.nv)))
        segment = np.clip(np.searchsorted(self.times, times, side="right") - 1, 0, self._span.size - 1)
        span = self._span[segment][:, None]
        s = np.clip((times - self.times[segment])[:, None] / span, 0.0, 1.0)
        c = self._coefficients[segment]  # (n, 6, nv)
        powers = s[:, :, None] ** np.arange(6)[None, None, :]  # (n, 1, 6)
        q = np.einsum("nik,nkj->nj", powers, c)
        dc = c[:, 1:] * np.arange(1, 6)[None, :, None]
        v = np.einsum("nik,nkj->nj", powers[:, :, :5], dc) / span
        ddc = dc[:, 1:] * np.arange(1, 5)[None, :, None]
        a = np.einsum("nik,nkj->nj", powers[:, :, :4], ddc) / span**2
        inside = ((times >= 0.0) & (times < self.duration))[:, None]
        return Reference(q, np.where(inside, v, 0.0), np.where(inside, a, 0.0))


def _coefficients(p: np.ndarray, *rates: np.ndarray, span: np.ndarray) -> np.ndarray:
    """Per segment, the power coefficients (segments, 6, n) in the normalised time s = (t - t_i) / span."""
    p0, p1 = p[:-1], p[1:]
    h = span[:, None]
    c = np.zeros((p0.shape[0], 6, p.shape[1]))
    c[:, 0] = p0
    dp = p1 - p0
    if not rates:
        c[:, 1] = dp
        return c
    v0, v1 = rates[0][:-1] * h, rates[0][1:] * h
    if len(rates) == 1:
        c[:, 1] = v0
        c[:, 2] = 3 * dp - 2 * v0 - v1
        c[:, 3] = -2 * dp + v0 + v1
        return c
    a0, a1 = rates[1][:-1] * h**2, rates[1][1:] * h**2
    c[:, 1] = v0
    c[:, 2] = a0 / 2
    c[:, 3] = 10 * dp - 6 * v0 - 4 * v1 - (3 * a0 - a1) / 2
    c[:, 4] = -15 * dp + 8 * v0 + 7 * v1 + (3 * a0 - 2 * a1) / 2
    c[:, 5] = 6 * dp - 3 * v0 - 3 * v1 - (a0 - a1) / 2
    return c
