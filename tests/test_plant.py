"""The plant's integrators: their order measured by step halving, their accuracy near what they reach."""

from __future__ import annotations

import math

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


# ------------------------------------------------------------------------- plant effects
from scara_pin import load_robot  # noqa: E402
from scara_pin.plant import ActuatorLag, ComputationDelay, Encoder, JointFriction, Plant, PlantSpec  # noqa: E402
from scara_pin.plant.effects import project_box_velocity, viscous_step  # noqa: E402

WHEEL_INERTIA = 0.5  # a disc about a vertical axis: gravity does no work, H = 0.5 kg m^2


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    path = tmp_path_factory.mktemp("wheel") / "wheel.urdf"
    path.write_text(
        f"""<robot name="wheel"><link name="base"/><link name="disc"><inertial><mass value="2"/>
        <inertia ixx="0.3" iyy="0.3" izz="{WHEEL_INERTIA}" ixy="0" ixz="0" iyz="0"/></inertial></link>
        <joint name="spin" type="revolute"><parent link="base"/><child link="disc"/><axis xyz="0 0 1"/>
        <limit lower="-100" upper="100" effort="50" velocity="50"/><dynamics damping="0.4" friction="1.5"/>
        </joint></robot>"""
    )
    return load_robot(path)


def run_plant(plant, torque, duration, h, q0=0.0, v0=0.0):
    q, v = np.array([q0]), np.array([v0])
    for _ in range(round(duration / h)):
        q, v = plant.advance(q, v, np.array([torque]), h, 1)
    return q[0], v[0]


@pytest.mark.parametrize("h", [1e-4, 1e-3, 1e-2])
@pytest.mark.parametrize("torque", [0.9, -1.4, 1.99])
def test_friction_sticks_exactly_below_breakaway_at_any_step(wheel, h, torque):
    friction = JointFriction(wheel, coulomb=1.5, static=2.0, stribeck_velocity=0.05)
    q, v = run_plant(Plant(wheel, friction=friction), torque, 0.5, h, q0=0.3)
    assert (q, v) == (0.3, 0.0)


@pytest.mark.parametrize("h", [1e-3, 1e-2])
def test_coulomb_sliding_matches_the_closed_form(wheel, h):
    """Above breakaway, from rest: I q'' = tau - Fc, so q = (tau - Fc) t^2 / (2 I) exactly."""
    friction = JointFriction(wheel, coulomb=1.5, static=1.5)
    q, v = run_plant(Plant(wheel, friction=friction), 4.0, 0.4, h)
    acceleration = (4.0 - 1.5) / WHEEL_INERTIA
    assert v == pytest.approx(acceleration * 0.4, rel=1e-12)
    assert q == pytest.approx(0.5 * acceleration * 0.4**2, rel=1e-12)


def test_coulomb_stops_a_spinning_wheel_at_the_right_time_and_stays(wheel):
    friction = JointFriction(wheel, coulomb=1.5)
    plant = Plant(wheel, friction=friction)
    q, v = np.array([0.0]), np.array([3.0])
    stop = 3.0 * WHEEL_INERTIA / 1.5  # 1 s
    h = 1e-3
    velocities = []
    for _ in range(1500):
        q, v = plant.advance(q, v, np.zeros(1), h, 1)
        velocities.append(v[0])
    stopped = np.flatnonzero(np.array(velocities) == 0.0)[0] + 1
    assert stopped * h == pytest.approx(stop, abs=h)
    assert np.all(np.array(velocities[stopped:]) == 0.0)  # no chattering of the friction itself
    assert q[0] == pytest.approx(0.5 * 3.0 * stop, rel=1e-9)


@pytest.mark.parametrize("h", [1e-4, 1e-3, 1e-2, 0.2])
def test_viscous_decay_is_the_exponential_at_any_step(wheel, h):
    """I v' = -b v: v = v0 e^(-b t / I) to round-off, also at b h / I = 0.16 (implicit Euler: 7 % slow)."""
    friction = JointFriction(wheel, viscous=0.4)
    _, v = run_plant(Plant(wheel, friction=friction), 0.0, 1.0, h, v0=2.0)
    assert v == pytest.approx(2.0 * np.exp(-0.4 / WHEEL_INERTIA * 1.0), rel=1e-11)  # round-off of 1e4 steps


