"""Super-twisting: the implicit step solves its own equations, the integral is bounded, the targets."""

from __future__ import annotations

import numpy as np
import pytest

from scara_pin.controllers import SuperTwistingController
from scara_pin.errors import InvalidGain
from scara_pin.metrics import tracking_metrics
from scara_pin.plant import RigidBodyPlant
from scara_pin.scenario import Scenario
from scara_pin.trajectories import Reference

from .conftest import random_state


@pytest.mark.parametrize("name", ["scara", "scara-4dof"])
def test_the_step_satisfies_the_implicit_equations(load, rng, name):
    """u = G + H nu; sigma+ = sigma_free + (k1 T + k2) T nu; nu = -alpha sqrt(|sigma+| / k2) s + z+,
    z+ = z - T beta s, s in Sgn(sigma+): checked joint by joint from the torque alone."""
    robot = load(name)
    nv, period = robot.nv, 2e-3
    k1, k2 = rng.uniform(5, 20, nv), rng.uniform(0.4, 2.0, nv)
    alpha, beta = rng.uniform(5, 40, nv), rng.uniform(100, 900, nv)
    controller = SuperTwistingController(robot, k1=k1, k2=k2, alpha=alpha, beta=beta, control_period=period)
    checked = 0
    for _ in range(60):
        q, v = random_state(robot, rng, speed=0.3)
        coords = robot.coordinates(q)
        ref = Reference(coords + rng.normal(0, 2e-3, nv), v + rng.normal(0, 2e-2, nv), rng.normal(0, 1, nv))
        z = controller.integral
        tau = controller.compute(0.0, q, v, ref)
        if controller.saturated.any():
            continue
        inertia = robot.mass_matrix(q)
        nu = np.linalg.solve(inertia, tau - robot.gravity(q))
        drift = np.linalg.solve(inertia, robot.bias(q, v) - robot.gravity(q))
        c = k1 * period + k2
        sigma_next = k1 * (q - ref.q) + c * (v - ref.v - period * (drift + ref.a)) + c * period * nu
        z_next = controller.integral
        for i in range(nv):
            if abs(sigma_next[i]) < 1e-10:  # sliding: z+ = nu within T beta of z
                assert abs(nu[i] - z[i]) <= period * beta[i] * (1 + 1e-7) and z_next[i] == pytest.approx(nu[i])
            else:
                s = np.sign(sigma_next[i])
                assert z_next[i] == pytest.approx(z[i] - period * beta[i] * s, rel=1e-9, abs=1e-9)
                expected = -alpha[i] * np.sqrt(abs(sigma_next[i]) / k2[i]) * s + z_next[i]
                assert nu[i] == pytest.approx(expected, rel=1e-6, abs=1e-6)
        checked += 1
    assert checked > 20


def test_the_integral_stays_inside_the_effort_room(scara):
    controller = SuperTwistingController(scara, k1=[12, 7], k2=[1.3, 0.6], alpha=[30, 11], beta=[1e6, 1e6])
    for k in range(200):  # a large error that does not go away: z would wind up without the bound
        controller.compute(
            k * 1e-3, np.array([0.5, -0.5]), np.zeros(2), Reference(np.zeros(2), np.zeros(2), np.zeros(2))
        )
    room = np.array([333.0, 157.0]) / np.diag(scara.mass_matrix([0.5, -0.5]))
    assert np.all(np.abs(controller.integral) <= room * (1 + 1e-12))
    controller.reset()
    np.testing.assert_array_equal(controller.integral, 0.0)


@pytest.mark.parametrize(
    "robot, error, variation",
    [
        ("scara", 1e-3, 300.0),  # measured 1.5e-4 rad, 139 N m
        ("ur5", 1e-3, 300.0),  # measured 3.2e-5 rad, 71 N m
        ("panda", 1e-3, 300.0),  # measured 2.3e-5 rad, 63 N m
    ],
)
def test_targets_at_1ms_with_the_rules_gains(robot, error, variation):
    metrics = tracking_metrics(Scenario(robot=robot, controller="sta").build().run())
    assert np.all(metrics.max_abs_position_error <= error)
    assert np.all(metrics.torque_total_variation <= variation)


def test_a_heavier_plant():
    heavier = tracking_metrics(Scenario(controller="sta", mass_scale=1.3).build().run())
    assert np.all(heavier.max_abs_position_error <= 1e-3)  # measured 3.2e-4 rad


