"""Tool paths: the planned joints put the tool on the line or arc (forward kinematics), or a named error."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from scara_pin.errors import InvalidReference
from scara_pin.ik import tool_pose, tool_yaw
from scara_pin.planning import VELOCITY_SHARE, check_move, tool_path_reference
from scara_pin.trajectories import LSPB
from scara_pin.trajectories.tool_path import ToolPath
from scara_pin.trajectories.tool_path import ToolWaypoint as Pose

SCARA_START = (0.3, 1.2)
UR5_START = (0.0, -1.2, 1.5, -1.9, -1.57, 0.0)
PANDA_START = (0.0, -0.5, 0.0, -2.2, 0.0, 1.7, 0.8)


def tool_positions(robot, coordinates):
    return np.array([tool_pose(robot, q).translation for q in coordinates])


def test_scara_line_follows_the_lspb_law_along_the_line(scara):
    p0 = tool_pose(scara, SCARA_START).translation
    p1 = np.array([0.35, 0.1, p0[2]])
    reference = tool_path_reference(
        scara, SCARA_START, [Pose((0.35, 0.1))], "lspb", tool_speed=0.3, tool_acceleration=1.5
    )
    length = np.linalg.norm(p1 - p0)
    # The independent law: an LSPB of the tool's distance along the line, 0.3 m/s, 1.5 m/s^2.
    law = LSPB([0.0], [length], 0.3, 1.5)
    assert reference.duration == pytest.approx(law.duration, rel=1e-12)
    times = np.linspace(0.0, reference.duration, 301)
    samples = reference.sample_many(times)
    distance = law.sample_many(times)
    expected = p0 + distance.q / length * (p1 - p0)
    np.testing.assert_allclose(tool_positions(scara, samples.q), expected, atol=1e-7)
    # The tool's velocity J v is the law's speed along the line.
    for k in range(0, times.size, 30):
        jacobian = pin.computeFrameJacobian(
            scara.model, scara.data, scara.configuration(samples.q[k]), scara.tool_frame(), pin.LOCAL_WORLD_ALIGNED
        )
        np.testing.assert_allclose(jacobian[:3] @ samples.v[k], distance.v[k] / length * (p1 - p0), atol=1e-5)


def test_scara_arc_through_the_via_point(scara):
    p0 = tool_pose(scara, SCARA_START).translation
    via, end = np.array([0.40, 0.05, p0[2]]), np.array([0.30, -0.15, p0[2]])
    reference = tool_path_reference(scara, SCARA_START, [Pose(tuple(end[:2]), via=tuple(via[:2]))], "quintic")
    positions = tool_positions(scara, reference.sample_many(np.linspace(0, reference.duration, 2001)).q)
    # The circle through the three points, found independently: equidistant centre in the plane.
    a = np.array([[*(via - p0)[:2]], [*(end - p0)[:2]]]) * 2
    b = np.array([via[:2] @ via[:2] - p0[:2] @ p0[:2], end[:2] @ end[:2] - p0[:2] @ p0[:2]])
    centre = np.linalg.solve(a, b)
    radius = np.linalg.norm(p0[:2] - centre)
    np.testing.assert_allclose(np.linalg.norm(positions[:, :2] - centre, axis=1), radius, atol=1e-7)
    np.testing.assert_allclose(positions[:, 2], p0[2], atol=1e-12)
    on_path = tool_positions(scara, reference.path(np.linspace(0.0, 1.0, 20001)))
    assert np.linalg.norm(on_path - via, axis=1).min() < 2e-5  # passes the via point (u sampled every 1/20000)
    np.testing.assert_allclose(positions[-1], end, atol=1e-9)


@pytest.mark.parametrize(("name", "start"), [("ur5", UR5_START), ("panda", PANDA_START)])
def test_arm_line_keeps_the_orientation_and_arc_ends_on_its_pose(load, name, start):
    robot = load(name)
    pose0 = tool_pose(robot, start)
    p0 = pose0.translation
    above, corner = p0 + np.array([0.1, 0.05, -0.05]), p0 + np.array([0.1, -0.1, 0.0])
    reference = tool_path_reference(
        robot, start, [Pose(tuple(above)), Pose(tuple(corner), via=tuple(p0 + np.array([0.15, 0.0, 0.0])))], "lspb"
    )
    samples = reference.sample_many(np.linspace(0.0, reference.duration, 801))
    first = reference.segments[0].duration
    for q, t in zip(samples.q, np.linspace(0.0, reference.duration, 801), strict=True):
        pose = tool_pose(robot, q)
        # Orientation left out on a 6- or 7-joint arm: held at the start's.
        assert np.linalg.norm(pin.log3(pose.rotation.T @ pose0.rotation)) < 1e-7
        if t <= first:  # the first segment is the straight line to ``above``
            offset = pose.translation - p0
            direction = (above - p0) / np.linalg.norm(above - p0)
            assert np.linalg.norm(offset - (offset @ direction) * direction) < 1e-7
    np.testing.assert_allclose(tool_pose(robot, samples.q[-1]).translation, corner, atol=1e-9)
    check = check_move(robot, reference)
    assert check.velocity_share <= VELOCITY_SHARE * (1 + 1e-9)
    assert check.position_jump < 1e-9 and check.velocity_jump < 1e-4


def test_panda_turns_to_a_given_orientation(load):
    robot = load("panda")
    pose0 = tool_pose(robot, PANDA_START)
    rpy = pin.rpy.matrixToRpy(pose0.rotation) + np.array([0.0, 0.0, 0.5])
    reference = tool_path_reference(
        robot, PANDA_START, [Pose(tuple(pose0.translation + np.array([0.0, 0.1, 0.0])), tuple(rpy))], "lspb"
    )
    end = tool_pose(robot, reference.sample(reference.duration).q)
    assert np.linalg.norm(pin.log3(end.rotation.T @ pin.rpy.rpyToMatrix(*rpy))) < 1e-9
    # The turn is uniform in angle: halfway in u, half the angle (0.25 rad about the same axis).
    path = reference.path
    half = tool_pose(robot, path(0.5))
    assert np.linalg.norm(pin.log3(pose0.rotation.T @ half.rotation)) == pytest.approx(0.25, abs=1e-6)


def test_scara4_turns_its_yaw_only(scara4):
    start = (0.3, 1.2, 0.2, 0.0)
    reference = tool_path_reference(scara4, start, [Pose((0.3, 0.3, 0.25), orientation=0.7)], "quintic")
    q = reference.sample(reference.duration).q
    assert tool_yaw(tool_pose(scara4, q).rotation) == pytest.approx(0.7, abs=1e-9)
    np.testing.assert_allclose(tool_pose(scara4, q).translation, [0.3, 0.3, 0.25], atol=1e-9)


def test_the_tool_law_slows_for_the_joint_velocity_limit(scara):
    fast = tool_path_reference(scara, SCARA_START, [Pose((0.35, 0.1))], "lspb", tool_speed=50.0, tool_acceleration=1e4)
    assert check_move(scara, fast).velocity_share <= VELOCITY_SHARE * (1 + 1e-9)
    # Independently: the path's slope dq/du by finite differences of the IK knots, and the LSPB
    # whose cruise puts the steepest joint at 90 % of its limit (the same 5 ms ramp as asked).
    path = fast.path
    slope = np.abs(np.gradient(path.q, path.u, axis=0)).max(axis=0)
    speed = float(np.min(VELOCITY_SHARE * scara.velocity_limit / slope))
    expected = LSPB([0.0], [1.0], speed, speed / (50.0 / 1e4))
    assert fast.duration == pytest.approx(expected.duration, rel=1e-3)


@pytest.mark.parametrize(
    ("poses", "match"),
    [
        ([], "empty path"),
        # Inside the bounding sphere, beyond the 0.5 m planar reach: the nearest is 10 mm short.
        ([Pose((0.51, 0.0))], r"tool pose 1 \[0.51, 0, 0.36\] m is out of reach: the nearest the arm gets is 10.0 mm"),
        ([Pose((0.30, 0.2)), Pose((0.30, 0.2))], "segment 2 has zero length"),
        ([Pose((0.4999, 0.0))], "singular configuration .* joint joint2"),
        ([Pose((-0.2, -0.1))], "joint joint[12] = .* outside its limits"),
        ([Pose((0.3, 0.1, 0.2))], "out of reach"),  # off the 2-DOF SCARA's plane
        ([Pose((math.nan, 0.1))], "2 or 3 finite numbers"),
        ([Pose((1e300, 0.0))], r"outside the workspace \(more than 1000 m out\)"),
        ([Pose((0.9, 0.5))], r"outside the workspace: 1.039 m from the arm's base \[0, 0, 0.5\] m"),
    ],
)
def test_impossible_paths_are_named_before_the_run(scara, poses, match):
    with pytest.raises(InvalidReference, match=match):
        ToolPath(scara, SCARA_START, poses)


def test_collinear_arc_points_are_an_error(scara):
    p0 = tool_pose(scara, SCARA_START).translation[:2]
    end = np.array([0.3, 0.1])
    with pytest.raises(InvalidReference, match="arc's start, via point and end are collinear"):
        ToolPath(scara, SCARA_START, [Pose(tuple(end), via=tuple((p0 + end) / 2))])


def test_a_joint_limit_on_the_way_names_the_joint(scara4):
    with pytest.raises(InvalidReference, match=r"joint joint3 = .* outside its limits"):
        ToolPath(scara4, (0.3, 1.2, 0.2, 0.0), [Pose((0.25, 0.32, 0.05))])  # z = 0.05 needs a 0.45 m quill


@pytest.mark.parametrize(
    ("start", "poses", "options", "match"),
    [
        (SCARA_START, [Pose("0.3,0.2")], {}, r"tool pose 1 position must be numbers, got '0.3,0.2'"),
        (SCARA_START, [Pose(("a", "b"))], {}, r"tool pose 1 position must be numbers"),
        (SCARA_START, [Pose((True, False))], {}, r"tool pose 1 position must be numbers, got \(True, False\)"),
        (SCARA_START, [Pose((0.3, 0.2), "x")], {}, r"tool pose 1 yaw \[rad\] must be numbers"),
        (SCARA_START, [Pose((0.3, 0.2), (0.0, True, 0.0))], {}, r"tool pose 1 orientation \[rad\] must be numbers"),
        (SCARA_START, [Pose((0.35, 0.1), via="ab")], {}, r"tool pose 1 via must be numbers"),
        (SCARA_START, [(0.3, 0.2)], {}, r"tool pose 1 must be a ToolWaypoint\(position"),
        (SCARA_START, "0.3,0.2", {}, r"waypoints must be a list of ToolWaypoint"),
        ("ab", [Pose((0.3, 0.2))], {}, r"the start \(joint coordinates \[rad or m\]\) must be numbers"),
        ((0.3,), [Pose((0.3, 0.2))], {}, r"the start must be 2 finite joint coordinates"),
        (SCARA_START, [Pose((0.3, 0.2))], {"tool_speed": True}, r"tool_speed must be a number .* got True"),
        (SCARA_START, [Pose((0.3, 0.2))], {"tool_acceleration": "1"}, r"tool_acceleration must be a number"),
        (SCARA_START, [Pose((0.3, 0.2))], {"frame": 999}, r"frame must be a frame index in \[0, \d+\]"),
        (SCARA_START, [Pose((0.3, 0.2))], {"frame": True}, r"frame must be a frame index"),
        (SCARA_START, [Pose((0.3, 0.2))], {"sample_period": 0.0}, r"sample_period must be a finite number > 0"),
        (SCARA_START, [Pose((0.3, 0.2))], {"effort_share": 1.5}, r"effort_share must be a number in \(0, 1\]"),
    ],
)
def test_malformed_tool_path_inputs_are_named(scara, start, poses, options, match):
    # Each was a raw ValueError, AttributeError or IndexError, or accepted (a bool as 1 m/s, as [1, 0] m).
    with pytest.raises(InvalidReference, match=match):
        tool_path_reference(scara, start, poses, "lspb", **options)
