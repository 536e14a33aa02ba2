"""Lockstep batches: every member bit for bit its plant's run alone; what a batch refuses."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from scara_pin import DivergenceError, InvalidArgument, InvalidState, load_robot
from scara_pin.dynamics import Dynamics
from scara_pin.plant import PlantSpec
from scara_pin.scenario import Scenario
from scara_pin.simulation import BatchSimulation, Simulation
from scara_pin.studies.montecarlo import draw_plant, run_seeds

CASES = [
    pytest.param(Scenario(duration=0.4), id="paper-vs-ideal"),
    pytest.param(Scenario(duration=0.3, plant={"preset": "realistic"}), id="paper-vs-realistic"),
    pytest.param(
        Scenario(duration=0.2, plant={"preset": "realistic", "encoder_counts": 400000, "sensor_noise": 2e-5}),
        id="paper-vs-noisy-encoders",
    ),
    pytest.param(Scenario(robot="kinova", controller="sta", duration=0.15), id="kinova-sta-continuous"),
    pytest.param(
        Scenario(robot="ur5", controller="vs-implicit", duration=0.1, plant={"preset": "realistic"}),
        id="ur5-implicit-delay-realistic",
    ),
    pytest.param(Scenario(robot="panda", controller="pid", duration=0.2), id="panda-pid"),
    pytest.param(Scenario(robot="scara-4dof", controller="ct", duration=0.2, plant_substeps=2), id="4dof-ct-substeps"),
    pytest.param(Scenario(robot="ur5", controller="vs-eq", duration=0.2, integrator="euler"), id="ur5-vseq-euler"),
    pytest.param(Scenario(robot="scara", controller="pdg", duration=0.2), id="paper-pdg"),
]


def _alone_and_together(scenario: Scenario, members: int = 3):
    robot = scenario.load_robot()
    seeds = run_seeds(7, members)
    cells = [scenario.with_controller(scenario.controller, plant=draw_plant(scenario, s, robot)) for s in seeds]
    singles = [cell.build(robot) for cell in cells]
    alone = [simulation.run() for simulation in singles]
    first = singles[0]
    batch = BatchSimulation(
        [simulation.effects for simulation in singles],
        first.controller,
        first.reference,
        duration=first.duration,
        control_period=first.control_period,
        plant_substeps=first.plant_substeps,
    )
    return alone, batch.run(), batch


@pytest.mark.parametrize("scenario", CASES)
def test_a_member_is_its_plant_alone_to_the_bit(scenario):
    alone, together, batch = _alone_and_together(scenario)
    assert batch.effects.rigid_body.dynamics.forest  # the one-call path, not the loop
    for a, b in zip(alone, together, strict=True):
        for name in ("q", "v", "tau", "position"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), name
        assert (a.sigma is None) == (b.sigma is None)
        if a.sigma is not None:
            assert np.array_equal(a.sigma, b.sigma)
    # The members differ (else the test could not tell a member from another).
    assert not np.array_equal(together[0].tau, together[1].tau)


def test_members_do_not_depend_on_the_batch_size():
    scenario = Scenario(duration=0.3, plant={"preset": "realistic"})
    robot = scenario.load_robot()
    plants = [
        PlantSpec(**{k: v for k, v in draw_plant(scenario, s, robot).items() if k != "preset"}) for s in run_seeds(2, 4)
    ]
    simulation = scenario.build(robot)
    built = [spec.build(robot) for spec in plants]

    def batch_of(members):
        return BatchSimulation(members, simulation.controller, simulation.reference, duration=0.3).run()

    four = batch_of(built)
    pairs = batch_of(built[:2]) + batch_of(built[2:])
    for a, b in zip(four, pairs, strict=True):
        assert np.array_equal(a.tau, b.tau)


@pytest.mark.parametrize("name", ["scara", "scara-4dof", "ur5", "panda", "kinova"])
def test_the_forest_is_each_member_in_one_call(name):
    robot = load_robot(name)
    members = [robot.with_mass_scale(0.8 + 0.1 * i).with_armature(0.02 * i) for i in range(4)]
    dynamics = Dynamics([member.model for member in members])
    assert dynamics.forest
    rng = np.random.default_rng(5)
    q = np.array([pin.randomConfiguration(robot.model, -np.ones(robot.nq), np.ones(robot.nq)) for _ in members])
    v, tau = rng.normal(size=(4, robot.nv)), rng.normal(size=(4, robot.nv))
    for index, member in enumerate(members):
        alone = Dynamics(member.model)
        assert np.array_equal(dynamics.aba(q, v, tau)[index], alone.aba(q[index], v[index], tau[index]))
        assert np.array_equal(dynamics.rnea(q, v, tau)[index], alone.rnea(q[index], v[index], tau[index]))
        assert np.array_equal(dynamics.gravity(q)[index], alone.gravity(q[index]))
        assert np.array_equal(dynamics.mass_matrix(q)[index], alone.mass_matrix(q[index]))
        assert np.array_equal(dynamics.inverse_inertia(q)[index], alone.inverse_inertia(q[index]))
        # ... and the physics is the member's own: H a + C v + G = tau.
        acceleration = dynamics.aba(q, v, tau)[index]
        assert np.allclose(member.inverse_dynamics(q[index], v[index], acceleration), tau[index], atol=1e-9)


def test_a_batch_refuses_other_arms_and_other_effects():
    scara, ur5 = load_robot("scara"), load_robot("ur5")
    with pytest.raises(InvalidArgument, match="kinematic structure"):
        Dynamics([scara.model, ur5.model])
    simulation = Scenario(duration=0.1).build(scara)
    with pytest.raises(InvalidArgument, match="same effects"):
        BatchSimulation(
            [PlantSpec().build(scara), PlantSpec(actuator_lag=1e-3).build(scara)],
            simulation.controller,
            simulation.reference,
            duration=0.1,
        )
    with pytest.raises(InvalidArgument, match="non-empty sequence"):
        BatchSimulation([], simulation.controller, simulation.reference, duration=0.1)


def test_a_controller_sized_for_a_batch_says_so():
    simulation = Scenario(duration=0.1).build()
    controller, reference = simulation.controller, simulation.reference.sample(0.0)
    controller.reset(batch=3)
    q = np.tile(simulation.initial_q, (3, 1))
    assert controller.compute(0.0, q, np.zeros((3, 2)), reference).shape == (3, 2)
    with pytest.raises(InvalidState, match="batch of 3"):
        controller.compute(0.0, simulation.initial_q, np.zeros(2), reference)
    with pytest.raises(InvalidArgument, match="batch"):
        controller.reset(batch=0)
    controller.reset()
    assert controller.compute(0.0, simulation.initial_q, np.zeros(2), reference).shape == (2,)


def test_a_diverging_member_is_named():
    robot = load_robot("scara")
    simulation = Scenario(duration=0.5).build(robot)
    # A plant 1e-6 as heavy as the model: the same torques throw it far past its limits.
    plants = [robot, robot.with_mass_scale(1e-6), robot]
    batch = BatchSimulation(plants, simulation.controller, simulation.reference, duration=0.5)
    with pytest.raises(DivergenceError, match=r"batch member\(s\) \[1\]"):
        batch.run()
    with pytest.raises(DivergenceError) as alone:
        Simulation(plants[1], simulation.controller, simulation.reference, duration=0.5).run()
    assert "t=" in str(alone.value)


@pytest.mark.parametrize("name", ["vs", "vs-eq", "vs-implicit", "sta"])
def test_logged_sigma_is_the_surface_of_the_logged_state(name):
    """sigma = k1 e + k2 e' per tick, alone and in a batch (gains not 1, different per joint), each law with one."""
    from scara_pin.controllers import CONTROLLERS

    robot = load_robot("scara")
    reference = Scenario().trajectory(robot)
    k1, k2 = np.array([7.0, 11.0]), np.array([0.9, 1.3])
    if name == "sta":
        gains = {"alpha": [30.0, 40.0], "beta": [300.0, 500.0], "control_period": 1e-3}
    else:
        gains = {"switching_gain": [60.0, 40.0], "boundary_layer": [0.05, 0.1]}
        if name == "vs-implicit":
            gains["control_period"] = 1e-3
    controller = CONTROLLERS[name](robot, k1=k1, k2=k2, **gains)
    alone = Simulation(robot, controller, reference, duration=0.3).run()
    together = BatchSimulation([robot, robot.with_mass_scale(1.2)], controller, reference, duration=0.3).run()
    for result in (alone, *together):
        expected = k1 * (result.q - result.reference.q) + k2 * (result.v - result.reference.v)
        assert np.abs(expected).max() > 1e-4  # a surface that moves: a logged zero would not pass
        np.testing.assert_allclose(result.sigma, expected, rtol=1e-12, atol=1e-15)
    assert np.array_equal(alone.sigma, together[0].sigma)


