"""A scenario's reference: the spec it is given, its defaults, and the plan checked against the effort limits."""

from __future__ import annotations

import dataclasses
import itertools
import math
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from .. import paper
from ..errors import InvalidScenario
from ..feasibility import EFFORT_SHARE, effort_demand, time_scale_to_fit
from ..planning import jerk_limited_reference, time_optimal_reference, tool_path_reference
from ..robot import JointKind, Robot
from ..trajectories import LSPB, Piecewise, Quintic, Trajectory
from ..trajectories.path import JointPath
from ..trajectories.scaled import TimeScaled
from ..trajectories.tool_path import ToolWaypoint
from ..tuning import is_paper_scara

if TYPE_CHECKING:
    from .model import Scenario

__all__ = ["ReferencePlan", "ReferenceSpec", "default_reference"]

TRAJECTORY_KINDS = {"lspb": LSPB, "quintic": Quintic}


DEFAULT_SPEED_FRACTION = 0.25
"""Default cruise velocity as a fraction of each joint's URDF velocity limit."""


DEFAULT_ACCELERATION_RATE = 0.5
"""Default acceleration as velocity limit times this rate [1/s]: the cruise speed in half a second."""


DEFAULT_TRAVEL_FRACTION = 0.25
"""Default travel of each joint as a fraction of its range (at most 2 pi)."""


DEFAULT_JERK_RATE = 10.0
"""Default jerk of a jerk-limited move as acceleration times this rate [1/s]: full acceleration in 0.1 s."""


@dataclasses.dataclass(frozen=True)
class ReferenceSpec:
    """The desired motion; ``None`` fields take the robot's defaults.

    Attributes:
        kind: the time law: ``"lspb"``, ``"quintic"``, ``"jerk-limited"`` (Ruckig; joint moves) or
            ``"time-optimal"`` (TOPP-RA within half the effort limits; see :mod:`scara_pin.planning`).
        start: start joint coordinates [rad or m].
        goal: goal joint coordinates; or give ``waypoints`` or ``tool_path`` instead.
        waypoints: points visited in turn after ``start``, each a full joint vector.
        max_velocity: scalar or per joint [rad/s or m/s].
        acceleration: scalar or per joint [rad/s^2 or m/s^2].
        jerk: scalar or per joint [rad/s^3 or m/s^3] (``jerk-limited``).
        tool_path: tool poses visited in turn after the start's, each
            :class:`~scara_pin.trajectories.tool_path.ToolWaypoint` (``position``, ``orientation``, ``via``).
        tool_speed: the tool's cruise speed along a tool path [m/s].
        tool_acceleration: the tool's acceleration along a tool path [m/s^2].
        tool_angular_speed: the tool's angular speed along a tool path [rad/s].
        speed_scale: the move as planned run this many times as fast (the speed study's scale).
    """

    kind: str = "lspb"
    start: tuple[float, ...] | None = None
    goal: tuple[float, ...] | None = None
    waypoints: tuple[tuple[float, ...], ...] | None = None
    max_velocity: Any = None
    acceleration: Any = None
    jerk: Any = None
    tool_path: tuple[ToolWaypoint, ...] | None = None
    tool_speed: float | None = None
    tool_acceleration: float | None = None
    tool_angular_speed: float | None = None
    speed_scale: float = 1.0


class ReferencePlan(NamedTuple):
    """The reference of a scenario and what checking it against the effort limits found.

    Attributes:
        trajectory: the reference to follow.
        time_scale: how much a default move was slowed (1: not at all).
        findings: what to tell the user before the run.
        planned: the move before the speed scale (the controller's gains are derived from it);
            ``None``: the same as ``trajectory``.
    """

    trajectory: Trajectory
    time_scale: float
    findings: tuple[str, ...]
    planned: Trajectory | None = None


def plan_reference(scenario: Scenario, robot: Robot) -> ReferencePlan:
    """See :meth:`Scenario.plan_reference`."""
    plan = plan_at_speed_one(scenario, robot)
    speed = scenario.reference.speed_scale
    if speed == 1.0:
        return plan
    scaled = TimeScaled(plan.trajectory, speed)
    findings = effort_demand(robot, scaled, scenario.control_period).findings(robot.joint_names)
    return ReferencePlan(
        scaled,
        plan.time_scale,
        (*plan.findings, *(f"the reference at speed x{speed:g}: {line}" for line in findings)),
        plan.trajectory,
    )


def plan_at_speed_one(scenario: Scenario, robot: Robot) -> ReferencePlan:
    """The reference at speed x1 (before ``reference.speed_scale``), slowed to fit if defaulted."""
    trajectory = build_trajectory(scenario, robot, 1.0)
    spec = scenario.reference
    if spec.kind == "time-optimal":
        return ReferencePlan(trajectory, 1.0, ())
    if spec.tool_path is not None:
        defaulted_speed = spec.tool_speed is None or spec.tool_acceleration is None
    else:
        defaulted_speed = spec.max_velocity is None or spec.acceleration is None
    if defaulted_speed and not is_paper_scara(robot):
        scale = time_scale_to_fit(robot, trajectory)
        if not math.isfinite(scale):
            demand = effort_demand(robot, trajectory)
            weak = [robot.joint_names[i] for i in np.flatnonzero(demand.gravity >= EFFORT_SHARE * demand.limit)]
            return ReferencePlan(
                trajectory,
                1.0,
                (f"gravity alone needs more than {EFFORT_SHARE:.0%} of the effort of {weak}: move not slowed",),
            )
        if scale > 1.0:
            trajectory = build_trajectory(scenario, robot, scale)
            return ReferencePlan(
                trajectory,
                scale,
                (f"default move slowed x{scale:.2f} to need at most {EFFORT_SHARE:.0%} of each joint's effort",),
            )
        return ReferencePlan(trajectory, 1.0, ())
    findings = effort_demand(robot, trajectory).findings(robot.joint_names)
    return ReferencePlan(trajectory, 1.0, tuple(f"the reference: {line}" for line in findings))


