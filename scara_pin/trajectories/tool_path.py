"""Tool paths: straight lines and circular arcs between tool poses, turned into joint paths by IK.

A path starts where the tool is at the start joint coordinates and visits each
:class:`ToolWaypoint` in turn, stopping at each (a pick-and-place cell's linear moves without
blending): a straight line, or the circular arc through a ``via`` point. Along a segment the
position moves at a uniform rate of arc length and the orientation at a uniform rate of angle
(``R(u) = R0 exp(u log(R0^T R1))``), both with the segment parameter ``u`` in [0, 1].

The segment is solved by IK (:mod:`scara_pin.ik`, ``ik="dls"`` or ``"pink"``) at knots at most 1 mm and
1 mrad apart, each from the previous solution, so the arm stays on its starting branch (elbow up
stays elbow up); a cubic spline through the knots is the joint path. Everything that would make
the path impossible is found here, before any run, and named: a pose out of reach (the nearest
distance the arm gets), a segment that leaves the workspace on the way, a configuration near a
singularity (the joint whose motion the arm loses), a joint past its limit, a zero-length
segment, collinear arc points.

What a waypoint leaves out of the orientation: an arm of 6 joints or more keeps the orientation
it had at the previous pose (what a pick-and-place move expects); a smaller arm (a SCARA) leaves
it free, as it cannot hold an arbitrary orientation. A single number is a yaw (the angle about
the world z axis: a SCARA's wrist); three numbers are roll, pitch, yaw about the fixed x, y, z
axes [rad]. A position of two numbers keeps the start's height (a planar arm's task).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..errors import InvalidReference
from ..ik import (
    DEFAULT_IK_SOLVER,
    IKSolver,
    ToolTarget,
    make_solver,
    singular_direction,
    task_jacobian,
    tool_pose,
    tool_yaw,
)
from ..robot import Robot, is_real_number
from .path import JointPath

__all__ = ["MIN_SINGULAR_VALUE", "ToolPath", "ToolSegment", "ToolWaypoint"]

MIN_SINGULAR_VALUE = 0.01
"""Smallest singular value of the task Jacobian a path may pass [m/rad on position rows]: below
it the arm is near a singular configuration (a 0.25 m + 0.25 m SCARA at about 5 degrees of elbow)."""

_KNOT_SPACING = 1e-3
"""Largest distance between IK knots along a segment [m, and rad of orientation]."""

_MIN_KNOTS, _MAX_KNOTS = 16, 4000
_FAR = 1e3
"""A coordinate beyond this [m] is outside any arm's workspace (and would overflow its squares)."""
_MIN_LENGTH = 1e-6
"""A segment shorter than this in position [m] and angle [rad] has zero length."""


class ToolWaypoint(NamedTuple):
    """A pose the tool is to reach (see the module docstring for what is left out).

    Attributes:
        position: [x, y, z] or [x, y] (start height) in the world frame [m].
        orientation: ``None``, a yaw [rad], or [roll, pitch, yaw], each in [rad].
        via: a point the arc to this pose passes through ([x, y, z] or [x, y]); ``None`` for a line.
    """

    position: tuple[float, ...]
    orientation: float | tuple[float, ...] | None = None
    via: tuple[float, ...] | None = None


class ToolSegment(NamedTuple):
    """One solved segment.

    Attributes:
        path: the joint path of the segment.
        length: the tool's travel along it [m].
        angle: the tool's rotation along it [rad].
        targets: a function ``u -> ToolTarget``: the planned tool pose.
    """

    path: JointPath
    length: float
    angle: float
    targets: object


