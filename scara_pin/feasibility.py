"""Can the motors make a move? Inverse dynamics along the reference against the effort limits.

:func:`effort_demand` runs RNEA (with gravity) on the reference every millisecond (at least 200
samples) and keeps each joint's peak torque and when it happens. A default move is slowed in time
until no joint needs more than :data:`EFFORT_SHARE` of its effort limit
(:func:`time_scale_to_fit`); a move the user gives is only reported.

Why half: the reference torque is what the law must produce on the nominal model. The sliding-mode
gain rules (:mod:`scara_pin.tuning`) put a switched term of about twice the motion torque plus the
gravity error of a 30 % model error on top of it, inside 90 % of the limit; with the move at half
the limit that fits on the arms we tried, where a move at 90 % would leave the switched term no
room and the loop saturates.

Slowing by a factor ``s`` (velocities / s, accelerations / s^2, duration x s) divides the motion
torque ``H a + C(q, v) v`` by ``s^2`` and leaves gravity as it is, so
``s^2 = max |tau - G| / (share * limit - |G|)`` over joints and samples fits the move.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .errors import InvalidReference
from .robot import Robot, is_real_number
from .trajectories import Trajectory

__all__ = [
    "EFFORT_SHARE",
    "EffortDemand",
    "check_sample_period",
    "effort_demand",
    "sample_count",
    "speed_scale_to_fit",
    "time_scale_to_fit",
]

EFFORT_SHARE = 0.5
"""Largest share of a joint's effort limit a default move may need (see the module docstring)."""

_SAMPLE_PERIOD = 1e-3
_MIN_SAMPLES = 200
_MAX_SAMPLES = 1e8
"""Most samples a check takes: RNEA in a Python loop, about 10 us each (1e8: a quarter of an hour)."""


class EffortDemand(NamedTuple):
    """Peak joint torques along a reference.

    Attributes:
        torque: largest ``|tau_i|`` (inverse dynamics with gravity) [N m or N].
        time: when each joint needs it [s].
        limit: the working effort limits (:meth:`scara_pin.Robot.working_limits`) [N m or N].
        motion: the same samples' largest ``|tau_i - G_i|`` [N m or N].
        gravity: largest ``|G_i|`` [N m or N].
    """

    torque: np.ndarray
    time: np.ndarray
    limit: np.ndarray
    motion: np.ndarray
    gravity: np.ndarray

    @property
    def share(self) -> np.ndarray:
        """Peak torque as a fraction of the effort limit, per joint."""
        return self.torque / self.limit

    def findings(self, joint_names, share: float = EFFORT_SHARE) -> list[str]:
        """One line per joint that needs more than ``share`` of its limit."""
        return [
            f"joint {joint_names[i]} needs {self.torque[i]:.4g} at t = {self.time[i]:.3f} s, "
            f"{self.share[i]:.0%} of its effort limit {self.limit[i]:.4g}"
            + (" (the motors cannot make this move)" if self.share[i] > 1 else "")
            for i in np.flatnonzero(self.share > share)
        ]


def check_sample_period(sample_period) -> float:
    """``sample_period`` as a float, or InvalidReference unless it is a finite number > 0 [s]."""
    if not (is_real_number(sample_period) and math.isfinite(sample_period) and sample_period > 0):
        raise InvalidReference(f"sample_period must be a finite number > 0 [s], got {sample_period!r}")
    return float(sample_period)


def sample_count(robot: Robot, duration: float, sample_period: float, minimum: int = 2) -> int:
    """Samples of a ``duration`` [s] move every ``sample_period`` [s] (at least ``minimum``), checked first.

    Raises:
        InvalidReference: ``sample_period`` is not a finite number > 0, or the samples (times, the
            reference and the torques along it) would need more than half of this machine's memory.
    """
    sample_period = check_sample_period(sample_period)
    ratio = duration / sample_period
    # times, q, v, a, torque and gravity per sample, float64 each; and Python's loop over them.
    needed = (ratio + 1) * 8 * (1 + 5 * robot.nv)
    available = _memory()
    if not math.isfinite(ratio) or ratio > _MAX_SAMPLES or needed > 0.5 * available:
        raise InvalidReference(
            f"a move of {duration:.4g} s checked every {sample_period:g} s is {ratio:.3g} samples, "
            f"about {needed / 2**30:.3g} GiB (at most {_MAX_SAMPLES:.0e} samples and half of this machine's "
            f"{available / 2**30:.3g} GiB): a shorter move (a larger speed scale) or a longer period"
        )
    return max(minimum, math.ceil(ratio) + 1)


def _memory() -> float:
    from .simulation import physical_memory  # the same measure the run's own size check uses

    return physical_memory()


