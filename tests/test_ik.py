"""Damped least-squares IK against closed forms (the paper's SCARA) and forward kinematics (UR5, Panda)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from scara_pin.errors import InvalidReference
from scara_pin.ik import ToolTarget, singular_direction, solve_ik, task_jacobian, tool_pose, tool_yaw

LINK = 0.25  # PAPER.md Table A1: l1 = l2 = 0.25 m


def scara_tip(q):
    return np.array(
        [LINK * math.cos(q[0]) + LINK * math.cos(q[0] + q[1]), LINK * math.sin(q[0]) + LINK * math.sin(q[0] + q[1])]
    )


def scara_elbow_up_ik(x, y):
    """Closed-form planar 2-link IK, positive elbow."""
    c2 = (x * x + y * y - 2 * LINK * LINK) / (2 * LINK * LINK)
    q2 = math.acos(c2)
    q1 = math.atan2(y, x) - math.atan2(LINK * math.sin(q2), LINK + LINK * math.cos(q2))
    return np.array([q1, q2])


@pytest.mark.parametrize("q", [(0.3, 1.2), (-1.0, 0.4), (1.8, 1.7), (0.0, 0.2)])
def test_scara_solution_is_the_closed_form_one(scara, q):
    goal = scara_tip(q)
    height = tool_pose(scara, [0.0, 0.5]).translation[2]
    solution = solve_ik(scara, ToolTarget(np.array([*goal, height])), seed=np.add(q, [0.2, -0.15]))
    assert solution.converged
    np.testing.assert_allclose(solution.coordinates, scara_elbow_up_ik(*goal), atol=1e-8)
    np.testing.assert_allclose(scara_tip(solution.coordinates), goal, atol=1e-9)


def test_an_unreachable_target_ends_at_the_nearest_reach(scara):
    height = tool_pose(scara, [0.0, 0.5]).translation[2]
    solution = solve_ik(scara, ToolTarget(np.array([0.8, 0.0, height])), seed=np.array([0.2, 0.5]))
    assert not solution.converged
    # The arm stretches towards it: the nearest point is at full reach 2 l = 0.5 m.
    assert solution.position_error == pytest.approx(0.8 - 2 * LINK, abs=1e-4)


def test_a_target_off_the_scara_plane_is_unreachable(scara):
    height = tool_pose(scara, [0.0, 0.5]).translation[2]
    solution = solve_ik(scara, ToolTarget(np.array([0.3, 0.1, height + 0.01])), seed=np.array([0.2, 0.5]))
    assert not solution.converged
    assert solution.position_error == pytest.approx(0.01, abs=1e-6)


def test_scara4_places_x_y_z_and_yaw(scara4):
    # Closed form: z = 0.5 - q3 (the quill), yaw = q1 + q2 + q4.
    target = ToolTarget(np.array([*scara_tip((0.4, 1.0)), 0.5 - 0.25]), yaw=1.9)
    solution = solve_ik(scara4, target, seed=np.array([0.2, 0.8, 0.2, 0.0]))
    assert solution.converged
    q = solution.coordinates
    np.testing.assert_allclose(q[:3], [0.4, 1.0, 0.25], atol=1e-8)
    assert q[0] + q[1] + q[3] == pytest.approx(1.9, abs=1e-9)
    assert tool_yaw(tool_pose(scara4, q).rotation) == pytest.approx(1.9, abs=1e-9)


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_full_pose_against_forward_kinematics(load, name, rng):
    robot = load(name)
    lower, upper = robot.position_lower, robot.position_upper
    for _ in range(5):
        q = rng.uniform(np.maximum(lower, -2.5) * 0.8, np.minimum(upper, 2.5) * 0.8)
        pose = tool_pose(robot, q)
        seed = q + rng.uniform(-0.1, 0.1, robot.nv)
        solution = solve_ik(robot, ToolTarget(pose.translation, pose.rotation), seed)
        assert solution.converged
        reached = tool_pose(robot, solution.coordinates)
        assert np.linalg.norm(reached.translation - pose.translation) < 1e-9
        assert np.linalg.norm(pin.log3(reached.rotation.T @ pose.rotation)) < 1e-9


def test_the_scara_elbow_singularity_loses_joint2(scara):
    target = ToolTarget(np.zeros(3))
    value, lost = singular_direction(task_jacobian(scara, [0.3, 1e-4], target))
    assert value < 1e-4
    # At a straight elbow the lost motion is q1 and q2 turning against each other, 1 : -2 (l1 = l2).
    np.testing.assert_allclose(np.abs(lost), np.array([1.0, 2.0]) / math.sqrt(5.0), atol=1e-4)
    assert np.argmax(np.abs(lost)) == 1


@pytest.mark.parametrize("q2", [0.3, 1.2, -1.7])
def test_scara_task_jacobian_determinant_is_l1_l2_sin_q2(scara, q2):
    values = np.linalg.svd(task_jacobian(scara, [0.4, q2], ToolTarget(np.zeros(3))), compute_uv=False)
    assert np.prod(values) == pytest.approx(LINK * LINK * abs(math.sin(q2)), rel=1e-9)


@pytest.mark.parametrize(
    ("target", "seed", "match"),
    [
        # [0.3] was broadcast to (0.3, 0.3, 0.3): a target nobody gave, reported 60 mm out of reach.
        (ToolTarget(np.array([0.3])), (0.3, 1.2), r"position must be 3 finite coordinates"),
        (ToolTarget(np.array([0.3, 0.2])), (0.3, 1.2), r"position must be 3 finite coordinates"),
        (ToolTarget(np.array([0.3, 0.2, math.nan])), (0.3, 1.2), r"position must be 3 finite coordinates"),
        (ToolTarget(np.array([0.3, 0.2, 0.3]), rotation=np.eye(2)), (0.3, 1.2), r"rotation must be a finite 3 x 3"),
        (ToolTarget(np.array([0.3, 0.2, 0.3]), yaw=math.inf), (0.3, 1.2), r"yaw must be a finite number"),
        (ToolTarget(np.array([0.3, 0.2, 0.3])), (0.3,), r"seed must be 2 finite joint coordinates"),
    ],
)
def test_a_target_or_seed_of_the_wrong_size_is_refused_not_broadcast(scara, target, seed, match):
    with pytest.raises(InvalidReference, match=match):
        solve_ik(scara, target, seed)