@pytest.mark.parametrize("coupled", [True, False])
def test_viscous_and_coulomb_decay_meet_the_closed_form(wheel, coupled):
    """I v' = -b v - Fc: v = (v0 + Fc/b) e^(-b t / I) - Fc / b until it stops, then rests."""
    b, fc, v0, inertia = 0.4, 0.3, 2.0, WHEEL_INERTIA
    friction = JointFriction(wheel, viscous=b, coulomb=fc, coupled=coupled)
    _, v = run_plant(Plant(wheel, friction=friction), 0.0, 1.0, 1e-3, v0=v0)
    assert v == pytest.approx((v0 + fc / b) * np.exp(-b / inertia) - fc / b, rel=1e-12)
    stop = inertia / b * np.log(1.0 + b * v0 / fc)  # 3.2 s
    _, v = run_plant(Plant(wheel, friction=friction), 0.0, stop + 2e-3, 1e-3, v0=v0)
    assert v == 0.0


@pytest.mark.parametrize("h", [1e-3, 0.2])
def test_viscous_friction_under_a_held_torque_is_exact_at_any_step(wheel, h):
    """I v' = tau - b v: v = tau/b + (v0 - tau/b) e^(-b t / I), also at b h / I = 1.6 (h = 0.2 s)."""
    b, tau, v0 = 4.0, 3.0, -2.0
    _, v = run_plant(Plant(wheel, friction=JointFriction(wheel, viscous=b)), tau, 2.0, h, v0=v0)
    assert v == pytest.approx(tau / b + (v0 - tau / b) * np.exp(-b / WHEEL_INERTIA * 2.0), rel=1e-12)


def test_a_joint_held_by_dry_friction_does_not_creep_under_viscous_friction(wheel):
    """From rest under 0.9 of the breakaway, with viscous friction too: not one bit of motion."""
    friction = JointFriction(wheel, viscous=0.8, coulomb=1.5, static=2.0)
    q, v = run_plant(Plant(wheel, friction=friction), 1.8, 1.0, 1e-3, q0=0.3)
    assert (q, v) == (0.3, 0.0)


def _damped_run(robot, plant, period, substeps, start_velocity, speeds=None):
    q, v = robot.configuration(np.array([0.3, -0.8])), np.array(start_velocity)
    for k in range(round(0.4 / period)):
        t = k * period
        q, v = plant.advance(q, v, np.array([40 * np.sin(7 * t), 10 * np.cos(5 * t)]), period, substeps)
        if speeds is not None:
            speeds.append(v)
    return np.concatenate([q, v])


@pytest.mark.parametrize(
    ("friction", "start_velocity"),
    [
        ({"viscous": [30.0, 12.0]}, [2.0, -3.0]),
        ({"coulomb": [3.0, 1.5]}, [2.0, -3.0]),
        ({"viscous": [30.0, 12.0], "coulomb": [3.0, 1.5]}, [2.0, 3.0]),
    ],
    ids=["viscous", "coulomb", "both"],
)
def test_the_coupled_arm_with_friction_converges_at_second_order(scara, friction, start_velocity):
    """Halving the plant step quarters the error (the frictionless step, then friction, halved it).

    Viscous: b h / H up to 0.08 at 2 ms. With Coulomb friction the joints slide without
    reversing (checked: a reversal's stick is resolved to a step, first order), the last step's
    dry force acting in the stages.
    """
    robot = scara.with_armature(np.array([0.05, 0.17]))
    plant = Plant(robot, friction=JointFriction(robot, **friction))
    reference = _damped_run(robot, plant, 2e-3, 256, start_velocity)
    speeds: list = []
    errors = [np.abs(_damped_run(robot, plant, 2e-3, n, start_velocity, speeds) - reference).max() for n in (1, 2, 4)]
    if "coulomb" in friction:
        assert np.all(np.sign(np.array(speeds)) == np.sign(start_velocity))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all(ratios > 3.6), ratios  # measured 3.94-4.00


def test_a_plant_run_twice_from_its_reset_is_the_same_run(scara):
    """The dry force the stages carry from step to step is forgotten at reset."""
    plant = PlantSpec(friction={"viscous": [6.0, 3.0], "coulomb": [9.0, 4.0]}, actuator_lag=2e-3).build(scara)
    start = scara.configuration(np.array([0.1, 0.2]))

    def run() -> np.ndarray:
        plant.reset(start)
        q, v = start, np.zeros(2)
        for k in range(300):
            q, v = plant.advance(q, v, np.array([30.0 * np.sin(10e-3 * k), -8.0]), 1e-3, 1)
        return np.concatenate([q, v])

    assert np.array_equal(run(), run())


