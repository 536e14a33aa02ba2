"""IK (damped least squares, and pink's QP) against closed forms (the paper's SCARA) and forward kinematics.

Limits are checked on the solutions against the robot's limit arrays, independently of the solver.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from scara_pin.errors import InvalidArgument, InvalidReference, MissingDependency
from scara_pin.ik import (
    DEFAULT_IK_SOLVER,
    IK_SOLVERS,
    ToolTarget,
    make_solver,
    singular_direction,
    solve_ik,
    task_jacobian,
    tool_pose,
    tool_yaw,
)
from scara_pin.trajectories.tool_path import ToolPath, ToolWaypoint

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


@pytest.mark.parametrize("solver", IK_SOLVERS)
@pytest.mark.parametrize("q", [(0.3, 1.2), (-1.0, 0.4), (1.8, 1.7), (0.0, 0.2)])
def test_scara_solution_is_the_closed_form_one(scara, q, solver):
    goal = scara_tip(q)
    height = tool_pose(scara, [0.0, 0.5]).translation[2]
    solution = solve_ik(scara, ToolTarget(np.array([*goal, height])), seed=np.add(q, [0.2, -0.15]), solver=solver)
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


def inside_limits(robot, q):
    return bool(np.all((q >= robot.position_lower - 1e-12) & (q <= robot.position_upper + 1e-12)))


def pose_error(robot, q, target):
    reached = tool_pose(robot, q)
    position = np.linalg.norm(reached.translation - target.translation)
    return max(position, np.linalg.norm(pin.log3(reached.rotation.T @ target.rotation)))


def mid_range(robot):
    return (robot.position_lower + robot.position_upper) / 2


def test_the_default_is_the_measured_one():
    assert DEFAULT_IK_SOLVER == "dls"  # scripts/ik_benchmark.py: equal on the tool paths, 2-2.5x faster


@pytest.mark.parametrize("solver", IK_SOLVERS)
def test_a_redundant_arm_reaches_the_pose_inside_its_limits(load, rng, solver):
    panda = load("panda")
    ik = make_solver(solver, panda)
    for _ in range(6):
        goal = rng.uniform(panda.position_lower, panda.position_upper)
        target = tool_pose(panda, goal)
        seed = np.clip(goal + rng.uniform(-0.1, 0.1, panda.nv), panda.position_lower, panda.position_upper)
        solution = ik.solve(ToolTarget(target.translation, target.rotation), seed)
        assert solution.converged
        assert pose_error(panda, solution.coordinates, target) < 1e-9  # by forward kinematics, not the solver
        assert inside_limits(panda, solution.coordinates)


def test_pink_holds_the_limits_from_a_far_seed_where_least_squares_leaves_them(load, rng):
    panda = load("panda")
    goals = [rng.uniform(panda.position_lower, panda.position_upper) for _ in range(12)]
    targets = [tool_pose(panda, g) for g in goals]
    home = mid_range(panda)
    outside = {"dls": 0, "pink": 0}
    for name in outside:
        ik = make_solver(name, panda)
        for target in targets:
            q = ik.solve(ToolTarget(target.translation, target.rotation), home).coordinates
            outside[name] += not inside_limits(panda, q)
    assert outside["pink"] == 0
    assert outside["dls"] >= 2  # what the limits inside the QP buy (the benchmark: 37 of 100 on Panda)


def test_the_posture_task_pulls_toward_the_posture_and_the_tool_still_reaches(load, rng):
    panda = load("panda")
    posture = mid_range(panda)
    free, held = make_solver("pink", panda), make_solver("pink", panda, posture=posture, posture_cost=0.05)
    distances = {"free": [], "posture": []}
    for _ in range(5):
        goal = rng.uniform(panda.position_lower, panda.position_upper)
        target = tool_pose(panda, goal)
        seed = np.clip(goal + rng.uniform(-0.1, 0.1, panda.nv), panda.position_lower, panda.position_upper)
        for key, ik in (("free", free), ("posture", held)):
            solution = ik.solve(ToolTarget(target.translation, target.rotation), seed)
            assert pose_error(panda, solution.coordinates, target) < 1e-9 and inside_limits(panda, solution.coordinates)
            distances[key].append(np.linalg.norm(solution.coordinates - posture))
    # Panda has one joint more than the pose needs: the null space it moves in is one line per pose.
    assert np.all(np.array(distances["posture"]) <= np.array(distances["free"]) + 1e-9)
    assert sum(distances["posture"]) < sum(distances["free"]) - 0.1


def test_pink_ends_an_unreachable_target_at_the_nearest_reach(scara):
    height = tool_pose(scara, [0.0, 0.5]).translation[2]
    solution = solve_ik(scara, ToolTarget(np.array([0.8, 0.0, height])), np.array([0.2, 0.5]), solver="pink")
    assert not solution.converged
    assert solution.position_error == pytest.approx(0.8 - 2 * LINK, abs=2e-3)


@pytest.mark.parametrize("solver", IK_SOLVERS)
@pytest.mark.parametrize(
    ("target", "seed", "match"),
    [
        (ToolTarget(np.array([math.nan, 0.0, 0.36])), (0.2, 0.5), "finite position of 3 numbers"),
        (ToolTarget(np.array([0.3, 0.0, 0.36]), yaw=math.inf), (0.2, 0.5), "finite orientation"),
        (ToolTarget(np.array([0.3, 0.0])), (0.2, 0.5), "position of 3 numbers"),
        # [0.3] was once broadcast to (0.3, 0.3, 0.3): a target nobody gave, reported 60 mm out of reach.
        (ToolTarget(np.array([0.3])), (0.2, 0.5), "position of 3 numbers"),
        (ToolTarget(np.array([0.3, 0.0, 0.36]), rotation=np.eye(2)), (0.2, 0.5), "a 3 x 3 rotation"),
        (ToolTarget(np.array([0.3, 0.0, 0.36])), (0.2, math.nan), "IK seed must be 2 finite joint coordinates"),
        (ToolTarget(np.array([0.3, 0.0, 0.36])), (0.2, 0.5, 0.0), "IK seed must be 2 finite joint coordinates"),
    ],
)
def test_bad_input_is_refused_by_name(scara, solver, target, seed, match):
    with pytest.raises(InvalidArgument, match=match):
        solve_ik(scara, target, seed, solver=solver)


def test_an_unknown_solver_lists_the_known_ones(scara):
    with pytest.raises(InvalidArgument, match=r"unknown IK solver 'qp'; known: dls, pink"):
        make_solver("qp", scara)
    with pytest.raises(InvalidArgument, match=r"unknown IK solver 'Pink'; known: dls, pink"):
        ToolPath(scara, (0.3, 1.2), [ToolWaypoint((0.35, 0.1))], ik="Pink")


@pytest.mark.parametrize(
    ("name", "options", "match"),
    [
        ("dls", {"posture": (0.0, 0.0)}, "'dls' IK solver has no posture task; use solver='pink'"),
        ("pink", {"posture": (0.0,)}, "IK posture must be 2 finite joint coordinates"),
        ("pink", {"posture_cost": -1.0}, "posture_cost must be a positive finite number"),
        ("pink", {"qp_solver": "gurobi"}, r"QP solver 'gurobi'; installed: .*daqp"),
        ("pink", {"tolerance": 0.0}, "IK tolerance must be a positive finite number"),
        ("dls", {"max_iterations": 0}, "max_iterations must be an integer >= 1"),
    ],
)
def test_bad_solver_options_are_refused_by_name(scara, name, options, match):
    with pytest.raises(InvalidArgument, match=match):
        make_solver(name, scara, **options)


def test_pink_missing_names_the_pip_line(scara, monkeypatch):
    monkeypatch.setitem(sys.modules, "pink", None)  # import pink raises ImportError
    with pytest.raises(MissingDependency, match=re.escape("pip install scara_pin[ik]")):
        make_solver("pink", scara)


def test_a_pink_tool_path_reaches_every_knot_and_names_a_held_limit(load, scara4):
    panda = load("panda")
    start = np.array([0.0, -0.5, 0.0, -2.2, 0.0, 1.7, 0.8])
    p0 = tool_pose(panda, start).translation
    path = ToolPath(panda, start, [ToolWaypoint(tuple(p0 + np.array([0.1, 0.05, -0.05])))], ik="pink")
    segment = path.segments[0]
    for u, q in zip(segment.path.u, segment.path.q, strict=True):
        target = segment.targets(u)
        reached = tool_pose(panda, q)
        assert np.linalg.norm(reached.translation - target.position) < 1e-9
        assert np.linalg.norm(pin.log3(reached.rotation.T @ target.rotation)) < 1e-9
        assert inside_limits(panda, q)
    # z = 0.05 needs a 0.45 m quill (the limit is 0.4 m): the QP holds joint3 there and says so.
    with pytest.raises(InvalidReference, match=r"needs joint joint3 past its limits \[0.14, 0.4\]"):
        ToolPath(scara4, (0.3, 1.2, 0.2, 0.0), [ToolWaypoint((0.25, 0.32, 0.05))], ik="pink")


def test_the_posture_task_keeps_every_joint_inside_its_limits(load, rng):
    # The QP solver's own feasibility tolerance (DAQP: 1e-6) would let a joint end 3e-8 rad past its
    # limit on the 26th of these poses; the solver is asked for 1e-12.
    panda = load("panda")
    ik = make_solver("pink", panda, posture=mid_range(panda))
    for _ in range(30):
        goal = rng.uniform(panda.position_lower, panda.position_upper)
        target = tool_pose(panda, goal)
        seed = np.clip(goal + rng.uniform(-0.1, 0.1, panda.nv), panda.position_lower, panda.position_upper)
        q = ik.solve(ToolTarget(target.translation, target.rotation), seed).coordinates
        assert inside_limits(panda, q)


def test_the_benchmark_script_runs_quick():
    script = Path(__file__).resolve().parents[1] / "scripts" / "ik_benchmark.py"
    proc = subprocess.run([sys.executable, script, "--quick", "--json"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    # What the measurement must show whatever the machine: every path built by dls and pink to 1e-9.
    for rows in report["paths"].values():
        for solver in ("dls", "pink", "pink+posture"):
            assert rows[solver]["built"] and rows[solver]["tool_error"] < 1e-9 and rows[solver]["limits_held"]
    assert all(rows["pink"]["limits_held"] == 1.0 for rows in report["poses"].values())
