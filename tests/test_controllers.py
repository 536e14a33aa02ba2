"""Controllers: the laws as written, effort limits, anti-windup, validation."""

from __future__ import annotations

import numpy as np
import pytest

from scara_pin import InvalidGain, InvalidState
from scara_pin.controllers import (
    ComputedTorqueController,
    EquivalentControlSlidingMode,
    PDController,
    PDGravityController,
    PIDController,
    SlidingModeController,
)
from scara_pin.trajectories import Reference


def reference(q, v=None, a=None):
    q = np.asarray(q, dtype=float)
    zero = np.zeros_like(q)
    return Reference(q, zero if v is None else np.asarray(v, float), zero if a is None else np.asarray(a, float))


def vs(robot, **overrides):
    gains = {"k1": 10.0, "k2": 1.0, "switching_gain": 20.0, "boundary_layer": 0.1, **overrides}
    return SlidingModeController(robot, **gains)


def test_vs_inside_the_boundary_layer_is_linear_plus_gravity(scara4):
    controller = vs(scara4)
    q, v = np.array([0.1, 0.2, 0.3, 0.0]), np.array([0.0, 0.001, 0.0, 0.0])
    ref = reference([0.099, 0.2, 0.3, 0.0], [0.0, 0.0, 0.0, 0.001])
    sigma = 10.0 * np.array([0.001, 0.0, 0.0, 0.0]) + 1.0 * np.array([0.0, 0.001, 0.0, -0.001])
    tau = controller.compute(0.0, q, v, ref)
    np.testing.assert_allclose(controller.sigma, sigma, atol=1e-15)
    np.testing.assert_allclose(tau, -20.0 * sigma / 0.1 + scara4.gravity(q), atol=1e-12)


def test_vs_outside_the_layer_switches_at_u0(scara):
    controller = vs(scara, switching_gain=[70.0, 50.0], boundary_layer=[0.05, 0.15])
    tau = controller.compute(0.0, np.array([0.5, -0.5]), np.zeros(2), reference([0.0, 0.0]))
    np.testing.assert_allclose(tau, [-70.0, 50.0])


def test_vs_with_zero_boundary_layer_is_an_ideal_relay(scara):
    controller = vs(scara, boundary_layer=0.0)
    tau = controller.compute(0.0, np.array([1e-9, -1e-9]), np.zeros(2), reference([0.0, 0.0]))
    np.testing.assert_allclose(tau, [-20.0, 20.0])


def test_vs_without_gravity_compensation(scara4):
    controller = vs(scara4, gravity_compensation=False)
    q = np.array([0.0, 0.0, 0.2, 0.0])
    np.testing.assert_allclose(controller.compute(0.0, q, np.zeros(4), reference(q)), 0.0)


def test_torque_is_limited_and_saturation_reported(scara):
    controller = PDController(scara, kp=1e6, kd=0.0)
    tau = controller.compute(0.0, np.array([1.0, 0.0]), np.zeros(2), reference([0.0, 0.0]))
    np.testing.assert_allclose(tau, [-333.0, 0.0])
    np.testing.assert_array_equal(controller.saturated, [True, False])


def test_computed_torque_linearises_the_exact_model(scara4, rng):
    controller = ComputedTorqueController(scara4, kp=100.0, kd=20.0)
    q, v = np.array([0.3, -0.5, 0.25, 1.0]), rng.uniform(-0.5, 0.5, 4)
    ref = reference([0.31, -0.52, 0.26, 0.9], rng.uniform(-0.5, 0.5, 4), rng.uniform(-1, 1, 4))
    tau = controller.compute(0.0, q, v, ref)
    expected = ref.a - 20.0 * (v - ref.v) - 100.0 * (q - ref.q)
    np.testing.assert_allclose(scara4.forward_dynamics(q, v, tau), expected, atol=1e-9)