def test_the_plant_log_meets_the_continuous_equation_of_motion(scara):
    """Identification as an independent check: exact positions of an open-loop run with viscous
    friction, central differences, least squares on the regressor. The parameters come back within
    0.05 % (measured 0.003 %; damping after a frictionless step gave armature[joint2] +0.7 %)."""
    from scara_pin.identification import Friction, base_parameters, parameter_vector, regressor

    truth = scara.with_armature(np.array([0.0, 0.168]))
    viscous = np.array([6.66, 3.14])
    plant = Plant(truth, friction=JointFriction(truth, viscous=viscous))
    h, count = 1e-3, 6000
    t = np.arange(count) * h
    torque = np.column_stack(
        [
            40 * np.sin(2 * np.pi * 0.5 * t) + 15 * np.sin(2 * np.pi * 1.7 * t + 1),
            12 * np.sin(2 * np.pi * 0.8 * t + 0.3),
        ]
    )
    q, v, positions = truth.configuration(np.zeros(2)), np.zeros(2), []
    for k in range(count):
        positions.append(truth.coordinates(q))
        q, v = plant.advance(q, v, torque[k], h, 1)
    position = np.array(positions)
    acceleration = (position[2:] - 2 * position[1:-1] + position[:-2]) / h**2
    velocity = (position[2:] - position[:-2]) / (2 * h)
    acting = 0.5 * (torque[1:-1] + torque[:-2])  # the held torques either side of the sample
    rows = slice(1000, None, 3)
    base = base_parameters(scara)
    matrix = base.columns(regressor(scara, position[1:-1][rows], velocity[rows], acceleration[rows]))
    estimate = np.linalg.lstsq(matrix.reshape(-1, base.size), acting[rows].reshape(-1), rcond=None)[0]
    zero = np.zeros(2)
    expected = base.from_full(parameter_vector(truth, Friction(viscous, zero, zero)))
    significant = np.abs(expected) > 1e-9
    np.testing.assert_allclose(estimate[significant], expected[significant], rtol=5e-4)


def test_urdf_dynamics_give_the_friction(wheel):
    friction = JointFriction.from_urdf(wheel)
    assert (friction.viscous.tolist(), friction.coulomb.tolist()) == ([0.4], [1.5])


def test_coupled_projection_meets_the_complementarity_conditions(scara, rng):
    """p = W^-1 (v_b - v): |p_i| <= c_i, and p_i = c_i sgn(v_i) where v_i moves."""
    for _ in range(50):
        q = scara.configuration(rng.uniform(-2, 2, 2))
        start = rng.normal(0, 0.02, 2)
        velocity, mobility = viscous_step(
            scara.mass_matrix(q), np.array([2.0, 1.5]), 1e-3, start, start + rng.normal(0, 0.02, 2)
        )
        threshold = np.array([0.002, 0.001])
        v = project_box_velocity(velocity, mobility, threshold)
        impulse = np.linalg.solve(mobility, velocity - v)
        assert np.all(np.abs(impulse) <= threshold * (1 + 1e-9) + 1e-15)
        moving = np.abs(v) > 1e-14
        np.testing.assert_allclose(impulse[moving], threshold[moving] * np.sign(v[moving]), rtol=1e-9, atol=1e-15)


