"""Other URDF arms with no option: default reference and VS gains, gravity, every joint kind."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import scara_pin
from scara_pin.metrics import tracking_metrics
from scara_pin.scenario import ReferenceSpec, Scenario, default_reference

ARMS = ["ur5", "panda", "kinova", "z1", "xarm7", "scara-4dof"]


@pytest.fixture(scope="module")
def default_runs():
    return {}


def run_default(name, cache, **changes):
    key = (name, tuple(sorted(changes.items())))
    if key not in cache:
        cache[key] = Scenario(robot=name, **changes).build().run()
    return cache[key]


@pytest.mark.parametrize("name", ARMS)
def test_default_vs_tracks_within_005_rad_inside_effort_limits(name, default_runs):
    result = run_default(name, default_runs)
    metrics = tracking_metrics(result)
    assert metrics.max_abs_position_error.max() < 0.05
    assert np.all(metrics.max_abs_torque < result.effort_limit)
    assert not result.saturated.any()


@pytest.mark.parametrize("name", ARMS)
def test_default_reference_is_inside_the_limits(load, name):
    robot = load(name)
    reference = default_reference(robot)
    for point in (reference["start"], reference["goal"]):
        assert np.all(np.asarray(point) >= robot.position_lower) and np.all(np.asarray(point) <= robot.position_upper)
    assert np.all(np.asarray(reference["max_velocity"]) <= robot.velocity_limit)


def test_panda_fingers_are_locked_by_default(load):
    assert len(load("panda").joint_names) == 7


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_gravity_compensation_is_what_holds_a_vertical_arm(name, default_runs):
    with_gravity = tracking_metrics(run_default(name, default_runs)).max_abs_position_error.max()
    without = Scenario(robot=name, gains={"gravity_compensation": False}).build().run()
    # Without G the switched term (sized for friction and the model error too) must carry the
    # weight inside its layer: the error grows several times (x49 on UR5, x4.6 on Panda).
    assert with_gravity < 0.05 and tracking_metrics(without).max_abs_position_error.max() > 4 * with_gravity


def test_continuous_joint_error_is_an_angle_difference():
    # Joint 1 of the Kinova is continuous: move it through +pi, where atan2 wraps to -pi.
    base = Scenario(robot="kinova")
    robot = base.load_robot()
    start = np.array(default_reference(robot)["start"])
    start[0] = 3.0
    goal = start.copy()
    goal[0] = 3.4
    scenario = dataclasses.replace(base, reference=ReferenceSpec(start=tuple(start), goal=tuple(goal)))
    result = scenario.build().run()
    assert result.q[-1, 0] < 0  # cos(3.4) < 0, sin(3.4) < 0: the configuration did wrap
    assert abs(result.position[-1, 0] - 3.4) < 1e-3  # coordinates are unwrapped onto the reference
    assert tracking_metrics(result).max_abs_position_error.max() < 0.05


def test_prismatic_quill_carries_its_weight(default_runs):
    result = run_default("scara-4dof", default_runs)
    assert result.joint_kinds[2] == "prismatic"
    # Holding the quill still takes about its weight, -(m3 + m4) g, through the gravity term.
    assert result.tau[-1, 2] == pytest.approx(-3.5 * 9.81, rel=1e-3)


@pytest.mark.parametrize("mass_scale", [1.2, 1.3])
@pytest.mark.parametrize("controller", ["vs", "vs-eq"])
@pytest.mark.parametrize("name", scara_pin.known_robot_names())
def test_sliding_mode_covers_a_heavier_plant_within_the_layer_bound(name, controller, mass_scale):
    """u0 covers a 30 % model error on gravity and motion, so |e| <= eps / k1 (tuning's docstring)."""
    simulation = Scenario(robot=name, controller=controller, mass_scale=mass_scale).build()
    result = simulation.run()
    parameters = simulation.controller.parameters()
    bound = np.array(parameters["boundary_layer"]) / np.array(parameters["k1"])
    ratio = tracking_metrics(result).max_abs_position_error / bound
    assert ratio.max() < 1.0, dict(zip(result.joint_names, ratio.round(2), strict=True))
    assert result.joint_limit_violations == ()
