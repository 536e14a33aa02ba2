"""IK side by side: scara_pin's damped least squares against pink's QP (DAQP through qpsolvers).

Two measurements, each checked independently of the solvers (forward kinematics against the
target, the solution against the robot's limit arrays):

1. The project's tool paths (the pick-and-place scenario, the paths of tests/test_tool_path.py):
   the path built or refused, the largest tool error over its IK knots, limits held at every
   knot, the largest joint distance from the start posture along the path, and the time to build
   (as a ratio to the least-squares build, from this one run).
2. Random reachable full poses on redundant arms (Panda, xArm 7; example-robot-data ships no Kinova
   Gen3, and its Kinova is the 6-joint Jaco 2, measured as the arm with continuous joints), from a
   seed 0.1 rad away (a tool path's regime) and from the middle of the joint ranges (far): success
   (tool within 1e-9 m and 1e-9 rad, every joint inside its limits), limits held, distance of the
   solution from the mid-range posture [rad], time per solve, median tool error.

Solvers: ``dls`` (ours), ``pink`` (limits in the QP), ``pink+posture`` (and a posture task in the
tool's null space, toward the mid-range posture or the path's start) and ``pink+PostureTask``
(pink's plain PostureTask, cost 1e-3, in the same cost as the tool: what it costs the tool).

    python scripts/ik_benchmark.py            # the tool-path guide's table (about a minute)
    python scripts/ik_benchmark.py --quick    # CI: a few poses, two paths
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

import numpy as np
import pinocchio as pin

import scara_pin
from scara_pin.errors import ScaraPinError
from scara_pin.ik import IK_TOLERANCE, ToolTarget, make_solver, tool_pose, tool_yaw
from scara_pin.trajectories.tool_path import ToolPath, ToolWaypoint

SOLVERS = {
    "dls": ("dls", {}),
    "pink": ("pink", {}),
    "pink+posture": ("pink", {"posture": True}),
    "pink+PostureTask": ("pink", {"posture": True, "project_posture": False, "posture_cost": 1e-3}),
}


def tool_paths(quick: bool):
    """``(name, robot, start, waypoints)`` of the project's tool paths."""
    scenario = tomllib.loads((Path(scara_pin.__file__).parent / "scenarios" / "scara_pick_place.toml").read_text())
    reference = scenario["reference"]
    pick_place = [ToolWaypoint(**{k: tuple(v) for k, v in w.items()}) for w in reference["tool_path"]]
    scara = scara_pin.load_robot(scenario["robot"])
    paths = [("scara pick-and-place (scenario)", scara, np.asarray(reference["start"], dtype=float), pick_place)]
    panda_start = np.array([0.0, -0.5, 0.0, -2.2, 0.0, 1.7, 0.8])
    panda = scara_pin.load_robot("panda")
    p0 = tool_pose(panda, panda_start).translation
    paths.append(
        (
            "panda line + arc (tests)",
            panda,
            panda_start,
            [
                ToolWaypoint(tuple(p0 + np.array([0.1, 0.05, -0.05]))),
                ToolWaypoint(tuple(p0 + np.array([0.1, -0.1, 0.0])), via=tuple(p0 + np.array([0.15, 0.0, 0.0]))),
            ],
        )
    )
    if quick:
        return paths
    scara4 = scara_pin.load_robot("scara-4dof")
    yaw_turn = [ToolWaypoint((0.3, 0.3, 0.25), 0.7)]
    paths.append(("scara-4dof yaw turn (tests)", scara4, np.array([0.3, 1.2, 0.2, 0.0]), yaw_turn))
    ur5_start = np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.0])
    ur5 = scara_pin.load_robot("ur5")
    u0 = tool_pose(ur5, ur5_start).translation
    paths.append(
        (
            "ur5 line + arc (tests)",
            ur5,
            ur5_start,
            [
                ToolWaypoint(tuple(u0 + np.array([0.1, 0.05, -0.05]))),
                ToolWaypoint(tuple(u0 + np.array([0.1, -0.1, 0.0])), via=tuple(u0 + np.array([0.15, 0.0, 0.0]))),
            ],
        )
    )
    pose0 = tool_pose(panda, panda_start)
    rpy = pin.rpy.matrixToRpy(pose0.rotation) + np.array([0.0, 0.0, 0.5])
    turn = [ToolWaypoint(tuple(pose0.translation + np.array([0.0, 0.1, 0.0])), tuple(rpy))]
    paths.append(("panda rpy turn (tests)", panda, panda_start, turn))
    # A long reach on Panda that takes joint 4 (elbow, upper limit -0.07 rad) to its limit.
    paths.append(
        ("panda long reach (limit)", panda, panda_start, [ToolWaypoint(tuple(p0 + np.array([0.35, 0.0, -0.1])))])
    )
    return paths


def target_error(robot, coordinates, target: ToolTarget, frame: int) -> float:
    """The tool's distance from ``target`` by forward kinematics: max of position [m] and angle [rad]."""
    pose = tool_pose(robot, coordinates, frame)
    error = float(np.linalg.norm(pose.translation - np.asarray(target.position)))
    if target.rotation is not None:
        error = max(error, float(np.linalg.norm(pin.log3(pose.rotation.T @ target.rotation))))
    elif target.yaw is not None:
        error = max(error, abs(float(np.remainder(tool_yaw(pose.rotation) - target.yaw + np.pi, 2 * np.pi) - np.pi)))
    return error