@pytest.mark.parametrize("h", [1e-4, 1e-3, 2e-2])
def test_coupled_viscous_step_is_the_exact_linear_flow(scara, rng, h):
    """H v' = f - B v with H and f held: against scipy's matrix exponential of the augmented system."""
    from scipy.linalg import expm

    for _ in range(20):
        inertia = scara.mass_matrix(scara.configuration(rng.uniform(-2, 2, 2)))
        viscous = rng.uniform(0, 60.0, 2) * [1.0, 0.2]  # up to b h / H ~ 5 on joint 2 at 20 ms
        start, force = rng.normal(0, 1, 2), rng.normal(0, 20, 2)
        free = start + h * np.linalg.solve(inertia, force)  # the frictionless step under f
        rate = np.linalg.solve(inertia, np.diag(viscous))
        # d/dt [v; 1] = [[-A, H^-1 f], [0, 0]] [v; 1]: the exponential carries v0 to v(h) exactly
        augmented = np.zeros((3, 3))
        augmented[:2, :2], augmented[:2, 2] = -rate, np.linalg.solve(inertia, force)
        exact = (expm(augmented * h) @ np.append(start, 1.0))[:2]
        velocity, mobility = viscous_step(inertia, viscous, h, start, free)
        np.testing.assert_allclose(velocity, exact, rtol=1e-12, atol=1e-14)
        # an impulse p as a constant force p / h over the step: the same flow with f - p / h
        impulse = rng.normal(0, 0.01, 2)
        augmented[:2, 2] = np.linalg.solve(inertia, force - impulse / h)
        pushed = (expm(augmented * h) @ np.append(start, 1.0))[:2]
        np.testing.assert_allclose(velocity - mobility @ impulse, pushed, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(mobility, mobility.T, rtol=1e-13, atol=1e-16)


def test_per_joint_friction_is_an_approximation_the_coupled_one_is_not(scara):
    q = scara.configuration(np.array([0.0, 0.0]))  # strongly coupled: H12 / H11 = 0.38
    inertia = scara.mass_matrix(q)
    free = np.array([0.004, -0.006])
    threshold, zero = np.array([0.01, 0.001]), np.zeros(2)
    coupled = project_box_velocity(*viscous_step(inertia, zero, 1e-3, zero, free), threshold)
    approximate = JointFriction(scara, coulomb=[10.0, 1.0], coupled=False).project(inertia, free, 1e-3, np.zeros(2))
    # Coupled: joint 1 sticks, joint 2 slides on at +0.54 mm/s with exactly its friction impulse.
    np.testing.assert_allclose(coupled, [0.0, 5.4059e-4], rtol=1e-4)
    np.testing.assert_allclose((inertia @ (free - coupled))[1], threshold[1], rtol=1e-9)
    # Per joint: joint 2 goes the other way, on an impulse 2.6 times what friction can give.
    assert approximate[1] < 0 and (inertia @ (free - approximate))[1] > 2.5 * threshold[1]


@pytest.mark.parametrize("h", [1e-4, 1e-3, 3e-3])
def test_actuator_lag_is_the_exact_first_order_response(scara, h):
    lag = ActuatorLag(scara, [1.1e-3, 1.4e-3])
    decay, mean = lag.coefficients(h)
    command = np.array([10.0, -4.0])
    impulse = np.zeros(2)
    steps = round(6e-3 / h)
    for _ in range(steps):
        impulse += h * lag.step(command, decay, mean)
    t, T = steps * h, np.array([1.1e-3, 1.4e-3])
    np.testing.assert_allclose(lag.torque, command * (1 - np.exp(-t / T)), rtol=1e-12)
    # the torque the rigid body saw integrates to the exact impulse of the lagged torque
    np.testing.assert_allclose(impulse, command * (t - T * (1 - np.exp(-t / T))), rtol=1e-12)


def test_encoder_quantises_filters_and_seeds(scara4):
    counts = [4096, 4096, 10000, 4096]  # the quill counts per metre
    encoder = Encoder(scara4, counts=counts, velocity_cutoff=50.0)
    position, velocity = encoder.measure(np.array([0.1, -0.2, 0.25003, 1.0]), 1e-3)
    resolution = np.array([2 * np.pi / 4096, 2 * np.pi / 4096, 1e-4, 2 * np.pi / 4096])
    np.testing.assert_allclose(position, np.round(np.array([0.1, -0.2, 0.25003, 1.0]) / resolution) * resolution)
    assert np.all(np.abs(position - [0.1, -0.2, 0.25003, 1.0]) <= resolution / 2)
    np.testing.assert_array_equal(velocity, 0.0)  # nothing to difference yet
    moved = np.array([0.1, -0.2, 0.25003, 1.0]) + 0.01
    _, first = encoder.measure(moved, 1e-3)
    a = np.exp(-2 * np.pi * 50.0 * 1e-3)
    difference = (encoder.quantise(moved) - position) / 1e-3
    np.testing.assert_allclose(first, (1 - a) * difference, rtol=1e-12)  # the filter starts at rest
    _, second = encoder.measure(moved, 1e-3)
    np.testing.assert_allclose(second, a * first, rtol=1e-12)  # no more motion: it decays
    noisy = [Encoder(scara4, counts=counts, noise=1e-4, seed=s).measure(moved, 1e-3)[0] for s in (1, 1, 2)]
    np.testing.assert_array_equal(noisy[0], noisy[1])
    assert not np.array_equal(noisy[0], noisy[2])


def test_delay_shifts_the_torque_by_whole_ticks():
    delay = ComputationDelay(2, 1)
    out = [delay.push(np.array([float(k)]))[0] for k in range(5)]
    assert out == [0.0, 0.0, 0.0, 1.0, 2.0]
    assert ComputationDelay(0, 1).push(np.array([7.0]))[0] == 7.0


def test_payload_adds_its_mass_at_the_tool(scara):
    loaded = scara.with_payload(2.0)
    # the tool sits 0.25 m from joint 2 and 0.5 m from joint 1 when the arm is stretched
    np.testing.assert_allclose(
        loaded.mass_matrix([0, 0]) - scara.mass_matrix([0, 0]),
        [[2.0 * 0.5**2, 2.0 * 0.5 * 0.25], [2.0 * 0.5 * 0.25, 2.0 * 0.25**2]],
        atol=1e-12,
    )
    armature = loaded.with_armature([0.3, 0.1])
    np.testing.assert_allclose(
        armature.mass_matrix([0, 0]) - loaded.mass_matrix([0, 0]), np.diag([0.3, 0.1]), atol=1e-12
    )


def test_plant_spec_builds_only_what_is_asked(scara):
    assert PlantSpec().build(scara).ideal
    plant = PlantSpec(friction={"coulomb": [2.0, 1.0]}, actuator_lag=1e-3, delay_ticks=1).build(scara)
    assert plant.friction is not None and plant.actuator is not None and plant.encoder is None
    assert plant.delay_line.ticks == 1


@pytest.mark.parametrize(
    "spec, match",
    [
        ({"delay_ticks": -1}, "delay_ticks must be a whole number >= 0"),
        ({"delay_ticks": 0.5}, "delay_ticks must be a whole number >= 0"),
        ({"mass_scale": 0}, "mass_scale must be a finite number > 0"),
        ({"friction": "lots"}, 'friction must be a table or "urdf"'),
        ({"sensor_noise": 1e-3}, "sensor_noise needs encoder_counts"),
        ({"payload": {"center": [0, 0, 0]}}, "payload must be a table with a mass"),
        ({"friction": {"coulomb": [-1.0, 0.0]}}, r"friction.coulomb must be .*>= 0 \[N m or N\], each finite"),
        ({"friction": {"kinetic": 1.0}}, r"unknown friction keys \['kinetic'\]"),
        ({"encoder_counts": 0}, "encoder_counts must be a number or a list of numbers >= 1"),
        ({"payload": {"mass": -1.0}}, "payload.mass must be a finite number >= 0"),
        ({"armature": [1.0, -1.0]}, "armature must be .* >= 0"),
    ],
)
def test_bad_plant_specs(spec, match):
    with pytest.raises(InvalidArgument, match=match):
        PlantSpec(**spec)


@pytest.mark.parametrize(
    "spec, match",
    [
        ({"friction": {"coulomb": 2.0, "static": 1.0}}, "must be >= coulomb"),
        ({"actuator_lag": [1e-3]}, "actuator time_constant must be a scalar or have 2 entries"),
        ({"armature": [1.0, 1.0, 1.0]}, r"armature must be a number or 2 numbers, got \[1.0, 1.0, 1.0\]"),
        ({"link_mass_scales": [1.0]}, "mass_scales must be 4 finite numbers > 0"),
    ],
)
def test_bad_plant_values_are_named_at_build(scara, spec, match):
    with pytest.raises(InvalidArgument, match=match):
        PlantSpec(**spec).build(scara)


def test_realistic_scara_preset_is_the_documented_one(scara):
    """The README's table, written out: Table A3's lags, and the assumed friction, encoder, delay, masses."""
    from scara_pin.plant import REALISTIC_SCARA, plant_preset

    assert REALISTIC_SCARA.actuator_lag == (1.1e-3, 1.4e-3)
    np.testing.assert_allclose(REALISTIC_SCARA.friction["coulomb"], [9.99, 4.71])
    np.testing.assert_allclose(REALISTIC_SCARA.friction["static"], [14.985, 7.065])
    np.testing.assert_allclose(REALISTIC_SCARA.friction["viscous"], [6.66, 3.14])
    assert REALISTIC_SCARA.friction["stribeck_velocity"] == 0.05
    assert (REALISTIC_SCARA.encoder_counts, REALISTIC_SCARA.velocity_cutoff) == (400000, 100.0)
    assert (REALISTIC_SCARA.delay_ticks, REALISTIC_SCARA.mass_scale) == (1, 1.1)
    assert plant_preset("realistic", scara) == REALISTIC_SCARA


def _projection_by_enumeration(velocity, mobility, threshold):
    """The one consistent (stick, slide +, slide -) pattern per joint, found by trying all 3^n (n = 2)."""
    import itertools

    found = []
    for pattern in itertools.product((0, 1, -1), repeat=velocity.size):
        pattern = np.array(pattern)
        moving, stuck = pattern != 0, pattern == 0
        impulse = threshold * pattern
        if stuck.any():  # the stuck joints' impulse makes their velocity exactly zero
            rhs = velocity[stuck] - mobility[np.ix_(stuck, moving)] @ impulse[moving]
            impulse[stuck] = np.linalg.solve(mobility[np.ix_(stuck, stuck)], rhs)
        v = np.where(moving, velocity - mobility @ impulse, 0.0)
        if np.all(np.sign(v[moving]) == pattern[moving]) and np.all(np.abs(impulse[stuck]) <= threshold[stuck]):
            found.append(v)
    assert len(found) == 1  # W is positive definite: the solution is unique
    return found[0]


def test_coupled_projection_is_the_unique_solution(scara, rng):
    """Against an independent enumeration, over sticking, sliding, and joints dragged backwards."""
    cases = 0
    for _ in range(300):
        q = scara.configuration(rng.uniform(-2, 2, 2))
        start = rng.normal(0, 1e-3, 2)
        free = start + rng.normal(0, 1, 2) * 10.0 ** rng.uniform(-4, -1, 2)
        threshold = 10.0 ** rng.uniform(-6, -2, 2)
        velocity, mobility = viscous_step(scara.mass_matrix(q), rng.uniform(0, 8.0, 2), 1e-3, start, free)
        v = project_box_velocity(velocity, mobility, threshold)
        np.testing.assert_allclose(v, _projection_by_enumeration(velocity, mobility, threshold), atol=1e-14, rtol=1e-10)
        cases += bool(np.any(np.sign(v) * np.sign(velocity) < 0))  # a joint dragged against its own motion
    assert cases > 5


# Effects at their extremes: 0, tiny, the step (or the level where the effect just acts) and huge.
EXTREME_STEP = 1e-3
EXTREME_TORQUE = np.array([30.0, -12.0])


def lag_impulse(time_constant: float, command: float, duration: float) -> float:
    """``int_0^D tau dt`` of ``T tau' = u - tau`` from rest, to 40 digits (decimal: no cancellation)."""
    import decimal

    with decimal.localcontext() as context:
        context.prec = 40
        u, d = decimal.Decimal(command), decimal.Decimal(duration)
        if time_constant == 0:
            return float(u * d)
        t = decimal.Decimal(time_constant)
        x = d / t
        if x < 1e-3:  # d - t (1 - e^(-x)) = t (x^2/2 - x^3/6 + ...): by the series (40 digits would cancel too)
            return float(u * t * sum((-1) ** k * x**k / math.factorial(k) for k in range(2, 9)))
        return float(u * (d - t * (1 - (-x).exp())))


@pytest.mark.parametrize("time_constant", [0.0, 1e-300, EXTREME_STEP, 0.05, 1e300, 1e308])
def test_actuator_lag_delivers_the_exact_impulse_from_no_lag_to_a_lag_longer_than_the_run(scara, time_constant):
    """A lag of 1e300 s: the torque never arrives (1 - exp(-h/T) rounded to 0 made it arrive at once)."""
    from scara_pin.plant import ActuatorLag

    lag = ActuatorLag(scara, time_constant)
    decay, mean = lag.coefficients(EXTREME_STEP)
    ticks = 100
    applied = np.array([lag.step(EXTREME_TORQUE, decay, mean) for _ in range(ticks)])
    impulse = applied.sum(axis=0) * EXTREME_STEP
    expected = [lag_impulse(time_constant, u, ticks * EXTREME_STEP) for u in EXTREME_TORQUE]
    np.testing.assert_allclose(impulse, expected, rtol=1e-12, atol=1e-280)
    assert np.all(np.isfinite(lag.torque))


def test_a_lag_longer_than_the_run_leaves_the_arm_exactly_at_rest(scara):
    plant = PlantSpec(actuator_lag=1e300).build(scara)
    q0 = scara.configuration([0.3, -0.4])
    q, v = q0, np.zeros(2)
    plant.reset(q)
    for _ in range(50):
        q, v = plant.advance(q, v, EXTREME_TORQUE, EXTREME_STEP, 1)
    assert np.array_equal(q, q0) and np.array_equal(v, np.zeros(2))


@pytest.mark.parametrize("ticks", [0, 1, 7, 40, 41, 10**12])
def test_delay_passes_each_torque_on_after_its_ticks_even_past_the_run(ticks):
    """A delay of 1e12 ticks allocates nothing up front and no torque comes out during a 40-tick run."""
    from scara_pin.plant import ComputationDelay

    delay = ComputationDelay(ticks, 2)
    out = np.array([delay.push(np.full(2, k + 1.0)) for k in range(40)])
    expected = np.array([np.full(2, k - ticks + 1.0) if k >= ticks else np.zeros(2) for k in range(40)])
    assert np.array_equal(out, expected)


def test_a_delay_longer_than_the_run_runs_with_no_torque_acting():
    simulation = Scenario(hold=0.0, duration=0.05, plant={"delay_ticks": 10**12}).build()
    assert "delay of 1000000000000 ticks is as long as the run or longer: no torque will act" in simulation.warnings[-1]
    result = simulation.run()
    assert np.abs(result.tau).max() > 1.0  # the law asked for torque ...
    assert np.array_equal(result.v, np.zeros_like(result.v))  # ... and none arrived


def step_from_rest(robot, spec, torque=EXTREME_TORQUE, ticks=5):
    plant = spec.build(robot)
    q0 = robot.configuration([0.3, -0.4])
    q, v = q0, np.zeros(robot.nv)
    plant.reset(q)
    for _ in range(ticks):
        q, v = plant.advance(q, v, torque, EXTREME_STEP, 1)
    return robot.coordinates(q) - robot.coordinates(q0), v


@pytest.mark.parametrize("level", [0.0, 1e-300, 0.99, 1.01, 1e300])
def test_coulomb_friction_from_none_through_breakaway_to_huge(scara, level):
    """``level`` times the applied torque per joint: above 1 the impulse h u is inside the box (sticks)."""
    _free_q, free_v = step_from_rest(scara, PlantSpec())
    dq, v = step_from_rest(scara, PlantSpec(friction={"coulomb": (level * np.abs(EXTREME_TORQUE)).tolist()}))
    if level > 1.0:  # stuck: no velocity; the position creeps by the RK4 combination only (issue 18, item 6)
        assert np.array_equal(v, np.zeros(2)) and np.abs(dq).max() < 1e-8
    elif level <= 1e-300:
        np.testing.assert_allclose(v, free_v, rtol=1e-13)
    else:  # sliding under 1 % of the torque: h H^-1 (u - F) = 0.01 v_free to first order in h
        np.testing.assert_allclose(v, (1.0 - level) * free_v, rtol=1e-2)


@pytest.mark.parametrize("viscous", [1e-300, 1e300])
def test_viscous_friction_tiny_and_huge(scara, viscous):
    _free_q, free_v = step_from_rest(scara, PlantSpec())
    _dq, v = step_from_rest(scara, PlantSpec(friction={"viscous": viscous}))
    if viscous < 1:
        np.testing.assert_allclose(v, free_v, rtol=1e-13)
    else:  # v = phi1(H^-1 B h) v_free: of order 1/b
        assert np.all(np.isfinite(v)) and np.abs(v).max() < 1e-290


@pytest.mark.parametrize("counts", [1, 4096, 1e300, 1.7e308])
def test_encoder_from_one_count_a_turn_to_more_than_a_double_resolves(scara, counts):
    """At 1.7e308 counts a turn, 7 rad is more counts than a double holds: the reading is the position."""
    from scara_pin.plant import Encoder

    position = np.array([7.0, -2.9])
    measured, _ = Encoder(scara, counts=counts).measure(position, EXTREME_STEP)
    resolution = 2 * np.pi / counts
    np.testing.assert_allclose(measured, position, rtol=0, atol=max(resolution / 2, 4e-16))
    if counts == 1:  # one count a turn: 7 rad reads one turn, -2.9 (inside (-pi, pi)) reads 0
        assert np.array_equal(measured, [2 * np.pi, 0.0])


@pytest.mark.parametrize("noise", [0.0, 1e-300, 1e-4, 1e3])
def test_sensor_noise_from_none_to_huge_is_the_stated_gaussian(scara, noise):
    from scara_pin.plant import Encoder

    encoder = Encoder(scara, counts=1e300, noise=noise, seed=4)
    position = np.array([0.3, -0.4])
    readings = np.array([encoder.measure(position, EXTREME_STEP)[0] for _ in range(4000)]) - position
    assert np.all(np.isfinite(readings))
    if noise < 1e-100:  # none, or below a double's spacing at these positions
        assert np.all(np.abs(readings) <= 1e-16)
    else:  # the sample standard deviation of 4000 draws: within 5 % (about 4.5 of its own sigmas)
        np.testing.assert_allclose(readings.std(axis=0), noise, rtol=0.05)


@pytest.mark.parametrize("armature", [0.0, 1e-300, 1.0, 1e300])
def test_armature_from_none_to_huge_adds_to_the_inertia(scara, armature):
    """One short step from rest: v = h (H + A)^-1 u to first order in h (the velocity terms are O(h^2))."""
    q0 = scara.configuration([0.3, -0.4])
    inertia = scara.mass_matrix(q0) + armature * np.eye(2)
    _, v = step_from_rest(scara, PlantSpec(armature=armature), ticks=1)
    expected = EXTREME_STEP * np.linalg.solve(inertia, EXTREME_TORQUE)
    assert np.all(np.isfinite(v))
    np.testing.assert_allclose(v, expected, rtol=1e-3, atol=1e-300)


@pytest.mark.parametrize("mass", [0.0, 1e-300, 5.0, 1e30])
def test_payload_from_none_to_huge_adds_its_mass_at_the_tool(scara, mass):
    q0 = scara.configuration([0.3, -0.4])
    body = PlantSpec(payload={"mass": mass}).rigid_body(scara)
    _, v = step_from_rest(scara, PlantSpec(payload={"mass": mass}), ticks=1)
    assert np.all(np.isfinite(v))
    # The payload's share of H, independently: m J' J of the tool's linear Jacobian.
    import pinocchio as pin

    data = scara.model.createData()
    pin.computeJointJacobians(scara.model, data, q0)
    pin.updateFramePlacements(scara.model, data)
    jacobian = pin.getFrameJacobian(scara.model, data, scara.tool_frame(), pin.LOCAL_WORLD_ALIGNED)[:3]
    inertia = scara.mass_matrix(q0) + mass * jacobian.T @ jacobian
    np.testing.assert_allclose(body.mass_matrix(q0), inertia, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(v, EXTREME_STEP * np.linalg.solve(inertia, EXTREME_TORQUE), rtol=1e-3, atol=1e-300)


@pytest.mark.parametrize("cutoff", [1e-300, 1e-12, 100.0, 1e300])
def test_velocity_filter_from_a_cutoff_far_below_the_rate_to_far_above(scara, cutoff):
    """On a ramp the filtered difference is ``w (1 - a^k)``, ``a = exp(-2 pi fc T)``: 40-digit truth."""
    import decimal

    from scara_pin.plant import Encoder

    rate = np.array([0.5, -0.25])
    encoder = Encoder(scara, counts=1e300, velocity_cutoff=cutoff)
    encoder.reset(np.zeros(2))
    times = np.arange(1, 51) * EXTREME_STEP
    estimates = np.array([encoder.measure(rate * t, EXTREME_STEP)[1] for t in times])
    with decimal.localcontext() as context:
        context.prec = 40
        x = decimal.Decimal(2 * math.pi * cutoff * EXTREME_STEP)
        rise = [float(1 - (-x * k).exp()) if x * k > decimal.Decimal("1e-20") else float(x * k) for k in range(1, 51)]
    expected = np.array(rise)[:, None] * rate
    np.testing.assert_allclose(estimates, expected, rtol=1e-9, atol=0)


@pytest.mark.parametrize("h", [1e-3, 1e-4])
def test_a_stuck_joint_of_a_coupled_arm_creeps_by_the_documented_amount(load, h):
    """Joint 1 of the SCARA held by friction while joint 2 swings: v1 = 0 exactly, q1 moves (h^2/12)(a1 - a4).

    a1 ... a4 are RK4's frictionless stage accelerations, computed here from the robot's forward
    dynamics alone (the plant's friction module says what is exact, scara_pin/plant/effects.py).
    """
    robot = load("scara")
    friction = JointFriction(robot, coulomb=[50.0, 0.0], static=[60.0, 0.0])
    plant = Plant(robot, friction=friction)
    q0, v0 = np.array([0.4, 0.8]), np.array([0.0, 1.5])
    tau = np.array([5.0, 20.0])
    q, v = plant.advance(q0, v0, tau, h, 1)
    fd = robot.forward_dynamics
    a1 = fd(q0, v0, tau)
    a2 = fd(q0 + 0.5 * h * v0, v0 + 0.5 * h * a1, tau)
    a3 = fd(q0 + 0.5 * h * (v0 + 0.5 * h * a1), v0 + 0.5 * h * a2, tau)
    a4 = fd(q0 + h * (v0 + 0.5 * h * a2), v0 + h * a3, tau)
    creep = h**2 / 12 * (a1 - a4)[0]
    assert v[0] == 0.0 and v[1] != 0.0  # stuck exactly, while the other joint moves
    assert abs(creep) > 1e-14  # the creep exists on a coupled arm ...
    assert q[0] - q0[0] == pytest.approx(creep, rel=1e-5)  # ... and is the documented one


@pytest.mark.parametrize("counts", [1e-320, 0.5, [4096, 0.1]])
def test_fewer_than_one_count_a_revolution_is_refused(scara, counts):
    # 1e-320 gave a resolution of 2 pi / 1e-320 = inf and NaN positions (a RuntimeWarning, then a NaN message).
    with pytest.raises(InvalidArgument, match=r"sensor counts must be >= 1 per revolution"):
        Encoder(scara, counts=counts)