def test_explicit_euler_of_the_same_law_would_chatter():
    """The reason for the implicit step: explicit Euler with the rule's gains at 1 ms."""
    simulation = Scenario(controller="sta").build()
    parameters = simulation.controller.parameters()
    robot, reference = simulation.plant, simulation.reference
    k1, k2 = np.array(parameters["k1"]), np.array(parameters["k2"])
    alpha, beta = np.array(parameters["alpha"]), np.array(parameters["beta"])
    q, v, z, period = robot.configuration(reference.start), np.zeros(2), np.zeros(2), 1e-3
    plant, torques = RigidBodyPlant(robot), []
    for k in range(1000):
        ref = reference.sample(k * period)
        sigma = k1 * (q - ref.q) + k2 * (v - ref.v)
        nu = -alpha * np.sqrt(np.abs(sigma) / k2) * np.sign(sigma) + z
        tau = np.clip(robot.mass_matrix(q) @ nu, -robot.effort_limit, robot.effort_limit)
        z = z - period * beta * np.sign(sigma)
        q, v = plant.step(q, v, tau, period)
        torques.append(tau)
    explicit = np.abs(np.diff(np.array(torques), axis=0)).sum(axis=0)
    implicit = tracking_metrics(simulation.run(), stop=0.999).torque_total_variation
    assert np.all(explicit > 5.0 * implicit), (explicit, implicit)


def test_told_its_delay_the_law_acts_on_the_state_its_torque_will_meet(scara):
    """delay_ticks = 1: the torque in flight drives the model one tick on, and the reference is shifted."""
    from scara_pin.tuning import rule_gains

    period = 1e-3
    gains = rule_gains("sta", scara, Scenario().trajectory(scara), period)
    delayed = SuperTwistingController(scara, **gains, control_period=period, delay_ticks=1)
    plain = SuperTwistingController(scara, **gains, control_period=period)

    def shifted(ref):
        return Reference(ref.q + period * ref.v, ref.v + period * ref.a, ref.a)

    ref = Reference(np.array([0.1, 0.2]), np.array([0.5, -0.3]), np.array([1.0, 2.0]))
    q, v = np.array([0.12, 0.18]), np.array([0.4, -0.2])
    first = delayed.compute(0.0, q, v, ref)  # nothing in flight yet: the measured state
    np.testing.assert_array_equal(first, plain.compute(0.0, q, v, shifted(ref)))
    q2, v2 = np.array([0.125, 0.179]), np.array([0.45, -0.25])
    ref2 = Reference(ref.q + period * ref.v, ref.v + period * ref.a, ref.a)
    # The state when this tick's torque acts: one explicit tick of the model under the first torque.
    v_next = v2 + period * scara.forward_dynamics(q2, v2, np.clip(first, -scara.effort_limit, scara.effort_limit))
    q_next = q2 + period * v_next
    np.testing.assert_allclose(
        delayed.compute(period, q2, v2, ref2), plain.compute(period, q_next, v_next, shifted(ref2)), rtol=1e-10
    )


@pytest.mark.parametrize("ticks", [-1, 0.5, True, "1"])
def test_a_delay_that_is_not_a_whole_number_of_ticks_is_refused(scara, ticks):
    from scara_pin import InvalidArgument

    gains = {"k1": 50.0, "k2": 1.0, "alpha": 3.0, "beta": 4.0}
    with pytest.raises(InvalidArgument, match="delay_ticks must be a whole number >= 0"):
        SuperTwistingController(scara, **gains, delay_ticks=ticks)
    with pytest.raises(ValueError):  # the matching built-in
        SuperTwistingController(scara, **gains, delay_ticks=ticks)


@pytest.mark.parametrize("alpha", [1e300, [3.0, 1e200]])
def test_an_alpha_whose_step_overflows_is_refused_at_construction(scara, alpha):
    # alpha 1e300 was accepted and the first torque was NaN ("non-finite torque at t=0.0").
    with pytest.raises(InvalidGain, match=r"alpha .* on joint joint\d is too large .* it must be below"):
        SuperTwistingController(scara, k1=[20.0, 30.0], k2=[1.0, 1.5], alpha=alpha, beta=[5.0, 7.0])


def test_the_largest_alpha_allowed_gives_a_finite_first_torque(scara):
    k1, k2, period = np.array([20.0, 30.0]), np.array([1.0, 1.5]), 1e-3
    largest = 1e150 * np.sqrt(k2) / ((k1 * period + k2) * period)  # (g alpha / sqrt(k2))^2 = 1e300
    law = SuperTwistingController(scara, k1=k1, k2=k2, alpha=0.99 * largest, beta=[5.0, 7.0])
    torque = law.compute(0.0, np.array([0.1, -0.1]), np.zeros(2), Reference(np.zeros(2), np.zeros(2), np.zeros(2)))
    assert np.all(np.isfinite(torque))
