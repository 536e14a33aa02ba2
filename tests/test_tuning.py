"""Gain rules: what they promise about the sampled loop, checked against simulation."""

from __future__ import annotations

import numpy as np
import pytest

from scara_pin import IncompleteModel, paper
from scara_pin.metrics import tracking_metrics
from scara_pin.scenario import Scenario
from scara_pin.tuning import (
    boundary_layer_contraction,
    default_gains,
    dynamics_envelope,
    rule_gains,
    sampled_loop_gain,
)


def test_paper_gains_are_the_default_for_the_paper_scara(scara):
    reference = Scenario().trajectory(scara)
    assert default_gains("vs", scara, reference, 1e-3) == paper.PAPER_GAINS


def test_paper_gains_exceed_the_chattering_threshold_at_the_start(scara):
    gain = np.array(paper.PAPER_GAINS["switching_gain"]) / np.array(paper.PAPER_GAINS["boundary_layer"])
    # Independent of the library: eigenvalues of I - T H^-1 K with H from the tables by hand.
    from .test_robot import planar_two_link

    inertia, _ = planar_two_link(np.zeros(2), np.zeros(2))
    by_hand = np.abs(np.linalg.eigvals(np.eye(2) - 1e-3 * np.linalg.inv(inertia) * gain)).max()
    assert boundary_layer_contraction(scara, np.zeros(2), gain, 1e-3) == pytest.approx(by_hand)
    assert by_hand > 1.0 > boundary_layer_contraction(scara, np.array([0.0, 1.0]), gain, 1e-3)


@pytest.mark.parametrize("name", ["ur5", "panda", "kinova", "scara-4dof"])
def test_vs_rule_puts_the_sampled_loop_gain_at_one(load, name):
    robot = load(name)
    reference = Scenario(robot=name).trajectory(robot)
    gains = default_gains("vs", robot, reference, 1e-3)
    velocity_gain = np.array(gains["switching_gain"]) * np.array(gains["k2"]) / np.array(gains["boundary_layer"])
    assert sampled_loop_gain(dynamics_envelope(robot, reference), velocity_gain, 1e-3) == pytest.approx(1.0)
    np.testing.assert_allclose(gains["k1"], 50.0)
    envelope = dynamics_envelope(robot, reference)
    assert np.all(np.array(gains["switching_gain"]) + envelope.max_gravity <= 0.9 * robot.effort_limit + 1e-9)


def test_rule_gains_on_the_papers_arm_and_move_do_not_chatter(scara):
    rule = rule_gains("vs", scara, Scenario().trajectory(scara), 1e-3)
    assert rule["k1"] == [50.0, 50.0]
    metrics = tracking_metrics(Scenario(gains=rule).build().run())
    paper_metrics = tracking_metrics(Scenario().build().run())
    assert metrics.torque_total_variation.max() < 500.0 < paper_metrics.torque_total_variation.min()
    assert np.all(metrics.max_abs_position_error < paper_metrics.max_abs_position_error)


def test_arm_too_weak_for_its_weight_is_reported(tmp_path):
    from scara_pin import load_robot

    urdf = tmp_path / "weak.urdf"
    urdf.write_text(
        """<robot name="weak"><link name="base"/>
        <link name="arm"><inertial><origin xyz="0.5 0 0"/><mass value="10"/>
        <inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
        <joint name="shoulder" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 1 0"/>
        <limit lower="-1" upper="1" effort="5" velocity="1"/></joint></robot>"""
    )
    robot = load_robot(urdf)
    reference = Scenario(robot=str(urdf)).trajectory(robot)
    with pytest.raises(IncompleteModel, match=r"\['shoulder'\] cannot hold the arm against gravity"):
        default_gains("vs", robot, reference, 1e-3)


@pytest.mark.parametrize("controller", ["pd", "pdg", "pid"])
def test_classical_defaults_respect_the_sampled_bound_on_a_coupled_arm(load, controller):
    robot = load("xarm7")
    reference = Scenario(robot="xarm7").trajectory(robot)
    gains = default_gains(controller, robot, reference, 1e-3)
    loop = sampled_loop_gain(dynamics_envelope(robot, reference), np.array(gains["kd"]), 1e-3)
    assert loop <= 1.0 + 1e-9
    result = Scenario(robot="xarm7", controller=controller, hold=0.2).build().run()
    assert tracking_metrics(result).torque_total_variation.max() < 1000.0
