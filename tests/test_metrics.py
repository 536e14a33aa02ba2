"""Metrics against values worked out by hand on a result built by hand."""

from __future__ import annotations

import numpy as np
import pytest

from scara_pin.metrics import tool_metrics, tool_path, tracking_metrics, with_tool_path
from scara_pin.results import SimulationResult
from scara_pin.trajectories import Reference


def hand_result(kinds=("revolute", "prismatic")):
    t = np.array([0.0, 0.1, 0.2, 0.3, 0.4])
    position = np.array([[0.0, 1.0], [0.3, 1.1], [0.1, 0.8], [-0.2, 1.0], [0.05, 1.02]])
    desired = np.array([[0.0, 1.0], [0.1, 1.0], [0.2, 1.0], [0.0, 1.0], [0.0, 1.0]])
    v = np.array([[0.0, 0.0], [1.0, -1.0], [2.0, 0.5], [0.0, 0.0], [-1.0, 0.0]])
    desired_v = np.array([[0.0, 0.0], [0.5, 0.0], [0.5, 0.0], [0.5, 0.0], [0.0, 0.0]])
    tau = np.array([[1.0, -2.0], [3.0, 2.0], [-1.0, 2.0], [0.0, -4.0], [5.0, 0.0]])
    return SimulationResult(
        robot="hand",
        controller="none",
        joint_names=("a", "b"),
        joint_kinds=kinds,
        t=t,
        q=position.copy(),
        position=position,
        v=v,
        reference=Reference(desired, desired_v, np.zeros_like(desired)),
        tau=tau,
        saturated=np.abs(tau) >= np.array([5.0, 4.0]),
        sigma=None,
        effort_limit=np.array([5.0, 4.0]),
        control_period=0.1,
        plant_step=0.1,
        integrator="rk4",
        wall_time_s=1.0,
        parameters={},
        metadata={},
    )


def test_whole_run_metrics_by_hand():
    metrics = tracking_metrics(hand_result())
    # errors: a = [0, .2, -.1, -.2, .05], b = [0, .1, -.2, 0, .02]
    np.testing.assert_allclose(metrics.max_abs_position_error, [0.2, 0.2], atol=1e-15)
    np.testing.assert_allclose(
        metrics.rms_position_error,
        [np.sqrt((0.04 + 0.01 + 0.04 + 0.0025) / 5), np.sqrt((0.01 + 0.04 + 0.0004) / 5)],
        rtol=1e-12,
    )
    np.testing.assert_allclose(metrics.final_position_error, [0.05, 0.02], atol=1e-15)
    # velocity errors: a = [0, .5, 1.5, -.5, -1], b = [0, -1, .5, 0, 0]
    np.testing.assert_allclose(metrics.max_abs_velocity_error, [1.5, 1.0])
    np.testing.assert_allclose(metrics.max_abs_torque, [5.0, 4.0])
    # TV: a = 2 + 4 + 1 + 5, b = 4 + 0 + 6 + 4
    np.testing.assert_allclose(metrics.torque_total_variation, [12.0, 14.0])
    np.testing.assert_allclose(metrics.saturated_fraction, [0.2, 0.2])


def test_window_is_inclusive_at_both_ends():
    metrics = tracking_metrics(hand_result(), start=0.1, stop=0.3)
    np.testing.assert_allclose(metrics.max_abs_position_error, [0.2, 0.2], atol=1e-15)
    np.testing.assert_allclose(metrics.final_position_error, [-0.2, 0.0], atol=1e-15)
    np.testing.assert_allclose(metrics.torque_total_variation, [4.0 + 1.0, 0.0 + 6.0])
    np.testing.assert_allclose(metrics.saturated_fraction, [0.0, 1 / 3])
    np.testing.assert_allclose(metrics.rms_position_error[1], np.sqrt((0.01 + 0.04) / 3), rtol=1e-12)


def test_continuous_joint_errors_are_wrapped():
    result = hand_result(kinds=("continuous", "prismatic"))
    position = result.position.copy()
    position[2, 0] = 0.2 + 2 * np.pi - 0.1  # 2 pi - 0.1 rad ahead is 0.1 rad behind
    wrapped = tracking_metrics(SimulationResult(**{**result.__dict__, "position": position}))
    assert wrapped.max_abs_position_error[0] == pytest.approx(0.2, abs=1e-12)
    assert tracking_metrics(result).as_dict()["max_abs_position_error"] == pytest.approx([0.2, 0.2])