def test_equivalent_control_adds_the_model_to_the_switched_law(scara4, rng):
    gains = {"k1": 10.0, "k2": 1.0, "switching_gain": 5.0, "boundary_layer": 0.2}
    q, v = np.array([0.3, -0.5, 0.25, 1.0]), rng.uniform(-0.5, 0.5, 4)
    ref = reference([0.31, -0.52, 0.26, 0.9], rng.uniform(-0.5, 0.5, 4), rng.uniform(-1, 1, 4))
    tau = EquivalentControlSlidingMode(scara4, **gains).compute(0.0, q, v, ref)
    switched = SlidingModeController(scara4, gravity_compensation=False, **gains).compute(0.0, q, v, ref)
    model = scara4.inverse_dynamics(q, v, ref.a - 10.0 * (v - ref.v))
    np.testing.assert_allclose(tau, model + switched, atol=1e-9)


def test_pd_gravity_adds_gravity(scara4):
    q = np.array([0.0, 0.0, 0.3, 0.0])
    pd = PDController(scara4, kp=10.0, kd=1.0).compute(0.0, q, np.zeros(4), reference(q + 0.01))
    pdg = PDGravityController(scara4, kp=10.0, kd=1.0).compute(0.0, q, np.zeros(4), reference(q + 0.01))
    np.testing.assert_allclose(pdg - pd, scara4.gravity(q), atol=1e-12)


def test_pid_integrates_and_resets(scara):
    controller = PIDController(scara, kp=1.0, ki=2.0, kd=0.0)
    q, ref = np.array([0.1, 0.0]), reference([0.0, 0.0])
    for k in range(11):
        controller.compute(k * 0.01, q, np.zeros(2), ref)
    np.testing.assert_allclose(controller.integral, [0.1 * 0.1, 0.0], atol=1e-12)
    controller.reset()
    np.testing.assert_allclose(controller.integral, 0.0)


def test_pid_anti_windup_stops_integrating_when_saturated(scara):
    controller = PIDController(scara, kp=1e5, ki=100.0, kd=0.0)
    q, ref = np.array([0.1, 0.0]), reference([0.0, 0.0])
    for k in range(1000):
        tau = controller.compute(k * 0.001, q, np.zeros(2), ref)
    assert tau[0] == -333.0
    # The first call already saturated joint 1, so its integrator never wound up; joint 2 has no error.
    np.testing.assert_array_equal(controller.integral, [0.0, 0.0])
    controller.compute(1.0, np.array([-0.1, 0.0]), np.zeros(2), ref)  # error reverses: unwinding is allowed
    assert controller.integral[0] == pytest.approx(-0.1 * 0.001)


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda r: vs(r, k1=[1.0, 2.0, 3.0]), r"gain k1 must be a scalar or have 2 entries"),
        (lambda r: vs(r, k2=0.0), "gain k2 must be > 0"),
        (lambda r: vs(r, boundary_layer=-0.1), r"boundary_layer \(eps\) must be >= 0"),
        (lambda r: vs(r, switching_gain=np.nan), r"switching_gain \(u0\) must be finite"),
        (lambda r: PDController(r, kp=-1.0, kd=1.0), "gain kp must be > 0"),
        (lambda r: PIDController(r, kp=1.0, ki=-1.0, kd=1.0), "gain ki must be >= 0"),
    ],
)
def test_invalid_gains(scara, make, match):
    with pytest.raises(InvalidGain, match=match):
        make(scara)
    assert issubclass(InvalidGain, ValueError)


def test_bad_state_is_rejected(scara):
    controller = vs(scara)
    with pytest.raises(InvalidState, match=r"q of shape \(2,\)"):
        controller.compute(0.0, np.zeros(3), np.zeros(2), reference([0.0, 0.0]))
    with pytest.raises(InvalidState, match="non-finite torque"):
        controller.compute(0.0, np.array([np.nan, 0.0]), np.zeros(2), reference([0.0, 0.0]))
