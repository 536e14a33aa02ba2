"""Metrics against values worked out by hand on a result built by hand."""

from __future__ import annotations

import numpy as np
import pytest

from scara_pin.metrics import tracking_metrics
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
