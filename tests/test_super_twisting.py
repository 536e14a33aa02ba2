"""Super-twisting: the implicit step solves its own equations, the integral is bounded, the paper case's targets."""

from __future__ import annotations

import numpy as np
import pytest

from scara_pin.controllers import SuperTwistingController
from scara_pin.metrics import tracking_metrics
from scara_pin.scenario import Scenario
from scara_pin.trajectories import Reference

from .conftest import random_state

GAINS = {"k1": [12.0, 7.0], "k2": [1.3, 0.6], "alpha": [30.0, 11.0], "beta": [900.0, 300.0], "control_period": 2e-3}


def test_the_step_satisfies_the_implicit_equations(scara, rng):
    """sigma+ = sigma_free + g w, w = -alpha sqrt(|sigma+| / b) s + z+, z+ = z - T beta s, s in Sgn(sigma+)."""
    controller = SuperTwistingController(scara, **GAINS)
    k1, k2 = np.array(GAINS["k1"]), np.array(GAINS["k2"])
    alpha, beta, period = np.array(GAINS["alpha"]), np.array(GAINS["beta"]), GAINS["control_period"]
    for _ in range(60):
        q, v = random_state(scara, rng, speed=0.5)
        ref = Reference(scara.coordinates(q) + rng.normal(0, 2e-3, 2), v + rng.normal(0, 2e-2, 2), rng.normal(0, 1, 2))
        z = controller.integral
        w = controller.compute(0.0, q, v, ref) - scara.gravity(q)
        if controller.saturated.any():
            continue
        inverse = np.linalg.inv(scara.mass_matrix(q))
        coriolis = scara.bias(q, v) - scara.gravity(q)
        c = k1 * period + k2
        sigma_free = k1 * (q - ref.q) + c * (v - period * inverse @ coriolis - ref.v - period * ref.a)
        g = c * period * np.diag(inverse)
        sigma_next = sigma_free + g * w
        z_next = controller.integral
        b = k2 * np.diag(inverse)
        for i in range(2):
            if abs(sigma_next[i]) < 1e-10:  # sliding: z+ = w within T beta of z
                assert abs(w[i] - z[i]) <= period * beta[i] * (1 + 1e-9) and z_next[i] == pytest.approx(w[i])
            else:
                s = np.sign(sigma_next[i])
                assert z_next[i] == pytest.approx(z[i] - period * beta[i] * s, rel=1e-9, abs=1e-9)
                expected = -alpha[i] * np.sqrt(abs(sigma_next[i]) / b[i]) * s + z_next[i]
                assert w[i] == pytest.approx(expected, rel=1e-7, abs=1e-7)


def test_the_integral_stays_inside_the_effort_room(scara):
    controller = SuperTwistingController(scara, **{**GAINS, "beta": [1e6, 1e6]})
    for k in range(200):  # a large error that does not go away: z would wind up without the bound
        controller.compute(
            k * 2e-3, np.array([0.5, -0.5]), np.zeros(2), Reference(np.zeros(2), np.zeros(2), np.zeros(2))
        )
    np.testing.assert_array_less(np.abs(controller.integral), np.array([333.0, 157.0]) + 1e-9)
    controller.reset()
    np.testing.assert_array_equal(controller.integral, 0.0)


def test_paper_case_targets_at_1ms():
    metrics = tracking_metrics(Scenario(controller="sta").build().run())
    assert np.all(metrics.max_abs_position_error <= 1e-3)  # measured 3.7e-4 / 8.7e-4 rad
    assert np.all(metrics.torque_total_variation <= 300.0)  # measured 130 / 60 N m
    heavier = tracking_metrics(Scenario(controller="sta", mass_scale=1.3).build().run())
    assert np.all(heavier.max_abs_position_error <= 2e-3)