def test_members_keep_their_own_effect_values():
    """Lag, encoder resolution, noise, velocity filter and friction differ per member; each is its run alone."""
    robot = load_robot("scara")
    simulation = Scenario(duration=0.25).build(robot)
    specs = [
        PlantSpec(
            actuator_lag=(1.1e-3, 1.4e-3),
            encoder_counts=400000,
            sensor_noise=1e-5,
            velocity_cutoff=100.0,
            friction={"coulomb": (9.0, 4.0), "viscous": (6.0, 3.0)},
            seed=3,
        ),
        PlantSpec(
            actuator_lag=(3e-3, 0.5e-3),
            encoder_counts=50000,
            sensor_noise=4e-5,
            velocity_cutoff=40.0,
            friction={"coulomb": (2.0, 8.0), "viscous": (1.0, 0.5)},
            seed=4,
        ),
    ]
    options = {"duration": 0.25}
    alone = [Simulation(s.build(robot), simulation.controller, simulation.reference, **options).run() for s in specs]
    members = [s.build(robot) for s in specs]
    together = BatchSimulation(members, simulation.controller, simulation.reference, **options).run()
    for a, b in zip(alone, together, strict=True):
        assert np.array_equal(a.q, b.q) and np.array_equal(a.tau, b.tau)
    assert not np.array_equal(together[0].tau, together[1].tau)


def test_build_batch_takes_cells_that_differ_only_in_their_plant():
    from scara_pin.scenario import build_batch

    base = Scenario(duration=0.1)
    cells = [base.with_controller("vs", mass_scale=1.1), base.with_controller("vs", plant={"preset": "realistic"})]
    with pytest.raises(InvalidArgument, match="same effects"):  # realistic vs ideal: other effects on
        build_batch(cells)
    with pytest.raises(InvalidArgument, match="more than its plant"):
        build_batch([base, base.with_controller("pd")])
    with pytest.raises(InvalidArgument, match="at least one"):
        build_batch([])
    results = build_batch([base, base.with_controller("vs", mass_scale=1.2)]).run()
    assert [r.metadata["scenario"]["mass_scale"] for r in results] == [1.0, 1.2]


def test_a_members_wall_time_is_its_share_of_the_batch():
    import time

    simulation = Scenario(duration=0.2).build()
    robot = simulation.plant
    batch = BatchSimulation([robot] * 4, simulation.controller, simulation.reference, duration=0.2)
    start = time.perf_counter()
    results = batch.run()
    elapsed = time.perf_counter() - start
    shares = [r.wall_time_s for r in results]
    assert len(set(shares)) == 1 and 0 < 4 * shares[0] <= elapsed
