"""Arms from outside example-robot-data (tests/urdf/): grippers, mimic joints, a weak prismatic axis.

Each runs its default scenario through vs and vs-eq at nominal and 1.2x plant mass and stays
within the boundary-layer bound |e| <= eps / k1 (scara_pin.tuning's module docstring).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import scara_pin
from scara_pin.feasibility import EFFORT_SHARE, effort_demand
from scara_pin.metrics import tracking_metrics
from scara_pin.robot import gripper_joints
from scara_pin.scenario import ReferenceSpec, Scenario

URDFS = Path(__file__).resolve().parent / "urdf"
EXTERNAL = ["kuka_iiwa", "xarm6_gripper", "iiwa_on_rail", "ur5e_drake", "placeholder_tree"]


def bound_ratio(simulation, result):
    parameters = simulation.controller.parameters()
    bound = np.array(parameters["boundary_layer"]) / np.array(parameters["k1"])
    return float(np.max(tracking_metrics(result).max_abs_position_error / bound))


@pytest.mark.parametrize("mass_scale", [1.0, 1.2])
@pytest.mark.parametrize("controller", ["vs", "vs-eq"])
@pytest.mark.parametrize("name", EXTERNAL)
def test_default_scenario_tracks_within_the_layer_bound(name, controller, mass_scale):
    simulation = Scenario(robot=str(URDFS / f"{name}.urdf"), controller=controller, mass_scale=mass_scale).build()
    result = simulation.run()
    assert bound_ratio(simulation, result) < 1.0
    assert result.joint_limit_violations == ()
    assert not result.saturated.any()


def test_mimic_gripper_is_locked_with_its_driver_and_listed(capsys):
    robot = scara_pin.load_robot(URDFS / "xarm6_gripper.urdf")
    fingers = {
        "drive_joint",
        "left_finger_joint",
        "left_inner_knuckle_joint",
        "right_outer_knuckle_joint",
        "right_finger_joint",
        "right_inner_knuckle_joint",
    }
    assert set(robot.locked_joints) == fingers
    assert robot.joint_names == tuple(f"joint{i}" for i in range(1, 7))
    from scara_pin.cli import main

    assert main(["simulate", "--robot", str(URDFS / "xarm6_gripper.urdf"), "--duration", "0.05"]) == 0
    header = capsys.readouterr().out.splitlines()[1]
    assert header.startswith("locked joints: ") and all(f"{name}=0" in header for name in fingers)


def hand_urdf(fingers: str) -> str:
    """A one-joint arm whose hand carries ``fingers`` (joint elements below link 'hand')."""
    inertial = (
        '<inertial><mass value="0.5"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>'
    )
    return (
        f'<robot name="hand"><link name="base"/><link name="hand">{inertial}</link>'
        f'<link name="a">{inertial}</link><link name="b">{inertial}</link>'
        '<joint name="wrist" type="revolute"><parent link="base"/><child link="hand"/><axis xyz="0 0 1"/>'
        '<limit lower="-1" upper="1" effort="5" velocity="1"/></joint>'
        f"{fingers}</robot>"
    )


def slide(name: str, child: str, extra: str = "", lower: float = -0.04) -> str:
    return (
        f'<joint name="{name}" type="prismatic"><parent link="hand"/><child link="{child}"/><axis xyz="1 0 0"/>'
        f'<limit lower="{lower}" upper="0.04" effort="5" velocity="1"/>{extra}</joint>'
    )


def test_mimic_joints_are_held_where_their_driver_puts_them():
    # The driver is held at 0 moved into [0.01, 0.04]; its mimic at -0.5 * 0.01 + 0.03.
    locks = gripper_joints(
        hand_urdf(
            slide("drive", "a", lower=0.01)
            + slide("follow", "b", '<mimic joint="drive" multiplier="-0.5" offset="0.03"/>')
        )
    )
    assert locks == {"drive": 0.01, "follow": pytest.approx(0.025)}


def test_two_leaves_below_the_last_wrist_joint_are_fingers_whatever_their_names():
    assert gripper_joints(hand_urdf(slide("left_slide", "a") + slide("right_slide", "b"))) == {
        "left_slide": 0.0,
        "right_slide": 0.0,
    }
    # One leaf with an ordinary name is the arm's last joint, not a finger.
    assert gripper_joints(hand_urdf(slide("extension", "a"))) == {}
    assert gripper_joints(hand_urdf(slide("jaw", "a"))) == {"jaw": 0.0}


def test_unlock_frees_a_gripper_joint_and_an_unknown_one_is_named():
    robot = scara_pin.load_robot(URDFS / "xarm6_gripper.urdf", unlocked_joints=["drive_joint"])
    assert "drive_joint" in robot.joint_names and "drive_joint" not in robot.locked_joints
    with pytest.raises(scara_pin.UnknownJoint, match="cannot unlock 'joint1': it is not locked by default"):
        scara_pin.load_robot(URDFS / "xarm6_gripper.urdf", unlocked_joints=["joint1"])


@pytest.mark.parametrize("name", ["panda", "z1", "so101", "ur5", "kinova"])
def test_the_gripper_rule_finds_what_the_catalog_locks(name):
    entry = scara_pin.CATALOG[name]
    path = scara_pin.catalog.example_robot_data_root() / "example-robot-data" / "robots" / entry.urdf
    assert gripper_joints(path.read_text()) == entry.locked_joints


def test_the_weak_rail_gets_a_slower_default_move_that_fits():
    scenario = Scenario(robot=str(URDFS / "iiwa_on_rail.urdf"))
    robot = scenario.load_robot()
    plan = scenario.plan_reference(robot)
    fast = scenario._trajectory(robot, 1.0)
    assert effort_demand(robot, fast).share[0] > EFFORT_SHARE  # the URDF-derived move needs too much
    assert plan.time_scale > 1.2
    fitted = effort_demand(robot, plan.trajectory).share.max()
    assert 0.8 * EFFORT_SHARE < fitted <= EFFORT_SHARE + 1e-9  # slowed enough, and not much more
    assert plan.trajectory.duration == pytest.approx(plan.time_scale * fast.duration, rel=1e-9)
    assert any("default move slowed" in line for line in plan.findings)


def test_a_given_move_the_motors_cannot_make_is_reported():
    spec = ReferenceSpec(start=(0.2,) + (0.0,) * 7, goal=(1.8,) + (0.0,) * 7, max_velocity=6.0, acceleration=6.0)
    simulation = Scenario(robot=str(URDFS / "iiwa_on_rail.urdf"), reference=spec).build()
    line = next(w for w in simulation.warnings if "rail_joint" in w)
    assert "the reference: joint rail_joint needs" in line and "of its effort limit 87" in line
    assert "the motors cannot make this move" in line
    assert simulation.metadata["reference_time_scale"] == 1.0  # a given move is reported, never changed


# ------------------------------------------------- realistic plant, placeholders, lenient reading
def realistic_ratio(robot: str, controller: str) -> tuple[float, object]:
    simulation = Scenario(robot=robot, controller=controller, plant={"preset": "realistic"}).build()
    result = simulation.run()
    tolerance = np.array(simulation.metadata["tracking_tolerance"])
    return float(np.max(tracking_metrics(result).max_abs_position_error / tolerance)), simulation


@pytest.mark.parametrize("controller", ["vs", "vs-implicit", "vs-eq", "sta"])
@pytest.mark.parametrize("robot", ["ur5", "panda", "so101", str(URDFS / "ur5e_drake.urdf")])
def test_a_realistic_plant_stays_within_the_stated_tolerance(robot, controller):
    """Friction 3-4.5 % of effort, a tick of delay, an encoder: the gains cover the allowance (tuning)."""
    ratio, _ = realistic_ratio(robot, controller)
    assert ratio < 1.0


def test_the_friction_allowance_is_what_the_realistic_plant_puts_in(load):
    from scara_pin.plant import realistic_rule
    from scara_pin.tuning import FRICTION_BREAKAWAY_SHARE, FRICTION_VISCOUS_SHARE

    robot = load("ur5")
    friction = realistic_rule(robot).friction
    effort = np.asarray(robot.effort_limit)
    np.testing.assert_allclose(np.asarray(friction["static"]) / effort, FRICTION_BREAKAWAY_SHARE)
    np.testing.assert_allclose(np.asarray(friction["viscous"]) / effort, FRICTION_VISCOUS_SHARE)


def test_without_the_friction_allowance_sta_leaves_the_ur5e_wrist_behind_on_a_realistic_plant():
    """The super-twisting rule less its friction term (the rule before it covered friction) stalls."""
    from scara_pin.tuning import STA_RATE_WINDOW, friction_allowance

    robot = str(URDFS / "ur5e_drake.urdf")
    ratio, simulation = realistic_ratio(robot, "sta")
    model, reference = simulation.controller.robot, simulation.reference
    gains = simulation.controller.parameters()
    times = np.arange(0.0, reference.duration + STA_RATE_WINDOW, STA_RATE_WINDOW / 4)
    samples = reference.sample_many(times)
    allowance = friction_allowance(model.effort_limit, np.abs(samples.v).max(axis=0))
    inverses = [np.linalg.inv(model.mass_matrix(model.configuration(q))) for q in samples.q]
    friction_rate = allowance * np.max([np.diag(inverse) for inverse in inverses], axis=0) / STA_RATE_WINDOW
    rate = np.maximum(np.array(gains["beta"]) / 1.1 - friction_rate, 1.0)
    old = {"k1": gains["k1"], "k2": gains["k2"], "alpha": (1.5 * np.sqrt(rate)).tolist(), "beta": (1.1 * rate).tolist()}
    result = Scenario(robot=robot, controller="sta", gains=old, plant={"preset": "realistic"}).build().run()
    error = tracking_metrics(result).max_abs_position_error
    tolerance = np.array(simulation.metadata["tracking_tolerance"])
    assert ratio < 1.0 < np.max(error / tolerance)


def test_placeholder_limits_are_named_and_replaced():
    scenario = Scenario(robot=str(URDFS / "placeholder_tree.urdf"))
    robot = scenario.load_robot()
    warnings = robot.warnings()
    (effort,) = [w for w in warnings if w.startswith("effort limits of")]
    # every joint: the elbows by the 1e6 rad/s^2 test, the 1e4 N m torso and shoulders by the 1000 N m one
    assert "['torso_yaw', 'left_shoulder', 'left_elbow', 'right_shoulder', 'right_elbow']" in effort
    (velocity,) = [w for w in warnings if w.startswith("velocity limits of")]
    assert "5e+04" in velocity and "torso_yaw" in velocity
    working = robot.working_limits()
    np.testing.assert_allclose(working.velocity, 10.0)
    assert np.all(working.effort < 0.2 * robot.effort_limit)
    reference = scenario.plan_reference(robot).trajectory
    speed = np.abs(reference.sample_many(np.linspace(0, reference.duration, 101)).v).max()
    assert speed <= 2.5 + 1e-9  # a quarter of the sensible 10 rad/s, not of 50000
    gains = scenario.build_controller(robot, reference).parameters()
    assert np.all(np.array(gains["switching_gain"]) < working.effort)
    result = scenario.build().run()
    assert np.all(np.isfinite(result.q)) and tracking_metrics(result).max_abs_position_error.max() < 0.01
    for controller in ("vs", "vs-implicit", "vs-eq", "sta"):  # and on the realistic plant, whose friction follows
        ratio, _ = realistic_ratio(str(URDFS / "placeholder_tree.urdf"), controller)
        assert ratio < 1.0, controller


def test_an_undeclared_namespace_prefix_is_read_with_a_warning_and_defects_still_refused(tmp_path):
    robot = scara_pin.load_robot(URDFS / "ur5e_drake.urdf")
    assert robot.nv == 6
    assert "undeclared namespace prefix 'drake:' ignored" in robot.warnings()[0]
    text = (URDFS / "ur5e_drake.urdf").read_text()
    broken = tmp_path / "broken.urdf"
    broken.write_text(text.replace("</robot>", "<link name='x'></robot>"))  # unclosed: a real defect
    with pytest.raises(scara_pin.InvalidURDF, match="malformed XML"):
        scara_pin.load_robot(broken)
    twice = tmp_path / "twice.urdf"
    twice.write_text(text.replace('<link name="wrist_3_link">', '<link name="wrist_2_link">'))
    with pytest.raises(scara_pin.InvalidURDF, match="two links are named 'wrist_2_link'"):
        scara_pin.load_robot(twice)