def inside_limits(robot, coordinates) -> bool:
    """Every joint inside the robot's limit arrays (the same 1e-12 slack the tool path's check allows)."""
    q = np.asarray(coordinates)
    return bool(np.all((q >= robot.position_lower - 1e-12) & (q <= robot.position_upper + 1e-12)))


def measure_path(robot, start, waypoints, solver: str, options: dict) -> dict:
    if options.get("posture"):
        options = {**options, "posture": start}
    ik = make_solver(solver, robot, **options)
    began = time.perf_counter()
    try:
        path = ToolPath(robot, start, waypoints, ik=ik)
    except ScaraPinError as exc:
        return {"built": False, "error": str(exc), "seconds": time.perf_counter() - began}
    seconds = time.perf_counter() - began
    errors, held, distance = [], True, 0.0
    for segment in path.segments:
        for u, q in zip(segment.path.u, segment.path.q, strict=True):
            errors.append(target_error(robot, q, segment.targets(u), path.frame))
            held &= inside_limits(robot, q)
            distance = max(distance, float(np.linalg.norm(q - start)))
    return {
        "built": True,
        "tool_error": max(errors),
        "limits_held": held,
        "posture_distance": distance,
        "seconds": seconds,
    }


def measure_poses(robot, count: int, far: bool, rng) -> dict:
    lower = np.where(np.isfinite(robot.position_lower), robot.position_lower, -np.pi)
    upper = np.where(np.isfinite(robot.position_upper), robot.position_upper, np.pi)
    home = (lower + upper) / 2
    goals = [rng.uniform(lower, upper) for _ in range(count)]
    seeds = [home if far else np.clip(g + rng.uniform(-0.1, 0.1, robot.nv), lower, upper) for g in goals]
    frame = robot.tool_frame()
    targets = []
    for g in goals:
        pose = tool_pose(robot, g, frame)
        targets.append(ToolTarget(pose.translation, pose.rotation))
    rows = {}
    for label, (name, options) in SOLVERS.items():
        options = {**options, "posture": home} if options.get("posture") else options
        solver = make_solver(name, robot, frame, **options)
        solutions, began = [], time.perf_counter()
        for target, seed in zip(targets, seeds, strict=True):
            solutions.append(solver.solve(target, seed).coordinates)
        seconds = (time.perf_counter() - began) / count
        errors = np.array([target_error(robot, q, t, frame) for q, t in zip(solutions, targets, strict=True)])
        held = np.array([inside_limits(robot, q) for q in solutions])
        rows[label] = {
            "success": float(np.mean((errors <= IK_TOLERANCE) & held)),
            "limits_held": float(np.mean(held)),
            "posture_distance": float(np.mean([np.linalg.norm(q - home) for q in solutions])),
            "seconds": seconds,
            "median_tool_error": float(np.median(errors)),
        }
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a few poses and two paths (CI)")
    parser.add_argument("--poses", type=int, default=None, help="random poses per arm and seed (default 100; 4 quick)")
    parser.add_argument("--json", action="store_true", help="print the measurement as JSON")
    args = parser.parse_args(argv)
    count = args.poses if args.poses is not None else (4 if args.quick else 100)
    if count < 1:
        print("ik_benchmark.py: error: --poses must be >= 1", file=sys.stderr)
        return 2
    rng = np.random.default_rng(20020701)
    report: dict = {"paths": {}, "poses": {}}
    for name, robot, start, waypoints in tool_paths(args.quick):
        report["paths"][name] = {
            label: measure_path(robot, start, waypoints, solver, options)
            for label, (solver, options) in SOLVERS.items()
        }
    arms = ["panda"] if args.quick else ["panda", "xarm7", "kinova"]
    for arm in arms:
        robot = scara_pin.load_robot(arm)
        for far in (False, True):
            report["poses"][f"{arm}, {'far' if far else 'near'} seed"] = measure_poses(robot, count, far, rng)
    if args.json:
        print(json.dumps(report, indent=1))
        return 0
    print("## Tool paths (knots 1 mm apart, each from the previous); build time as a ratio to dls\n")
    print("| path | solver | built | max tool error | limits held | max distance from start [rad] | build time |")
    print("|---|---|---|---|---|---|---|")
    for name, rows in report["paths"].items():
        base = rows["dls"]["seconds"]
        for label, row in rows.items():
            if row["built"]:
                print(
                    f"| {name} | {label} | yes | {row['tool_error']:.1e} | {'yes' if row['limits_held'] else 'NO'} | "
                    f"{row['posture_distance']:.3f} | {row['seconds'] / base:.1f}x |"
                )
            else:
                reason = row["error"].split(": ", 1)[-1]  # the path's own message, without the pose it names
                print(f"| {name} | {label} | refused ({reason}) | | | | |")
    print(f"\n## Random reachable full poses, {count} per arm and seed; time per solve as a ratio to dls\n")
    print("| arm, seed | solver | success | limits held | from posture [rad] | time per solve | median tool error |")
    print("|---|---|---|---|---|---|---|")
    for name, rows in report["poses"].items():
        base = rows["dls"]["seconds"]
        for label, row in rows.items():
            print(
                f"| {name} | {label} | {row['success']:.0%} | {row['limits_held']:.0%} | "
                f"{row['posture_distance']:.2f} | {row['seconds'] / base:.1f}x ({row['seconds'] * 1e3:.2f} ms) | "
                f"{row['median_tool_error']:.0e} |"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