class ToolPath:
    """The joint paths of a tool path, solved and checked (see the module docstring).

    Args:
        robot: the arm.
        start: start joint coordinates [rad or m] (the tool starts where they put it).
        waypoints: the poses to visit, at least one.
        frame: the tool frame's index (default: :meth:`Robot.tool_frame`).
        ik: the IK solver, a name of :data:`scara_pin.ik.IK_SOLVERS`: ``"dls"`` (the default) or
            ``"pink"`` (joint limits held inside its QP, and a redundant arm pulled toward the
            ``start`` posture in the tool's null space; needs ``pip install scara_pin[ik]``), or
            a solver built by :func:`scara_pin.ik.make_solver` for this arm and frame.

    Raises:
        InvalidReference: an empty path, a bad waypoint, or a path the arm cannot follow.
        InvalidArgument: an unknown ``ik`` (the message lists the known ones).
        MissingDependency: ``ik="pink"`` without the ``ik`` extra.
    """

    def __init__(
        self,
        robot: Robot,
        start,
        waypoints: Sequence[ToolWaypoint],
        frame: int | None = None,
        ik: str | IKSolver = DEFAULT_IK_SOLVER,
    ) -> None:
        if isinstance(waypoints, (str, bytes)):
            raise InvalidReference(f"a tool path's waypoints must be a list of ToolWaypoint, got {waypoints!r}")
        if not waypoints:
            raise InvalidReference("a tool path needs at least one waypoint; got an empty path")
        for index, waypoint in enumerate(waypoints, start=1):
            if not isinstance(waypoint, ToolWaypoint):
                raise InvalidReference(
                    f"tool pose {index} must be a ToolWaypoint(position, orientation=None, via=None), got {waypoint!r}"
                )
        self.robot = robot
        if frame is None:
            frame = robot.tool_frame()
        elif (
            isinstance(frame, bool) or not isinstance(frame, (int, np.integer)) or not 0 <= frame < robot.model.nframes
        ):
            raise InvalidReference(
                f"frame must be a frame index in [0, {robot.model.nframes - 1}] (Robot.frame_id gives one), "
                f"got {frame!r}"
            )
        self.frame = int(frame)
        start = _numbers(start, "the start (joint coordinates [rad or m])")
        if start.shape != (robot.nv,) or not np.all(np.isfinite(start)):
            raise InvalidReference(f"the start must be {robot.nv} finite joint coordinates, got {start}")
        _check_limits(robot, start, "the start")
        self.start = start
        self.start_pose = tool_pose(robot, start, self.frame)
        if isinstance(ik, IKSolver):
            self.solver = ik
        else:
            self.solver = make_solver(ik, robot, self.frame, **({"posture": start} if ik == "pink" else {}))
        self.base, self.reach = workspace_sphere(robot, self.frame)
        height = float(self.start_pose.translation[2])
        segments = []
        coordinates = start
        for index, waypoint in enumerate(waypoints, start=1):
            pose = tool_pose(robot, coordinates, self.frame)
            targets, length, angle = _segment_geometry(robot, pose, waypoint, height, index)
            path = self._solve(targets, coordinates, length, angle, index)
            segments.append(ToolSegment(path, length, angle, targets))
            coordinates = path.q[-1]
        self.segments = tuple(segments)

    @property
    def goal(self) -> np.ndarray:
        """Joint coordinates at the last pose."""
        return self.segments[-1].path.q[-1].copy()

    def _solve(self, targets, seed: np.ndarray, length: float, angle: float, index: int) -> JointPath:
        robot, frame = self.robot, self.frame
        end = targets(1.0)
        distance = float(np.linalg.norm(end.position - self.base))
        if distance > self.reach * (1 + 1e-9):
            raise InvalidReference(
                f"tool pose {index} {_where(end)} is outside the workspace: {distance:.4g} m from the arm's base "
                f"{_where(ToolTarget(self.base))}, which the tool reaches to at most {self.reach:.4g} m"
            )
        direct = self.solver.solve(end, seed)
        if not direct.converged:
            _check_held_limits(robot, direct.coordinates, f"tool pose {index} {_where(end)}")
            turn = f" and {direct.orientation_error * 1e3:.1f} mrad" if end.rows > 3 else ""
            raise InvalidReference(
                f"tool pose {index} {_where(end)} is out of reach: the nearest the arm gets is "
                f"{direct.position_error * 1e3:.1f} mm{turn} away"
            )
        count = min(_MAX_KNOTS, max(_MIN_KNOTS, math.ceil(max(length, angle) / _KNOT_SPACING)))
        u = np.linspace(0.0, 1.0, count + 1)
        knots = np.empty((u.size, robot.nv))
        knots[0] = seed
        for k in range(1, u.size):
            guess = knots[k - 1] if k == 1 else 2 * knots[k - 1] - knots[k - 2]
            target = targets(u[k])
            solution = self.solver.solve(target, guess)
            if not solution.converged:
                where = f"segment {index} (to tool pose {index}) at {u[k]:.0%} of the way"
                _check_held_limits(robot, solution.coordinates, where)
                raise InvalidReference(
                    f"segment {index} (to tool pose {index}) leaves the workspace at {u[k]:.0%} of the way, "
                    f"tool at {_where(target)}: the arm gets no nearer than {solution.position_error * 1e3:.2f} mm"
                )
            knots[k] = solution.coordinates
            value, lost = singular_direction(task_jacobian(robot, knots[k], target, frame))
            if value < MIN_SINGULAR_VALUE:
                joint = robot.joint_names[int(np.argmax(np.abs(lost)))]
                raise InvalidReference(
                    f"segment {index} (to tool pose {index}) passes near a singular configuration at {u[k]:.0%} "
                    f"of the way, tool at {_where(target)}: the arm loses the motion of joint {joint} "
                    f"(smallest singular value {value:.2g} < {MIN_SINGULAR_VALUE:g})"
                )
            _check_limits(robot, knots[k], f"segment {index} (to tool pose {index}) at {u[k]:.0%} of the way")
        return JointPath(u, knots)