def build_trajectory(scenario: Scenario, robot: Robot, time_scale: float) -> Trajectory:
    """The reference with defaulted velocity and acceleration slowed by ``time_scale``."""
    spec = scenario.reference
    paper_move = spec.start is None and spec.goal is None and spec.waypoints is None and spec.tool_path is None
    if is_paper_scara(robot) and paper_move:
        defaults = paper.PAPER_REFERENCE
    else:
        defaults = default_reference(robot)
    start = spec.start if spec.start is not None else defaults["start"]
    if spec.tool_path is not None:
        if spec.goal is not None or spec.waypoints is not None:
            raise InvalidScenario("give one of reference.goal, reference.waypoints, reference.tool_path")
        speeds = {
            name: getattr(spec, name) / scale
            for name, scale in (
                ("tool_speed", time_scale),
                ("tool_acceleration", time_scale**2),
                ("tool_angular_speed", time_scale),
            )
            if getattr(spec, name) is not None
        }
        return tool_path_reference(
            robot,
            start,
            spec.tool_path,
            spec.kind,
            sample_period=scenario.control_period,
            frame=robot.frame_id(scenario.tool_frame),  # the path is the reported frame's
            **speeds,
        )
    if spec.waypoints is not None:
        if spec.goal is not None:
            raise InvalidScenario("give either reference.goal or reference.waypoints, not both")
        points = [start, *spec.waypoints]
    else:
        points = [start, spec.goal if spec.goal is not None else defaults["goal"]]
    max_velocity = spec.max_velocity if spec.max_velocity is not None else defaults["max_velocity"]
    acceleration = spec.acceleration if spec.acceleration is not None else defaults["acceleration"]
    jerk = spec.jerk if spec.jerk is not None else DEFAULT_JERK_RATE * np.asarray(acceleration, dtype=float)
    if time_scale != 1.0:
        max_velocity = np.asarray(max_velocity, dtype=float) / time_scale
        acceleration = np.asarray(acceleration, dtype=float) / time_scale**2
    if spec.kind == "time-optimal":
        for index, (a, b) in enumerate(itertools.pairwise(points), start=1):
            LSPB(a, b, 1.0, 1.0, robot=robot)  # the same checks of the points as every kind
            if np.array_equal(np.asarray(a, dtype=float), np.asarray(b, dtype=float)):
                raise InvalidScenario(f"reference segment {index} has zero length: it ends where it starts")
        paths = [JointPath([0.0, 1.0], [a, b]) for a, b in itertools.pairwise(points)]
        return time_optimal_reference(robot, paths, sample_period=scenario.control_period)
    if spec.kind == "jerk-limited":
        return jerk_limited_reference(points, max_velocity, acceleration, np.asarray(jerk) / time_scale**3, robot)
    kind = TRAJECTORY_KINDS[spec.kind]
    segments = [kind(a, b, max_velocity, acceleration, robot=robot) for a, b in itertools.pairwise(points)]
    if len(segments) == 1:
        return segments[0]
    return Piecewise(segments)


def default_reference(robot: Robot) -> dict[str, Any]:
    """A safe point-to-point move derived from the URDF's limits.

    Start at the middle of each joint's range (zero for continuous joints); move each joint by
    :data:`DEFAULT_TRAVEL_FRACTION` of its range (at most 2 pi), alternating direction from
    joint to joint; cruise at :data:`DEFAULT_SPEED_FRACTION` of the velocity limit and
    accelerate at :data:`DEFAULT_ACCELERATION_RATE` times it. The velocity limits are the working
    ones (:meth:`scara_pin.Robot.working_limits`: a placeholder such as 50000 rad/s is replaced).
    """
    lower, upper = np.asarray(robot.position_lower), np.asarray(robot.position_upper)
    continuous = np.array([k is JointKind.CONTINUOUS for k in robot.joint_kinds])
    start = np.where(continuous, 0.0, 0.5 * (np.where(continuous, 0.0, lower) + np.where(continuous, 0.0, upper)))
    span = np.where(continuous, 2 * np.pi, np.minimum(upper - lower, 2 * np.pi))
    direction = np.where(np.arange(robot.nv) % 2 == 0, 1.0, -1.0)
    goal = start + direction * DEFAULT_TRAVEL_FRACTION * span
    velocity = robot.working_limits().velocity
    return {
        "start": start.tolist(),
        "goal": goal.tolist(),
        "max_velocity": (DEFAULT_SPEED_FRACTION * velocity).tolist(),
        "acceleration": (DEFAULT_ACCELERATION_RATE * velocity).tolist(),
    }