# ------------------------------------------------------------------------------ the tool frame
# Independent truth: the 2-link SCARA written out from PAPER.md's Table A1 (l1 = l2 = 0.25 m),
# joint 1 at the catalog's 0.5 m above the floor and the quill locked 0.14 m down.
L1, L2, TOOL_HEIGHT = 0.25, 0.25, 0.5 - 0.14


def scara_tool(coordinates):
    """Closed-form tool origin (N, 3) [m] and yaw (N,) [rad] of the paper's 2-DOF SCARA."""
    q1, q2 = coordinates[:, 0], coordinates[:, 1]
    x = L1 * np.cos(q1) + L2 * np.cos(q1 + q2)
    y = L1 * np.sin(q1) + L2 * np.sin(q1 + q2)
    return np.column_stack([x, y, np.full_like(x, TOOL_HEIGHT)]), q1 + q2


def joint_result(robot, position, desired):
    """A result of ``robot`` whose joints are ``position`` and whose reference is ``desired`` (N, nv)."""
    ticks = len(position)
    zeros = np.zeros_like(position)
    return SimulationResult(
        robot=robot.name,
        controller="none",
        joint_names=robot.joint_names,
        joint_kinds=tuple(kind.value for kind in robot.joint_kinds),
        t=np.linspace(0.0, 0.1 * (ticks - 1), ticks),
        q=robot.configuration(position),
        position=position,
        v=zeros,
        reference=Reference(desired, zeros, zeros),
        tau=zeros,
        saturated=np.zeros(position.shape, dtype=bool),
        sigma=None,
        effort_limit=np.asarray(robot.effort_limit),
        control_period=0.1,
        plant_step=0.1,
        integrator="rk4",
        wall_time_s=1.0,
        parameters={},
        metadata={},
    )


@pytest.fixture(scope="module")
def scara():
    from scara_pin import load_robot

    return load_robot("scara")


def test_scara_tool_error_is_the_closed_form_two_link_arm(scara):
    rng = np.random.default_rng(7)
    desired = rng.uniform([-2.2, -1.8], [2.2, 1.8], size=(50, 2))
    position = desired + rng.normal(0.0, [0.02, 0.05], size=(50, 2))  # joint errors differ per joint
    path = tool_path(joint_result(scara, position, desired), scara)
    actual_origin, actual_yaw = scara_tool(position)
    desired_origin, desired_yaw = scara_tool(desired)
    assert path.frame == "link4"
    np.testing.assert_allclose(path.position, actual_origin, atol=1e-12)
    np.testing.assert_allclose(path.desired_position, desired_origin, atol=1e-12)
    np.testing.assert_allclose(path.position_error_norm, np.linalg.norm(actual_origin - desired_origin, axis=1))
    # Every axis is vertical: the orientation error is the yaw difference, e1 + e2.
    np.testing.assert_allclose(path.orientation_error, np.abs(actual_yaw - desired_yaw), rtol=1e-9, atol=1e-14)


def test_tool_metrics_are_max_rms_final_in_mm_and_mrad(scara):
    desired = np.tile([0.3, -0.4], (5, 1))
    # Joint 2 off by these angles: the tool is off by a chord 2 l2 sin(|e|/2), its yaw by |e|.
    offsets = np.array([0.0, 0.004, -0.010, 0.002, 0.001])
    position = desired + np.column_stack([np.zeros(5), offsets])
    result = with_tool_path(joint_result(scara, position, desired), scara)
    metrics = tool_metrics(result)
    chord_mm = 1e3 * 2 * L2 * np.sin(np.abs(offsets) / 2)
    assert metrics.frame == "link4"
    assert metrics.max_position_error_mm == pytest.approx(chord_mm.max(), rel=1e-9)
    assert metrics.rms_position_error_mm == pytest.approx(np.sqrt(np.mean(chord_mm**2)), rel=1e-9)
    assert metrics.final_position_error_mm == pytest.approx(chord_mm[-1], rel=1e-9)
    assert metrics.max_orientation_error_mrad == pytest.approx(10.0, rel=1e-9)
    assert metrics.rms_orientation_error_mrad == pytest.approx(1e3 * np.sqrt(np.mean(offsets**2)), rel=1e-9)
    assert metrics.final_orientation_error_mrad == pytest.approx(1.0, rel=1e-9)
    window = tool_metrics(result, start=0.25, stop=0.35)  # the tick at 0.3 s only
    assert window.max_position_error_mm == pytest.approx(chord_mm[3], rel=1e-9)
    assert metrics.as_dict()["tool_max_orientation_error_mrad"] == pytest.approx(10.0, rel=1e-9)
    assert metrics.as_dict()["tool_frame"] == "link4"