def workspace_sphere(robot: Robot, frame: int) -> tuple[np.ndarray, float]:
    """A sphere holding every tool position: the first joint's origin and a bound on the reach [m].

    The bound adds the lengths of the links (joint to joint, then to the tool frame) and each
    prismatic joint's largest extension; no configuration puts the tool farther from the base.
    """
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, robot.configuration(robot.neutral_coordinates()))
    base = data.oMi[1].translation.copy()
    chain, joint = [], model.frames[frame].parentJoint
    while joint > 0:
        chain.append(joint)
        joint = model.parents[joint]
    reach = float(np.linalg.norm(model.frames[frame].placement.translation))
    for joint in chain:
        if joint != chain[-1]:  # the first joint's own placement is where the base is
            reach += float(np.linalg.norm(model.jointPlacements[joint].translation))
        if model.joints[joint].shortname().startswith("JointModelP"):
            index = robot.joint_names.index(model.names[joint])
            reach += max(abs(robot.position_lower[index]), abs(robot.position_upper[index]))
    return base, reach


def _where(target: ToolTarget) -> str:
    return "[" + ", ".join(f"{x:.4g}" for x in target.position) + "] m"


def _check_limits(robot: Robot, coordinates: np.ndarray, where: str) -> None:
    outside = (coordinates < robot.position_lower - 1e-12) | (coordinates > robot.position_upper + 1e-12)
    if outside.any():
        i = int(np.flatnonzero(outside)[0])
        raise InvalidReference(
            f"{where} needs joint {robot.joint_names[i]} = {coordinates[i]:.6g}, outside its limits "
            f"[{robot.position_lower[i]:.4g}, {robot.position_upper[i]:.4g}]"
        )


def _check_held_limits(robot: Robot, coordinates: np.ndarray, where: str) -> None:
    """A solver that holds the limits (pink) stops at one where the path needs more: name the joint."""
    lower, upper = robot.position_lower, robot.position_upper
    margin = 1e-6 * np.where(np.isfinite(upper - lower), upper - lower, 0.0)
    held = np.isfinite(upper - lower) & ((coordinates <= lower + margin) | (coordinates >= upper - margin))
    if held.any():
        i = int(np.flatnonzero(held)[0])
        raise InvalidReference(
            f"{where} needs joint {robot.joint_names[i]} past its limits "
            f"[{robot.position_lower[i]:.4g}, {robot.position_upper[i]:.4g}] (the IK holds it at {coordinates[i]:.6g})"
        )


def _numbers(value, what: str) -> np.ndarray:
    """``value`` as a float array of real numbers (no strings, no booleans), or InvalidReference."""
    items = [value] if isinstance(value, (str, bytes)) else np.ravel(np.asarray(value, dtype=object))
    if not all(is_real_number(item) for item in items):
        raise InvalidReference(f"{what} must be numbers, got {value!r}")
    return np.asarray(value, dtype=float)


