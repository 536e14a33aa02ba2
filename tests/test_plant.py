"""The plant's integrators: their order measured by step halving, their accuracy near what they reach."""

from __future__ import annotations

import numpy as np
import pytest

from scara_pin import InvalidArgument
from scara_pin.plant import Integrator, RigidBodyPlant
from scara_pin.scenario import Scenario

DURATION = 0.4
STEPS = (0.01, 0.005, 0.0025)


def start_state(robot, seed=1):
    """A configuration well inside the limits, a brisk velocity, a constant torque of 5 % effort."""
    rng = np.random.default_rng(seed)
    lower = np.where(np.isfinite(robot.position_lower), robot.position_lower, -np.pi)
    upper = np.where(np.isfinite(robot.position_upper), robot.position_upper, np.pi)
    q = robot.configuration(0.25 * (lower + upper) + 0.5 * rng.uniform(lower, upper))
    return q, rng.uniform(-1, 1, robot.nv), 0.05 * robot.effort_limit * rng.uniform(-1, 1, robot.nv)


def final_coordinates(plant, q, v, tau, h):
    for _ in range(round(DURATION / h)):
        q, v = plant.step(q, v, tau, h)
    return plant.robot.coordinates(q)


@pytest.fixture(scope="module")
def truths(load):
    """RK4 at 1/16 of the finest step: the reference solution of each arm's ODE."""
    cache = {}

    def truth(name):
        if name not in cache:
            robot = load(name)
            cache[name] = final_coordinates(RigidBodyPlant(robot, "rk4"), *start_state(robot), STEPS[-1] / 16)
        return cache[name]

    return truth


@pytest.mark.parametrize(
    "name, integrator, ratio, finest_error",
    [
        # error ratio per halving of the step: 2^4 for RK4, 2^1 for Euler; the finest step's error
        # bound sits near what was measured (scara-4dof 2.2e-9, kinova 2.1e-6 rad; Euler 1.3e-2, 0.40)
        ("scara-4dof", "rk4", (14.0, 19.0), 4e-9),
        ("kinova", "rk4", (13.0, 19.0), 4e-6),
        ("scara-4dof", "euler", (1.8, 2.2), 2e-2),
        ("kinova", "euler", (1.8, 2.2), 0.6),
    ],
)
def test_integrator_order_by_step_halving(load, truths, name, integrator, ratio, finest_error):
    robot = load(name)
    plant = RigidBodyPlant(robot, integrator)
    truth = truths(name)
    errors = [np.abs(final_coordinates(plant, *start_state(robot), h) - truth).max() for h in STEPS]
    measured = errors[-2] / errors[-1]
    assert ratio[0] < measured < ratio[1], f"error ratio per halving {measured:.2f} ({errors})"
    assert errors[-1] < finest_error


def test_unforced_plant_conserves_energy_under_rk4(load):
    robot = load("panda")
    plant = RigidBodyPlant(robot)
    q, v, _ = start_state(robot, seed=4)
    zero = np.zeros(robot.nv)

    def energy(q, v):
        return robot.kinetic_energy(q, v) + robot.potential_energy(q)

    start = energy(q, v)
    for _ in range(400):
        q, v = plant.step(q, v, zero, 1e-3)
    assert abs(energy(q, v) - start) < 1e-8 * max(abs(start), 1.0)


def test_paper_case_at_one_millisecond_agrees_with_a_ten_times_finer_step():
    coarse, fine = Scenario().build(), Scenario(plant_substeps=10).build()
    assert fine.plant_step == pytest.approx(coarse.plant_step / 10)
    a, b = coarse.run(), fine.run()
    # Measured: 1.2e-10 rad and 1.2e-9 rad/s; the held torque keeps RK4 at its order inside a tick.
    assert np.abs(a.q - b.q).max() < 5e-10
    assert np.abs(a.v - b.v).max() < 5e-9


def test_unknown_integrator_is_named(scara):
    with pytest.raises(InvalidArgument, match=r"unknown integrator 'rk45'; known: \['rk4', 'euler'\]"):
        RigidBodyPlant(scara, "rk45")
    assert Integrator.parse("euler") is Integrator.SEMI_IMPLICIT_EULER