@pytest.mark.parametrize("offset", [1e-7, 1e-3, 0.5, 3.0])
def test_a_turn_of_the_last_wrist_joint_is_a_pure_orientation_error(offset):
    """UR5's tool0 sits on wrist 3's axis: turning that joint by d moves the tool by 0 and turns it by |d|."""
    from scara_pin import load_robot

    ur5 = load_robot("ur5")
    rng = np.random.default_rng(3)
    desired = rng.uniform(-2.0, 2.0, size=(6, ur5.nv))
    position = desired.copy()
    position[:, -1] += offset * np.array([1, -1, 1, -1, 1, -1])
    path = tool_path(joint_result(ur5, position, desired), ur5)
    assert path.frame == "tool0"
    np.testing.assert_allclose(path.position_error_norm, 0.0, atol=1e-12)
    np.testing.assert_allclose(path.orientation_error, offset, rtol=1e-9)


def test_orientation_angle_is_pinocchios_log3_norm():
    import pinocchio as pin

    from scara_pin.results import orientation_angle

    rng = np.random.default_rng(11)
    desired = np.array([pin.exp3(rng.normal(size=3)) for _ in range(40)])
    turns = rng.normal(size=(40, 3)) * rng.uniform(0.0, 1.0, size=(40, 1))
    actual = np.array([d @ pin.exp3(w) for d, w in zip(desired, turns, strict=True)])
    expected = [np.linalg.norm(pin.log3(d.T @ a)) for d, a in zip(desired, actual, strict=True)]
    np.testing.assert_allclose(orientation_angle(desired, actual), expected, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(orientation_angle(desired, actual), np.linalg.norm(turns, axis=1), rtol=1e-9)


def test_tool_frame_can_be_chosen_and_an_unknown_one_is_named(scara):
    from scara_pin import UnknownFrame

    desired = np.array([[0.2, 0.3], [0.2, 0.3]])
    position = desired + np.array([[0.0, 0.0], [0.01, 0.0]])
    elbow = tool_path(joint_result(scara, position, desired), scara, "link2")  # joint 2's frame: 0.25 m out
    np.testing.assert_allclose(elbow.position_error_norm, [0.0, 2 * L1 * np.sin(0.005)], rtol=1e-9, atol=1e-15)
    with pytest.raises(UnknownFrame, match=r"unknown frame 'tcp'; frames of scara are \['base_link', 'joint1'"):
        tool_path(joint_result(scara, position, desired), scara, "tcp")
    assert issubclass(UnknownFrame, LookupError)


def test_tool_metrics_need_a_tool_path_and_matching_joints(scara):
    from scara_pin import InvalidArgument, load_robot

    result = joint_result(scara, np.zeros((3, 2)), np.zeros((3, 2)))
    with pytest.raises(InvalidArgument, match="carries no tool path; add it with"):
        tool_metrics(result)
    with pytest.raises(InvalidArgument, match="do not match robot ur5's"):
        tool_path(result, load_robot("ur5"))


def test_tool_paths_of_several_results_are_each_ones_own(scara):
    from scara_pin.metrics import tool_paths

    rng = np.random.default_rng(5)
    shared = rng.uniform(-1.0, 1.0, size=(4, 2))
    results = [
        joint_result(scara, shared + rng.normal(0.0, 0.01, size=(4, 2)), shared),
        joint_result(scara, shared + rng.normal(0.0, 0.01, size=(4, 2)), shared),
        joint_result(scara, shared, shared + 0.1),  # a reference of its own
    ]
    for together, result in zip(tool_paths(results, scara), results, strict=True):
        alone = tool_path(result, scara)
        for a, b in zip(together, alone, strict=True):
            np.testing.assert_array_equal(a, b)