def test_explicit_euler_of_the_same_law_would_chatter():
    """The reason for the implicit step: explicit Euler with the rule's gains at 1 ms."""
    simulation = Scenario(controller="sta").build()
    parameters = simulation.controller.parameters()
    robot, reference = simulation.plant, simulation.reference
    k1, k2 = np.array(parameters["k1"]), np.array(parameters["k2"])
    alpha, beta = np.array(parameters["alpha"]), np.array(parameters["beta"])
    q, v, z, period = robot.configuration(reference.start), np.zeros(2), np.zeros(2), 1e-3
    from scara_pin.plant import RigidBodyPlant

    plant, torques = RigidBodyPlant(robot), []
    for k in range(1000):
        ref = reference.sample(k * period)
        sigma = k1 * (q - ref.q) + k2 * (v - ref.v)
        b = k2 * np.diag(np.linalg.inv(robot.mass_matrix(q)))
        tau = np.clip(-alpha * np.sqrt(np.abs(sigma) / b) * np.sign(sigma) + z, -robot.effort_limit, robot.effort_limit)
        z = z - period * beta * np.sign(sigma)
        q, v = plant.step(q, v, tau, period)
        torques.append(tau)
    explicit = np.abs(np.diff(np.array(torques), axis=0)).sum(axis=0)
    implicit = tracking_metrics(simulation.run(), stop=0.999).torque_total_variation
    assert np.all(explicit > 5.0 * implicit), (explicit, implicit)  # measured 1740 / 824 against 13x less


def test_the_coupled_step_satisfies_the_coupled_inclusion(scara4, rng):
    """sigma+ = sigma_free + diag(c) T H^-1 w, and per joint the law at sigma+ (as the scalar test)."""
    k1, k2 = np.array([12.0, 7.0, 20.0, 5.0]), np.array([1.3, 0.6, 1.0, 2.0])
    alpha, beta, period = np.array([30.0, 11.0, 400.0, 2.0]), np.array([900.0, 300.0, 5e4, 40.0]), 2e-3
    controller = SuperTwistingController(
        scara4, k1=k1, k2=k2, alpha=alpha, beta=beta, control_period=period, coupled=True
    )
    for _ in range(40):
        q, v = random_state(scara4, rng, speed=0.3)
        coords = scara4.coordinates(q)
        ref = Reference(coords + rng.normal(0, 1e-3, 4), v + rng.normal(0, 1e-2, 4), rng.normal(0, 1, 4))
        z = controller.integral
        w = controller.compute(0.0, q, v, ref) - scara4.gravity(q)
        if controller.saturated.any():
            continue
        inverse = np.linalg.inv(scara4.mass_matrix(q))
        coriolis = scara4.bias(q, v) - scara4.gravity(q)
        c = k1 * period + k2
        sigma_free = k1 * (q - ref.q) + c * (v - period * inverse @ coriolis - ref.v - period * ref.a)
        sigma_next = sigma_free + c * (period * inverse @ w)
        z_next, b = controller.integral, k2 * np.diag(inverse)
        for i in range(4):
            if abs(sigma_next[i]) < 1e-10:
                assert abs(w[i] - z[i]) <= period * beta[i] * (1 + 1e-7) and z_next[i] == pytest.approx(w[i])
            else:
                s = np.sign(sigma_next[i])
                assert z_next[i] == pytest.approx(z[i] - period * beta[i] * s, rel=1e-9, abs=1e-9)
                expected = -alpha[i] * np.sqrt(abs(sigma_next[i]) / b[i]) * s + z_next[i]
                assert w[i] == pytest.approx(expected, rel=1e-6, abs=1e-6)


def test_coupled_sta_on_ur5_meets_the_paper_case_targets():
    metrics = tracking_metrics(Scenario(robot="ur5", controller="sta", gains={"coupled": True}).build().run())
    assert np.all(metrics.max_abs_position_error <= 1e-3)  # measured 6.3e-5 rad
    assert np.all(metrics.torque_total_variation <= 300.0)  # measured 79 N m