def effort_demand(robot: Robot, reference: Trajectory, sample_period: float = _SAMPLE_PERIOD) -> EffortDemand:
    """Inverse dynamics (RNEA, gravity included) along ``reference``, sampled every ``sample_period`` [s] (1 ms).

    Raises:
        InvalidReference: see :func:`sample_count` (checked before anything is sampled).
    """
    count = sample_count(robot, reference.duration, sample_period, _MIN_SAMPLES)
    times = np.linspace(0.0, reference.duration, count)
    samples = reference.sample_many(times)
    model, data = robot.model, robot.model.createData()
    torque = np.empty((count, robot.nv))
    gravity = np.empty((count, robot.nv))
    for k in range(count):
        q = robot.configuration(samples.q[k])
        torque[k] = pin.rnea(model, data, q, samples.v[k], samples.a[k])
        gravity[k] = pin.computeGeneralizedGravity(model, data, q)
    magnitude = np.abs(torque)
    peak = magnitude.argmax(axis=0)
    columns = np.arange(robot.nv)
    return EffortDemand(
        torque=magnitude[peak, columns],
        time=times[peak],
        limit=np.array(robot.working_limits().effort),
        motion=np.abs(torque - gravity).max(axis=0),
        gravity=np.abs(gravity).max(axis=0),
    )


def time_scale_to_fit(
    robot: Robot, reference: Trajectory, share: float = EFFORT_SHARE, sample_period: float = _SAMPLE_PERIOD
) -> float:
    """The factor ``s >= 1`` by which slowing ``reference`` keeps every joint within ``share``.

    Returns ``math.inf`` where gravity alone needs more than ``share`` of a joint's effort.
    """
    demand = effort_demand(robot, reference, sample_period)
    if np.all(demand.share <= share):
        return 1.0
    room = share * demand.limit - demand.gravity
    if np.any(room <= 0):
        return math.inf
    return max(1.0, math.sqrt(float(np.max(demand.motion / room))))


def speed_scale_to_fit(
    robot: Robot,
    trajectory: Trajectory,
    share: float = EFFORT_SHARE,
    velocity_share: float = 1.0,
    sample_period: float = _SAMPLE_PERIOD,
) -> tuple[float, str]:
    """The largest speed scale ``k`` keeping every joint's torque and speed within the shares; what binds.

    At speed ``k`` the same path point needs ``G(q) + k^2 (tau - G(q))`` (velocities scale by
    ``k``, accelerations by ``k^2``, so ``H a + C(q, v) v`` by ``k^2``): sampling the planned move
    once at the control period, ``k^2`` is the least, over samples and joints, of the room
    ``(+-share limit - G) / (tau - G)`` on the side the motion torque pushes.
    """
    count = sample_count(robot, trajectory.duration, sample_period)
    for name, value in (("share", share), ("velocity_share", velocity_share)):
        # A share above 1 is a question this answers (how fast would need that much); 0 or less is not.
        if not (is_real_number(value) and math.isfinite(value) and value > 0):
            raise InvalidReference(f"{name} must be a finite number > 0 (a share of the URDF's limit), got {value!r}")
    samples = trajectory.sample_many(np.linspace(0.0, trajectory.duration, count))
    model, data = robot.model, robot.model.createData()
    torque, gravity = np.empty((count, robot.nv)), np.empty((count, robot.nv))
    for k in range(count):
        q = robot.configuration(samples.q[k])
        torque[k] = pin.rnea(model, data, q, samples.v[k], samples.a[k])
        gravity[k] = pin.computeGeneralizedGravity(model, data, q)
    bound = share * np.asarray(robot.effort_limit, dtype=float)
    if np.any(np.abs(gravity) > bound):
        joint = robot.joint_names[int(np.argmax((np.abs(gravity) / bound).max(axis=0)))]
        return 0.0, f"gravity on {joint}"
    motion = torque - gravity
    pushing = np.abs(motion) > 1e-12 * bound
    room = np.where(pushing, (np.sign(motion) * bound - gravity) / np.where(pushing, motion, 1.0), np.inf)
    by_effort = np.sqrt(room.min(axis=0))
    peak_speed = np.abs(samples.v).max(axis=0)
    velocity_bound = velocity_share * np.asarray(robot.velocity_limit, dtype=float)
    by_velocity = np.where(peak_speed > 0, velocity_bound / np.where(peak_speed > 0, peak_speed, 1.0), np.inf)
    effort_joint, velocity_joint = int(np.argmin(by_effort)), int(np.argmin(by_velocity))
    if by_effort[effort_joint] <= by_velocity[velocity_joint]:
        return float(by_effort[effort_joint]), f"effort of {robot.joint_names[effort_joint]}"
    return float(by_velocity[velocity_joint]), f"velocity of {robot.joint_names[velocity_joint]}"
