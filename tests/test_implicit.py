"""The implicitly discretised paper's law: the projection it solves, its prediction, the issue's targets."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from scara_pin import paper
from scara_pin.controllers import ImplicitSlidingMode
from scara_pin.controllers.implicit import solve_box_qp
from scara_pin.metrics import tracking_metrics
from scara_pin.plant import RigidBodyPlant
from scara_pin.scenario import Scenario
from scara_pin.trajectories import LSPB, Reference

from .conftest import random_state

K1, K2 = np.array([12.0, 7.0]), np.array([1.3, 0.6])
U0, EPS = np.array([60.0, 25.0]), np.array([0.04, 0.1])


def law_holds(w, s, u0, eps):
    """w_i = -u0_i sat(s_i / eps_i); for eps_i = 0, w_i in -u0_i Sgn(s_i)."""
    for i in range(w.size):
        if eps[i] > 0:
            assert w[i] == pytest.approx(-u0[i] * np.clip(s[i] / eps[i], -1, 1), rel=1e-8, abs=1e-9)
        elif abs(w[i]) < u0[i] * (1 - 1e-9):
            assert abs(s[i]) < 1e-9
        else:
            assert np.sign(w[i]) == -np.sign(s[i]) or abs(s[i]) < 1e-9


@pytest.mark.parametrize("eps", [EPS, np.zeros(2), np.array([0.0, 0.1])])
def test_the_torque_is_the_law_at_the_sigma_it_predicts(scara, rng, eps):
    controller = ImplicitSlidingMode(scara, k1=K1, k2=K2, switching_gain=U0, boundary_layer=eps, control_period=2e-3)
    for _ in range(40):
        q, v = random_state(scara, rng, speed=0.5)
        ref = Reference(scara.coordinates(q) + rng.normal(0, 3e-3, 2), v + rng.normal(0, 3e-2, 2), rng.normal(0, 1, 2))
        tau = controller.compute(0.0, q, v, ref)
        w = tau - scara.gravity(q)
        # sigma+ recomputed here from the model, independently of the controller's own
        inverse = np.linalg.inv(scara.mass_matrix(q))
        coriolis = scara.bias(q, v) - scara.gravity(q)
        c = K1 * 2e-3 + K2
        free = v - 2e-3 * inverse @ coriolis - ref.v - 2e-3 * ref.a
        predicted = K1 * (q - ref.q) + c * (free + 2e-3 * inverse @ w)
        law_holds(w, predicted, U0, eps)
        np.testing.assert_allclose(controller.predicted_sigma, predicted, rtol=1e-9, atol=1e-12)


def test_the_prediction_is_what_the_model_does_over_a_tick(scara4, rng):
    """With the plant equal to the model, sigma one tick later is the prediction but for O(T^2).

    The prediction advances the position error by implicit Euler (T e'+), the plant by the mean of
    e' over the tick: they differ by k1 T^2 (a - a_d) / 2, the only allowance here.
    """
    period = 1e-3
    k1, k2 = np.array([12.0, 7.0, 20.0, 5.0]), np.array([1.3, 0.6, 1.0, 2.0])
    controller = ImplicitSlidingMode(
        scara4, k1=k1, k2=k2, switching_gain=[60, 25, 500, 5], boundary_layer=0.0, control_period=period
    )
    trajectory = LSPB([0.2, -0.3, 0.2, 0.0], [1.0, 0.5, 0.3, 1.0], 2.0, 4.0)
    plant = RigidBodyPlant(scara4)
    q = scara4.configuration(trajectory.start + 1e-3)
    v = np.array([0.01, -0.02, 0.0, 0.03])
    for k in range(5):
        t = 0.1 + k * period
        before = trajectory.sample(t)
        tau = controller.compute(t, q, v, before)
        v_before = v
        q, v = plant.step(q, v, tau, period)
        after = trajectory.sample(t + period)
        sigma = k1 * (q - after.q) + k2 * (v - after.v)
        relative_acceleration = np.abs((v - v_before) / period - before.a)
        allowance = 0.5 * k1 * period**2 * relative_acceleration * 1.2 + 1e-7
        assert np.all(np.abs(sigma - controller.predicted_sigma) <= allowance)


def test_box_qp_meets_its_kkt_conditions(rng):
    for _ in range(200):
        n = rng.integers(1, 7)
        root = rng.normal(size=(n, n))
        matrix = root @ root.T + 0.1 * np.eye(n)
        linear, bound = rng.normal(size=n) * 3, rng.uniform(0.1, 2, n)
        x = solve_box_qp(matrix, linear, bound)
        gradient = matrix @ x + linear
        assert np.all(np.abs(x) <= bound * (1 + 1e-12))
        inside = np.abs(x) < bound * (1 - 1e-9)
        np.testing.assert_allclose(gradient[inside], 0.0, atol=1e-9)
        assert np.all(gradient[x >= bound * (1 - 1e-9)] <= 1e-9)
        assert np.all(gradient[x <= -bound * (1 - 1e-9)] >= -1e-9)


# ----------------------------------------------------------------- the targets, measured
@pytest.fixture(scope="module")
def explicit_fine():
    return tracking_metrics(Scenario(control_period=1e-4).build().run())


def run(**kwargs):
    return tracking_metrics(Scenario(controller="vs-implicit", **kwargs).build().run())


def test_paper_gains_at_1ms_match_the_explicit_law_at_a_tenth_of_the_period(explicit_fine):
    implicit = run()
    np.testing.assert_allclose(implicit.max_abs_position_error, explicit_fine.max_abs_position_error, rtol=0.1)
    np.testing.assert_allclose(implicit.max_abs_velocity_error, explicit_fine.max_abs_velocity_error, rtol=0.1)
    # the explicit law at 1 ms chatters: TV(u) 65090 / 50008 N m; the implicit one does not
    assert np.all(implicit.torque_total_variation <= 1.5 * explicit_fine.torque_total_variation)


def test_the_ideal_relay_does_not_chatter():
    relay = run(gains={"boundary_layer": 0.0})
    assert np.all(relay.torque_total_variation <= 500.0)
    assert np.all(relay.max_abs_position_error <= 1e-4)


def test_a_heavier_plant():
    assert np.all(run(mass_scale=1.3).max_abs_position_error <= 5e-3)


def test_the_coupled_projection_is_worth_it():
    coupled, per_joint = run(), run(gains={"coupled": False})
    assert np.all(per_joint.max_abs_position_error > 1.5 * coupled.max_abs_position_error)


@pytest.mark.parametrize("robot", ["ur5", "panda", "kinova"])
def test_no_chattering_with_default_gains_on_other_arms(robot):
    metrics = run(robot=robot)
    assert np.all(metrics.torque_total_variation < 300.0), metrics.torque_total_variation


def test_on_the_realistic_plant_no_limit_cycle_at_the_switching_gain():
    simulation = Scenario(controller="vs-implicit", plant={"preset": "realistic"}).build()
    result = simulation.run()
    u0 = np.array(paper.PAPER_GAINS["switching_gain"])
    at_bound = (np.abs(result.tau) >= 0.999 * u0).mean(axis=0)
    explicit = Scenario(plant={"preset": "realistic"}).build().run()
    explicit_at_bound = (np.abs(explicit.tau) >= 0.999 * u0).mean(axis=0)
    assert np.all(at_bound < 0.01) and np.all(explicit_at_bound > 0.2)
    assert np.all(tracking_metrics(result).max_abs_position_error < 1e-2)


def test_per_joint_closed_form_is_exact_where_h_is_diagonal(tmp_path, rng):
    from scara_pin import load_robot

    path = tmp_path / "wheel.urdf"
    path.write_text(
        """<robot name="wheel"><link name="base"/><link name="disc"><inertial><mass value="2"/>
        <inertia ixx="0.3" iyy="0.3" izz="0.5" ixy="0" ixz="0" iyz="0"/></inertial></link>
        <joint name="spin" type="revolute"><parent link="base"/><child link="disc"/><axis xyz="0 0 1"/>
        <limit lower="-100" upper="100" effort="50" velocity="50"/></joint></robot>"""
    )
    wheel = load_robot(path)
    gains = {"k1": 9.0, "k2": 0.7, "switching_gain": 4.0, "boundary_layer": 0.05, "control_period": 2e-3}
    coupled = ImplicitSlidingMode(wheel, **gains)
    closed = ImplicitSlidingMode(wheel, **gains, coupled=False)
    for _ in range(50):
        q, v = rng.uniform(-1, 1, 1), rng.uniform(-1, 1, 1)
        ref = Reference(q + rng.normal(0, 0.01, 1), v + rng.normal(0, 0.1, 1), rng.normal(0, 1, 1))
        tau = closed.compute(0.0, q, v, ref)
        np.testing.assert_allclose(tau, coupled.compute(0.0, q, v, ref), rtol=1e-10, atol=1e-12)
        # and by hand: w = -u0 sat(sigma_free / (eps + c T u0 / I))
        c = 9.0 * 2e-3 + 0.7
        sigma_free = 9.0 * (q - ref.q) + c * (v - ref.v - 2e-3 * ref.a)
        np.testing.assert_allclose(tau, -4.0 * np.clip(sigma_free / (0.05 + c * 2e-3 * 4.0 / 0.5), -1, 1), rtol=1e-10)


RATE, BOUND, DEADBAND = np.array([40.0, 15.0]), np.array([3.0, 1.5]), np.array([4e-3, 2e-3])


def with_integral(scara, **overrides):
    gains = {"integral_rate": RATE, "integral_bound": BOUND, "integral_deadband": DEADBAND, **overrides}
    return ImplicitSlidingMode(
        scara, k1=K1, k2=K2, switching_gain=U0, boundary_layer=EPS, control_period=2e-3, delay_ticks=1, **gains
    )


def test_the_friction_integral_ramps_against_sigma_inside_the_layer_beyond_the_deadband(scara):
    """By hand: each tick I <- clip(I - T R sgn(sigma), -B, B) where |w| < u0 and |e| > deadband; tau = law + I.

    T is the time since the last tick: the first tick after a reset has none, so it holds.
    """
    plain = ImplicitSlidingMode(
        scara, k1=K1, k2=K2, switching_gain=U0, boundary_layer=EPS, control_period=2e-3, delay_ticks=1
    )
    controller = with_integral(scara)
    q = np.array([0.31, -0.42])
    # Joint 1 lags (e < 0, sigma < 0) beyond its deadband; joint 2 is 1 mrad off, inside its 2 mrad deadband.
    ref = Reference(q + np.array([0.01, -1e-3]), np.zeros(2), np.zeros(2))
    v = np.zeros(2)
    expected = np.zeros(2)
    for tick in range(60):
        tau = controller.compute(tick * 2e-3, q, v, ref)
        law = plain.compute(tick * 2e-3, q, v, ref)
        switched = law - scara.gravity(q)
        assert np.all(np.abs(switched) < U0)  # inside the box: the integral is live where the error allows
        if tick:  # sigma < 0: the torque ramps up
            expected[0] = min(expected[0] + 2e-3 * RATE[0], BOUND[0])
        np.testing.assert_allclose(controller.integral, expected, atol=1e-12)
        np.testing.assert_allclose(tau, law + expected, atol=1e-9)
    assert controller.integral[0] == BOUND[0] and controller.integral[1] == 0.0  # clamped; held in the deadband


def test_the_friction_integral_lets_a_light_wrist_track_on_the_realistic_plant():
    """SO-101's wrist roll (4e-5 kg m^2, 10 N m): the layer alone lags 0.6 rad behind its friction."""
    scenario = Scenario(robot="so101", controller="vs-implicit", plant={"preset": "realistic"})
    gains = scenario.build().controller.parameters()
    assert gains["integral_rate"][4] > 0 and gains["integral_rate"][0] == 0.0  # the wrist, not the shoulder
    default = tracking_metrics(scenario.build().run()).max_abs_position_error
    layer_only = tracking_metrics(dataclasses.replace(scenario, gains={"integral_rate": 0.0}).build().run())
    assert np.all(default < 0.05), default
    assert layer_only.max_abs_position_error[4] > 0.3


def test_the_friction_integral_runs_a_batch_as_each_member_alone():
    from scara_pin.scenario import build_batch

    realistic = {"preset": "realistic"}
    cells = [Scenario(robot="so101", controller="vs-implicit", plant=realistic, mass_scale=m) for m in (1.0, 1.2)]
    assert any(cells[0].build().controller.parameters()["integral_rate"])
    for cell, member in zip(cells, build_batch(cells).run(), strict=True):
        np.testing.assert_array_equal(member.tau, cell.build().run().tau)
