"""References that need the arm's model to be built: tool paths, time-optimal and jerk-limited moves.

Every function here returns a :class:`~scara_pin.trajectories.Trajectory` in joint space, built
and checked once (IK, time scaling, the torque along the move), so controllers and simulations
take it like an LSPB.

The margins a time-optimal move leaves the controller: the planned torque (RNEA, gravity
included) may use :data:`scara_pin.feasibility.EFFORT_SHARE` (half) of each joint's effort limit
and each joint's speed :data:`VELOCITY_SHARE` of its velocity limit. The other half of the effort
is the sliding-mode law's: the gain rules (:mod:`scara_pin.tuning`) size its switching gain to
about twice the motion torque plus the gravity error of a 30 % model error, which fits in what
is left on the arms we tried. A faster move (a speed scale above 1 on a time-optimal move) eats
that room: the study in the README shows what that costs each controller.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from .errors import InvalidReference
from .feasibility import EFFORT_SHARE, check_sample_period, effort_demand, sample_count, speed_scale_to_fit
from .robot import Robot, is_real_number
from .trajectories import LSPB, Piecewise, Quintic, Trajectory
from .trajectories.jerk_limited import JerkLimited
from .trajectories.path import JointPath, PathTrajectory
from .trajectories.scaled import TimeScaled
from .trajectories.time_optimal import check_share, time_optimal_law
from .trajectories.tool_path import ToolPath, ToolWaypoint

__all__ = [
    "DEFAULT_TOOL_ACCELERATION",
    "DEFAULT_TOOL_ANGULAR_SPEED",
    "DEFAULT_TOOL_SPEED",
    "TIME_LAWS",
    "TOOL_LIMIT_RANGE",
    "VELOCITY_SHARE",
    "MoveCheck",
    "check_move",
    "jerk_limited_reference",
    "time_optimal_reference",
    "tool_path_reference",
]

TIME_LAWS = ("lspb", "quintic", "jerk-limited", "time-optimal")
"""Reference kinds: the time law along the path (joint line or tool path)."""

VELOCITY_SHARE = 0.9
"""Largest share of a joint's velocity limit a time-optimal move or a tool path's time law may use."""

DEFAULT_TOOL_SPEED = 0.25
"""Default cruise speed of the tool along a tool path [m/s]."""

DEFAULT_TOOL_ACCELERATION = 1.0
"""Default acceleration of the tool along a tool path [m/s^2]."""

DEFAULT_TOOL_ANGULAR_SPEED = 1.0
"""Default angular speed of the tool along a tool path [rad/s] (its acceleration: the same ramp time)."""

TOOL_LIMIT_RANGE = (1e-6, 1e4)
"""Allowed tool speeds [m/s, rad/s] and accelerations [m/s^2]: what a move can be timed with."""


class MoveCheck(NamedTuple):
    """What a planned move asks of the motors, sampled at the control period by RNEA.

    Attributes:
        duration: [s].
        effort_share: the largest ``|tau_i| / effort_limit_i`` along the move.
        velocity_share: the largest ``|v_i| / velocity_limit_i``.
        position_jump: the largest step of a joint position between two samples 1 us apart at
            the joins of the move's pieces [rad or m] (a continuity check).
        velocity_jump: the same for the velocity [rad/s or m/s].
    """

    duration: float
    effort_share: float
    velocity_share: float
    position_jump: float
    velocity_jump: float


def check_move(robot: Robot, trajectory: Trajectory, sample_period: float = 1e-3) -> MoveCheck:
    """Torque and speed of ``trajectory`` sampled every ``sample_period`` [s], and its continuity."""
    demand = effort_demand(robot, trajectory, sample_period=sample_period)
    count = sample_count(robot, trajectory.duration, sample_period)
    times = np.linspace(0.0, trajectory.duration, count)
    samples = trajectory.sample_many(times)
    velocity = float(np.max(np.abs(samples.v) / np.asarray(robot.velocity_limit)))
    joins = [0.0, trajectory.duration, *_joins(trajectory)]
    before = trajectory.sample_many(np.array(joins) - 1e-6)
    after = trajectory.sample_many(np.array(joins) + 1e-6)
    return MoveCheck(
        duration=trajectory.duration,
        effort_share=float(demand.share.max()),
        velocity_share=velocity,
        position_jump=float(np.abs(after.q - before.q).max()),
        velocity_jump=float(np.abs(after.v - before.v).max()),
    )


def _joins(trajectory: Trajectory) -> list[float]:
    if isinstance(trajectory, TimeScaled):
        return [t / trajectory.speed for t in _joins(trajectory.original)]
    if isinstance(trajectory, Piecewise):
        return [float(t) for t in trajectory._offsets[1:-1]]
    return []


def time_optimal_reference(
    robot: Robot,
    paths: Sequence[JointPath],
    *,
    effort_share: float = EFFORT_SHARE,
    velocity_share: float = VELOCITY_SHARE,
    sample_period: float = 1e-3,
) -> Trajectory:
    """The fastest rest-to-rest move along each of ``paths`` in turn, within the shares.

    TOPP-RA keeps the torque within ``effort_share`` at its grid points; the move is then
    sampled every ``sample_period`` [s] by RNEA and, where a sample between grid points needs more
    (collocation is exact only at the grid), slowed by the least factor that fits
    (:func:`scara_pin.feasibility.speed_scale_to_fit`).

    Raises:
        InvalidReference: no paths, a share outside (0, 1], a ``sample_period`` that is not a
            finite number > 0, a path that does not move, or no move fits (the message says what
            binds).
    """
    effort_share = check_share("effort_share", effort_share)
    velocity_share = check_share("velocity_share", velocity_share)
    check_sample_period(sample_period)  # before TOPP-RA runs
    if not paths:
        raise InvalidReference("a time-optimal move needs at least one path; got none")
    segments: list[Trajectory] = []
    for path in paths:
        optimal = PathTrajectory(path, time_optimal_law(robot, path, effort_share, velocity_share))
        segment: Trajectory = optimal
        speed = 1.0
        for _ in range(3):  # a slower move is sampled more densely: check it again
            fit, binding = speed_scale_to_fit(robot, segment, effort_share, velocity_share, sample_period)
            if fit >= 1.0:
                break
            if fit <= 0.0:
                raise InvalidReference(f"no move along this path keeps the torque within {effort_share:.0%}: {binding}")
            speed *= fit * (1 - 1e-9)
            segment = TimeScaled(optimal, speed)
        segments.append(segment)
    return segments[0] if len(segments) == 1 else Piecewise(segments)


def jerk_limited_reference(points, max_velocity, acceleration, jerk, robot: Robot) -> Trajectory:
    """Rest-to-rest jerk-limited moves (Ruckig) through joint ``points`` in turn (at least two)."""
    if len(points) < 2:
        raise InvalidReference(
            f"a jerk-limited reference needs at least two points (start and goal), got {len(points)}"
        )
    segments = [JerkLimited(a, b, max_velocity, acceleration, jerk, robot=robot) for a, b in itertools.pairwise(points)]
    return segments[0] if len(segments) == 1 else Piecewise(segments)


def tool_path_reference(
    robot: Robot,
    start,
    waypoints: Sequence[ToolWaypoint],
    kind: str,
    *,
    tool_speed: float = DEFAULT_TOOL_SPEED,
    tool_acceleration: float = DEFAULT_TOOL_ACCELERATION,
    tool_angular_speed: float = DEFAULT_TOOL_ANGULAR_SPEED,
    effort_share: float = EFFORT_SHARE,
    sample_period: float = 1e-3,
    frame: int | None = None,
) -> Trajectory:
    """A tool path (:class:`~scara_pin.trajectories.tool_path.ToolPath`) with a time law per segment.

    ``lspb`` and ``quintic`` run each segment's parameter with the tool's speed and acceleration
    limits (linear and angular, the slower decides), slowed further where a joint would pass
    :data:`VELOCITY_SHARE` of its velocity limit; ``time-optimal`` runs it as fast as the torque
    and velocity shares allow. ``frame``: the tool frame's index (default: the robot's tool).
    """
    for name, value, unit in (
        ("tool_speed", tool_speed, "m/s"),
        ("tool_acceleration", tool_acceleration, "m/s^2"),
        ("tool_angular_speed", tool_angular_speed, "rad/s"),
    ):
        low, high = TOOL_LIMIT_RANGE
        if not (is_real_number(value) and math.isfinite(value) and low <= value <= high):
            raise InvalidReference(f"{name} must be a number in [{low:g}, {high:g}] [{unit}], got {value!r}")
    effort_share = check_share("effort_share", effort_share)
    check_sample_period(sample_period)
    tool_path = ToolPath(robot, start, waypoints, frame)
    if kind == "time-optimal":
        return time_optimal_reference(
            robot, [s.path for s in tool_path.segments], effort_share=effort_share, sample_period=sample_period
        )
    if kind not in ("lspb", "quintic"):
        raise InvalidReference(f"a tool path's time law must be one of lspb, quintic, time-optimal; got {kind!r}")
    law_class = LSPB if kind == "lspb" else Quintic
    ramp = tool_speed / tool_acceleration  # the time the tool takes to reach its speed [s]
    velocity_limit = VELOCITY_SHARE * np.asarray(robot.velocity_limit, dtype=float)
    segments: list[Trajectory] = []
    for segment in tool_path.segments:
        bounds = []
        if segment.length > 0:
            bounds.append(tool_speed / segment.length)
        if segment.angle > 0:
            bounds.append(tool_angular_speed / segment.angle)
        slope = np.abs(segment.path(np.linspace(0.0, 1.0, 4 * segment.path.u.size), 1)).max(axis=0)
        moving = slope > 0
        if moving.any():
            bounds.append(float(np.min(velocity_limit[moving] / slope[moving])))
        path_speed = min(bounds)
        law = law_class([0.0], [1.0], path_speed, path_speed / ramp)
        segments.append(PathTrajectory(segment.path, law))
    return segments[0] if len(segments) == 1 else Piecewise(segments)