def _point(value, height: float, what: str) -> np.ndarray:
    point = _numbers(value, what)
    if point.shape == (2,):
        point = np.append(point, height)
    if point.shape != (3,) or not np.all(np.isfinite(point)):
        raise InvalidReference(f"{what} must be 2 or 3 finite numbers [m], got {value!r}")
    if np.abs(point).max() > _FAR:
        raise InvalidReference(f"{what} {value!r} is outside the workspace (more than {_FAR:g} m out)")
    return point


def _segment_geometry(robot: Robot, pose: pin.SE3, waypoint: ToolWaypoint, height: float, index: int):
    """``(targets(u), length [m], angle [rad])`` of the segment from ``pose`` to ``waypoint``."""
    p0, r0 = pose.translation.copy(), pose.rotation.copy()
    p1 = _point(waypoint.position, height, f"tool pose {index} position")
    orientation = waypoint.orientation
    rotation = yaw = None
    if orientation is None:
        if robot.nv >= 6:
            rotation = r0
    elif np.ndim(orientation) == 0:
        yaw = float(_numbers(orientation, f"tool pose {index} yaw [rad]"))
        if not math.isfinite(yaw):
            raise InvalidReference(f"tool pose {index} yaw must be finite [rad], got {orientation!r}")
    else:
        angles = _numbers(orientation, f"tool pose {index} orientation [rad]")
        if angles.shape != (3,) or not np.all(np.isfinite(angles)):
            raise InvalidReference(
                f"tool pose {index} orientation must be a yaw or [roll, pitch, yaw] [rad], got {orientation!r}"
            )
        rotation = pin.rpy.rpyToMatrix(*angles)
    if rotation is not None:
        turn = pin.log3(r0.T @ rotation)
        angle = float(np.linalg.norm(turn))
    elif yaw is not None:
        yaw0 = tool_yaw(r0)
        turn_yaw = math.remainder(yaw - yaw0, 2 * math.pi)
        angle = abs(turn_yaw)
    else:
        angle = 0.0
    if waypoint.via is None:
        length = float(np.linalg.norm(p1 - p0))

        def position(u: float) -> np.ndarray:
            return p0 + u * (p1 - p0)

    else:
        position, length = _arc(p0, _point(waypoint.via, height, f"tool pose {index} via"), p1, index)
    if length < _MIN_LENGTH and angle < _MIN_LENGTH:
        raise InvalidReference(
            f"segment {index} has zero length: tool pose {index} is where the tool already is "
            f"({_where(ToolTarget(p1))}); give a pose that moves or turns the tool"
        )

    def targets(u: float) -> ToolTarget:
        if rotation is not None:
            return ToolTarget(position(u), r0 @ pin.exp3(u * turn))
        if yaw is not None:
            return ToolTarget(position(u), yaw=yaw0 + u * turn_yaw)
        return ToolTarget(position(u))

    return targets, length, angle


def _arc(p0: np.ndarray, via: np.ndarray, p1: np.ndarray, index: int):
    """The circle through ``p0``, ``via``, ``p1``: ``(position(u), length)``, from ``p0`` to ``p1`` past ``via``."""
    a, b = via - p0, p1 - p0
    normal = np.cross(a, b)
    area = float(np.linalg.norm(normal))
    if area <= 1e-9 * float(np.linalg.norm(a) * np.linalg.norm(b)) or area < 1e-12:
        raise InvalidReference(
            f"tool pose {index}: the arc's start, via point and end are collinear (or coincide); "
            "give a via point off the line, or no via for a straight line"
        )
    # Circumcentre of the triangle p0, via, p1.
    center = p0 + (np.dot(a, a) * np.cross(b, normal) + np.dot(b, b) * np.cross(normal, a)) / (2 * area**2)
    axis = normal / area
    radius = float(np.linalg.norm(p0 - center))
    x = (p0 - center) / radius
    y = np.cross(axis, x)

    def angle_of(point: np.ndarray) -> float:
        d = point - center
        return math.atan2(float(np.dot(d, y)), float(np.dot(d, x))) % (2 * math.pi)

    # p0, via, p1 turn positively about a x b, so the arc from p0 to p1 past via is the positive sweep.
    sweep = angle_of(p1)

    def position(u: float) -> np.ndarray:
        phi = u * sweep
        return center + radius * (math.cos(phi) * x + math.sin(phi) * y)

    return position, abs(sweep) * radius
