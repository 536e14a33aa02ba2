"""The conditional friction integral every sliding-mode law carries (controllers/friction_integral.py)."""

import numpy as np
import pytest

from scara_pin.controllers import CONTROLLERS
from scara_pin.controllers.friction_integral import RELEASE_FACTOR, FrictionIntegral
from scara_pin.metrics import tracking_metrics
from scara_pin.scenario import Scenario
from scara_pin.trajectories import Reference

RATE, BOUND, DEADBAND = np.array([40.0, 15.0]), np.array([3.0, 1.5]), np.array([4e-3, 2e-3])
LIMIT = np.array([20.0, 12.0])


def test_by_hand_it_ramps_against_sigma_beyond_the_deadband_over_the_elapsed_time_and_clamps():
    integral = FrictionIntegral(RATE, BOUND, DEADBAND)
    integral.reset(np.zeros(2))
    torque = np.array([1.5, -2.0])
    sigma, error = np.array([-0.3, 0.2]), np.array([-0.01, 1e-3])  # joint 2 inside its deadband
    expected = np.zeros(2)
    times = np.cumsum([0.0, 1e-3, 2e-3, 0.5e-3, 1e-3] + [1e-3] * 80)  # a jittery clock
    last = None
    for t in times:
        out = integral.add(t, torque, sigma, error, LIMIT)
        if last is not None:  # the first tick after a reset has no elapsed time: it holds
            expected[0] = min(expected[0] + (t - last) * RATE[0], BOUND[0])
        last = t
        np.testing.assert_allclose(integral.value, expected, atol=1e-12)
        np.testing.assert_allclose(out, torque + expected, atol=1e-12)
    assert integral.value[0] == BOUND[0] and integral.value[1] == 0.0


def test_it_unwinds_at_the_release_factor_and_builds_the_other_side_at_the_rate():
    integral = FrictionIntegral(RATE, BOUND, DEADBAND)
    integral.reset(np.array([2.0, -1.0]))
    error = np.array([0.01, 0.01])
    integral.add(0.0, np.zeros(2), np.array([1.0, 1.0]), error, LIMIT)  # holds: the first tick
    integral.add(1e-3, np.zeros(2), np.array([1.0, 1.0]), error, LIMIT)
    # Joint 1 (I > 0, sigma > 0) unwinds at 4 R; joint 2 (I < 0) builds further negative at R.
    np.testing.assert_allclose(integral.value, [2.0 - RELEASE_FACTOR * 1e-3 * 40.0, -1.0 - 1e-3 * 15.0], atol=1e-12)
    integral.reset(np.array([0.01, 0.0]))
    integral.add(0.0, np.zeros(2), np.ones(2), error, LIMIT)
    integral.add(1e-3, np.zeros(2), np.ones(2), error, LIMIT)  # from +0.01 past zero: the step is the unwinding one
    np.testing.assert_allclose(integral.value, [0.01 - RELEASE_FACTOR * 0.04, -0.015], atol=1e-12)


def test_it_holds_where_the_drive_saturates_not_where_the_laws_own_term_does():
    integral = FrictionIntegral(RATE, BOUND, DEADBAND)
    integral.reset(np.zeros(2))
    sigma, error = np.array([-1.0, -1.0]), np.array([-0.5, -0.5])
    for k in range(5):  # joint 1 at its effort limit, joint 2 well inside it
        integral.add(k * 1e-3, np.array([LIMIT[0], 3.0]), sigma, error, LIMIT)
    np.testing.assert_allclose(integral.value, [0.0, 4 * 1e-3 * RATE[1]], atol=1e-12)


SLIDING_MODE = ("vs", "vs-eq", "sta", "vs-implicit")


def pair(scara, name, **integral):
    """The law as the rules give it on the paper's SCARA, without and with a friction integral."""
    scenario = Scenario(controller=name, gains=integral)
    plain = Scenario(controller=name, gains={"integral_rate": 0.0}).build().controller
    return plain, scenario.build().controller


@pytest.mark.parametrize("name", SLIDING_MODE)
def test_each_law_adds_exactly_the_integral_to_its_torque(scara, name):
    """A joint stuck behind its reference: with the integral the torque is the law's plus I, by hand."""
    plain, controller = pair(
        scara, name, integral_rate=RATE.tolist(), integral_bound=BOUND.tolist(), integral_deadband=DEADBAND.tolist()
    )
    q = np.array([0.31, -0.42])
    ref = Reference(q + np.array([0.006, -0.003]), np.zeros(2), np.zeros(2))  # behind on 1, ahead on 2
    expected = np.zeros(2)
    for tick in range(120):
        t = tick * 1e-3
        law, tau = plain.compute(t, q, np.zeros(2), ref), controller.compute(t, q, np.zeros(2), ref)
        assert np.all(np.abs(law) < np.asarray(scara.effort_limit))
        if tick:
            expected = np.clip(expected + 1e-3 * RATE * np.array([1.0, -1.0]), -BOUND, BOUND)
        np.testing.assert_allclose(controller.friction_integral, expected, atol=1e-9)
        np.testing.assert_allclose(tau, law + expected, atol=1e-9)
    np.testing.assert_allclose(controller.friction_integral, [BOUND[0], -BOUND[1]])
    controller.reset()
    np.testing.assert_array_equal(controller.friction_integral, 0.0)


@pytest.mark.parametrize("name", SLIDING_MODE)
def test_every_sliding_mode_law_declares_the_integral(name):
    assert {"integral_rate", "integral_bound", "integral_deadband"} <= set(CONTROLLERS[name].gain_names())


# What each law reaches on SO-101 and UR3 (the realistic plant, default gains; measured): the integral is
# what does it, the layer alone lags 0.1-0.98 rad.
REACHED = {
    ("so101", "vs"): (0.0142, 0.0045),
    ("so101", "vs-eq"): (0.0406, 0.0075),
    ("so101", "sta"): (0.0149, 0.0041),
    ("so101", "vs-implicit"): (0.0336, 0.0051),
    ("ur3", "vs"): (0.0141, 0.0059),
    ("ur3", "vs-eq"): (0.0243, 0.0061),
    ("ur3", "sta"): (0.0122, 0.0049),
    ("ur3", "vs-implicit"): (0.0187, 0.0054),
}


@pytest.mark.parametrize("arm, name", list(REACHED))
def test_each_law_tracks_a_catalog_arm_through_its_friction(arm, name):
    largest, final = REACHED[(arm, name)]
    scenario = Scenario(robot=arm, controller=name, plant={"preset": "realistic"})
    simulation = scenario.build()
    assert any(simulation.controller.parameters()["integral_rate"])  # the rules gave it an integral
    metrics = tracking_metrics(simulation.run())
    assert metrics.max_abs_position_error.max() < min(1.4 * largest, 0.05), metrics.max_abs_position_error
    assert np.abs(metrics.final_position_error).max() < min(2.0 * final, 0.01), metrics.final_position_error
    layer_only = Scenario(robot=arm, controller=name, plant={"preset": "realistic"}, gains={"integral_rate": 0.0})
    assert tracking_metrics(layer_only.build().run()).max_abs_position_error.max() > 0.1
