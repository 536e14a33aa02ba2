import math

import numpy as np
import pytest

import scara_pin
from scara_pin.controllers import PDController, SlidingModeController
from scara_pin.errors import InvalidArgument, InvalidGain
from scara_pin.loop import ControlLoop, SimulatedDriver
from scara_pin.plant import plant_preset
from scara_pin.robot import Friction
from scara_pin.safety import (
    Braking,
    FiniteGuard,
    PositionGuard,
    SafeCommand,
    StaleStateGuard,
    TickView,
    TorqueRateLimit,
    TrackingGuard,
    VelocityGuard,
    default_guards,
    tracking_tolerance,
)
from scara_pin.trajectories import LSPB, Reference


@pytest.fixture(scope="module")
def scara():
    return scara_pin.load_robot("scara")


def _run(robot, controller, reference, guards, duration, plant=None, **options):
    driver = SimulatedDriver(plant or robot, initial_position=reference.start)
    loop = ControlLoop(controller, reference, driver, guards=guards, check=False, **options)
    return loop, driver, loop.run(duration)


def test_position_guard_stops_a_joint_driven_at_its_limit_before_it_gets_there(scara):
    # A stiff PD told to go past joint 1's limit (2.25 rad) at 2.5 rad/s: without the guard it
    # would cross the limit; with it the arm trips while it can still brake and stops short.
    reference = LSPB([0.0, 0.0], [3.0, 0.3], [2.5, 2.5], [8.0, 8.0])
    controller = PDController(scara, kp=[4000.0, 1500.0], kd=[400.0, 90.0])
    guard = PositionGuard(scara, control_period=1e-3)
    _, driver, run = _run(scara, controller, reference, [guard], 2.0)
    assert [(trip.guard, trip.joint) for trip in run.trips] == [("position", "joint1")]
    trip = run.trips[0]
    true = driver.true_result(run.result)
    assert true.position[:, 0].max() < scara.position_upper[0]  # never reached the limit
    # It tripped at the last tick from which the stop fitted: the room left at the trip was the
    # braking model's stopping distance plus at most the next tick's travel and the rounding of
    # the stop to whole ticks (1.5 ticks at that speed).
    k = int(np.searchsorted(true.t, trip.t))
    needed = guard.braking_distance(true.q[k], true.v[k])[0]
    room = scara.position_upper[0] - true.position[k, 0]
    assert needed <= room <= needed + 1.5 * abs(true.v[k, 0]) * 1e-3 + 1e-9
    # ... and the stop used it: it came to rest within one tick's travel of the limit.
    assert scara.position_upper[0] - true.position[:, 0].max() <= 1.5 * abs(true.v[k, 0]) * 1e-3
    without = _run(scara, PDController(scara, kp=[4000.0, 1500.0], kd=[400.0, 90.0]), reference, [], 2.0)[2]
    assert without.result.position[:, 0].max() > scara.position_upper[0]  # the same move unguarded crosses it


@pytest.mark.parametrize(
    ("name", "coordinates", "velocity"),
    [("scara", [0.3, 0.7], [2.0, -1.5]), ("ur5", [0.1, -1.2, 0.8, -0.4, 0.3, 0.2], [0.5, -1.0, 0.8, 1.2, -2.0, 0.3])],
)
def test_braking_distance_is_the_stop_at_the_deceleration_every_joint_can_give(name, coordinates, velocity):
    robot = scara_pin.load_robot(name)
    braking = Braking(robot, control_period=2e-3, latency=3e-3, brake_fraction=0.4)
    guard = PositionGuard(braking)
    q = robot.configuration(coordinates)
    v = np.array(velocity)
    inertia = robot.mass_matrix(q)
    gravity = robot.gravity(q)
    if name == "ur5":
        assert np.abs(gravity).max() > 10  # a vertical arm: gravity eats into the braking room
    room = 0.4 * (robot.effort_limit - np.abs(gravity))
    # All joints at once: the shortest T in which -H v / T takes no joint past 40 % of its room,
    # in whole 2 ms ticks; each joint covers |v| (latency + T / 2).
    stop_time = np.ceil(np.max(np.abs(inertia @ v) / room) / 2e-3) * 2e-3
    np.testing.assert_allclose(braking.stop_time(q, v), stop_time, rtol=1e-12)
    expected = np.abs(v) * (3e-3 + stop_time / 2)
    np.testing.assert_allclose(guard.braking_distance(q, v), expected[guard.joints], rtol=1e-12)
    # One joint alone: |v| latency + v^2 / (2 a), a = min_j 0.4 room_j / |H_ji| (its own effort over
    # its own inertia, or less where holding another joint against the coupling takes more).
    for i in range(robot.nv):
        alone = np.zeros(robot.nv)
        alone[i] = v[i]
        with np.errstate(divide="ignore"):  # a joint no coupling reaches does not limit it
            deceleration = np.min(room / np.abs(inertia[:, i]))
        ticks = np.ceil(abs(v[i]) / deceleration / 2e-3)
        assert braking.stopping_distance(q, alone)[i] == pytest.approx(abs(v[i]) * (3e-3 + ticks * 1e-3), rel=1e-12)
        assert abs(v[i]) / deceleration / 2 <= ticks * 1e-3 < abs(v[i]) / deceleration / 2 + 1e-3
    np.testing.assert_array_equal(braking.stopping_distance(q, np.zeros(robot.nv)), np.zeros(robot.nv))


def test_a_joint_that_cannot_hold_gravity_cannot_brake_and_trips_as_soon_as_it_moves():
    ur5 = scara_pin.load_robot("ur5")
    weak = Braking(ur5, control_period=1e-3, brake_fraction=0.5)
    q = ur5.configuration([0.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # stretched out: the shoulder carries 59 N m
    v = np.zeros(6)
    v[1] = 1e-3
    assert weak.stopping_distance(q, v)[1] < 1e-3
    weak._effort[1] = 50.0  # below the shoulder's gravity torque
    assert weak.stopping_distance(q, v)[1] == math.inf
    assert weak.stopping_distance(q, np.zeros(6))[1] == 0.0


def test_position_guard_ignores_motion_away_from_a_limit_and_trips_past_one(scara):
    guard = PositionGuard(scara, control_period=1e-3)
    ref = Reference(np.zeros(2), np.zeros(2), np.zeros(2))

    def tick(x, v):
        x, v = np.array(x), np.array(v)
        return TickView(0.5, 1e-3, True, x, x, v, ref, np.zeros(2), np.zeros(2))

    assert guard.check(tick([2.2, 0.0], [-3.0, 0.0])) is None  # near the upper limit, leaving it
    assert guard.check(tick([2.2, 0.0], [0.0, 0.0])) is None  # at rest
    slow = np.array([1.0, 0.0])
    assert guard.braking_distance(np.array([2.2, 0.0]), slow)[0] < 0.05  # can stop in the 0.05 rad left
    assert guard.check(tick([2.2, 0.0], slow)) is None
    fast = np.array([2.0, 0.0])
    assert guard.braking_distance(np.array([2.2, 0.0]), fast)[0] > 0.05  # cannot
    trip = guard.check(tick([2.2, 0.0], fast))
    assert trip is not None and trip.joint == "joint1" and trip.limit == 2.25
    past = guard.check(tick([0.0, -1.95], [0.0, 0.0]))
    assert past is not None and past.joint == "joint2" and "past the limit -1.9" in past.reason


def test_velocity_guard_trips_at_the_urdf_limit(scara):
    reference = LSPB([0.0, 0.0], [2.0, 0.5], [3.6, 1.0], [6.0, 6.0])  # cruises at 3.6 rad/s; the URDF allows 3
    controller = PDController(scara, kp=[4000.0, 1500.0], kd=[400.0, 90.0])
    _, _, run = _run(scara, controller, reference, [VelocityGuard(scara)], 1.5)
    assert [(trip.guard, trip.joint) for trip in run.trips] == [("velocity", "joint1")]
    trip = run.trips[0]
    assert trip.limit == 3.0 and 3.0 < trip.value < 3.1  # seen the first tick past it
    before = run.result.t < trip.t
    assert np.abs(run.result.v[before, 0]).max() <= 3.0


def test_tracking_guard_trips_when_the_plant_is_far_heavier_than_the_law_can_hold(scara):
    reference = LSPB([0.0, 0.0], [2.0, 1.5], 3.0, 4.0)
    controller = SlidingModeController(
        scara, k1=[10.0, 12.0], k2=[1.0, 1.1], switching_gain=[40.0, 20.0], boundary_layer=[0.05, 0.15]
    )
    tolerance = tracking_tolerance(controller, reference)
    guard = TrackingGuard(scara, tolerance)
    _, _, run = _run(scara, controller, reference, [guard], 2.0, plant=scara.with_mass_scale(3.0))
    assert [trip.guard for trip in run.trips] == ["tracking"]
    trip = run.trips[0]
    j = scara.joint_names.index(trip.joint)
    assert abs(trip.value) > tolerance[j]
    error = run.result.position_error
    assert np.abs(error[run.result.t < trip.t]).max(axis=0)[j] <= tolerance[j]


def test_tracking_tolerance_is_the_larger_of_the_layer_bound_and_the_travel(scara):
    reference = LSPB([0.0, 0.0], [2.0, 0.1], 3.0, 4.0)
    controller = SlidingModeController(
        scara, k1=[10.0, 4.0], k2=[1.0, 1.0], switching_gain=[70.0, 50.0], boundary_layer=[0.05, 0.15]
    )
    # joint 1: 10 % of 2 rad = 0.2 > 10 * 0.05 / 10; joint 2: 10 * 0.15 / 4 = 0.375 > 0.01 and the floor
    np.testing.assert_allclose(tracking_tolerance(controller, reference), [0.2, 0.375])
    pd = PDController(scara, kp=[900.0, 300.0], kd=[60.0, 25.0])
    np.testing.assert_allclose(tracking_tolerance(pd, reference), [0.2, 0.02])  # the 0.02 rad floor


def test_torque_rate_limit_holds_the_paper_law_to_the_rate(scara):
    reference = LSPB([0.0, 0.0], [2.0, 1.5], 3.0, 4.0)
    controller = SlidingModeController(scara, k1=10.0, k2=1.0, switching_gain=[70.0, 50.0], boundary_layer=[0.05, 0.15])
    rate = np.array([20000.0, 12000.0])  # N m/s: 20 and 12 N m a tick
    _, _, limited = _run(scara, controller, reference, [TorqueRateLimit(rate, scara.joint_names)], 1.9)
    change = np.abs(np.diff(limited.result.tau, axis=0))
    assert np.all(change <= rate * 1e-3 * (1 + 1e-12))
    assert np.isclose(change.max(axis=0), rate * 1e-3).all()  # the limit binds on both joints
    assert np.abs(limited.result.tau[0]).max() <= rate.max() * 1e-3  # ramps from zero
    _, _, free = _run(scara, controller, reference, [], 1.9)
    tv = lambda run: np.abs(np.diff(run.result.tau, axis=0)).sum(axis=0)  # noqa: E731
    assert np.all(tv(limited) < 0.8 * tv(free))


def test_torque_rate_can_trip_instead(scara):
    guard = TorqueRateLimit(1000.0, scara.joint_names, trip=True)
    ref = Reference(np.zeros(2), np.zeros(2), np.zeros(2))
    view = TickView(0.1, 1e-3, True, np.zeros(2), np.zeros(2), np.zeros(2), ref, np.array([0.5, 2.0]), np.zeros(2))
    trip = guard.check(view)
    assert trip is not None and trip.joint == "joint2" and trip.value == pytest.approx(2000.0)
    np.testing.assert_array_equal(guard.limit(view, view.torque), view.torque)


def test_the_safe_state_brakes_at_the_planned_deceleration_holding_gravity():
    ur5 = scara_pin.load_robot("ur5")
    braking = Braking(ur5, control_period=1e-3, latency=0.0)
    safe = SafeCommand(ur5, "damping", braking=braking)
    q = ur5.configuration([0.1, -1.2, 0.8, -0.4, 0.3, 0.2])
    v = np.array([0.3, -0.5, 0.4, 0.6, -1.0, 0.2])
    stop_time = braking.stop_time(q, v)
    assert stop_time >= 5e-3  # several ticks: the first tick's command is the plan's constant deceleration
    # The first state plans the stop; its torque is the model's for decelerating every joint at v / T.
    np.testing.assert_allclose(safe.torque(0.0, q, v), ur5.inverse_dynamics(q, v, -v / stop_time), rtol=1e-9)
    assert np.all(np.abs(safe.torque(1e-3, q, v)) <= ur5.effort_limit)
    np.testing.assert_allclose(safe.torque(0.0, q, None), ur5.gravity(q), rtol=1e-12)  # velocity unknown: held
    np.testing.assert_allclose(safe.torque(0.0, q, np.full(6, math.nan)), ur5.gravity(q), rtol=1e-12)
    np.testing.assert_array_equal(safe.torque(0.0, np.full(6, math.nan), v), np.zeros(6))  # never NaN
    np.testing.assert_array_equal(safe.hold(None), np.zeros(6))  # no good state ever: zero torque
    np.testing.assert_array_equal(SafeCommand(ur5, "zero").torque(0.0, q, v), np.zeros(6))
    fast = SafeCommand(ur5, braking=Braking(ur5, control_period=1e-3, brake_fraction=1.0))
    assert np.all(np.abs(fast.torque(0.0, q, np.full(6, 50.0))) <= ur5.effort_limit)  # clamped


def test_a_known_friction_shortens_the_stop_by_its_coulomb_help_and_the_safe_state_leaves_the_friction_its_part():
    ur5 = scara_pin.load_robot("ur5")
    friction = Friction(
        viscous=np.array([4.0, 6.0, 3.0, 0.8, 0.5, 0.3]),
        coulomb=np.array([9.0, 12.0, 5.0, 1.5, 1.0, 0.7]),
        offset=np.array([1.0, -2.0, 0.5, 0.0, -0.2, 0.1]),
    )
    rubbing = ur5.with_friction(friction)
    q = ur5.configuration([0.1, -1.2, 0.8, -0.4, 0.3, 0.2])
    v = np.array([0.5, -1.0, 0.8, 1.2, -2.0, 0.3])
    braking = Braking(rubbing, control_period=2e-3, latency=3e-3, brake_fraction=0.4)
    # The offset is held like gravity; the Coulomb friction brakes a moving joint to the end of the
    # stop wherever the braking torque pushes against its motion ((H v)_j the sign of v_j); the
    # viscous part fades with the speed and is not counted on.
    momentum = ur5.mass_matrix(q) @ v
    room = 0.4 * (ur5.effort_limit - np.abs(ur5.gravity(q) + friction.offset))
    helps = np.sign(momentum) == np.sign(v)
    assert helps.any() and not helps.all()  # both kinds of joint in this state
    stop_time = np.ceil(np.max(np.abs(momentum) / (room + friction.coulomb * helps)) / 2e-3) * 2e-3
    np.testing.assert_allclose(braking.stop_time(q, v), stop_time, rtol=1e-12)
    assert stop_time < Braking(ur5, control_period=2e-3, latency=3e-3, brake_fraction=0.4).stop_time(q, v)
    np.testing.assert_allclose(braking.stopping_distance(q, v), np.abs(v) * (3e-3 + stop_time / 2), rtol=1e-12)
    # The first safe torque: the model's for the planned deceleration, plus its friction at the
    # plan's mean velocity over the tick it acts in (the braking leaves the friction its part).
    braking = Braking(rubbing, control_period=1e-3, latency=0.0)
    safe = SafeCommand(rubbing, braking=braking)
    stop_time = braking.stop_time(q, v)
    assert stop_time >= 5e-3
    mean = v * (1.0 - 0.5e-3 / stop_time)
    expected = ur5.inverse_dynamics(q, v, -v / stop_time) + friction.viscous * mean + friction.coulomb * np.sign(v)
    np.testing.assert_allclose(safe.torque(0.0, q, v), expected + friction.offset, rtol=1e-9)
    np.testing.assert_allclose(safe.torque(0.0, q, None), ur5.gravity(q) + friction.offset, rtol=1e-12)


@pytest.mark.parametrize("preset", ["ideal", "realistic"])
def test_after_a_trip_the_arm_stops_where_the_braking_model_says_and_is_held(preset):
    ur5 = scara_pin.load_robot("ur5")
    start = np.array([0.0, -1.0, 1.0, -1.0, 0.5, 0.0])
    reference = LSPB(start, start + 0.8, 1.0, 3.0)
    controller = PDController(ur5, kp=[900.0, 1200.0, 700.0, 90.0, 80.0, 60.0], kd=[60.0, 80.0, 40.0, 6.0, 5.0, 4.0])

    class TripAt(StaleStateGuard):
        name = "test"

        def check(self, tick):
            return None if tick.t < 0.5 else super().check(tick._replace(fresh=False))

    plant = ur5 if preset == "ideal" else plant_preset("realistic", ur5).build(ur5)
    loop, driver, run = _run(ur5, controller, reference, [TripAt(1)], 1.2, plant=plant)
    assert run.trips and run.trips[0].t == pytest.approx(0.5)
    assert loop.braking.latency == (0.0 if preset == "ideal" else 2e-3)  # the driver's delay and lag
    true = driver.true_result(run.result)
    k = int(np.searchsorted(true.t, 0.5))
    plan = loop.safe.plan
    assert plan is not None and plan.t == pytest.approx(0.5)
    stopped = 0.5 + plan.latency + plan.stop_time
    after = true.t > stopped + 0.05
    assert np.abs(true.v[after]).max() < 1e-3  # at rest, and held against gravity
    assert np.ptp(true.position[after], axis=0).max() < 1e-4
    planned = plan.stop_position - true.position[k]
    travel = true.position[after][-1] - true.position[k]
    if preset == "ideal":  # the model exact: every joint stops where the plan says
        np.testing.assert_allclose(travel, planned, atol=1e-4)
    else:  # 10 % more mass, and unmodelled friction that stops a light wrist early; never further
        assert np.all(np.abs(travel) <= np.abs(planned) + 1e-3)
        assert np.all(np.abs(travel) >= 0.75 * np.abs(planned))
    # No chattering at rest: after the stop the torque settles, it does not flip tick to tick.
    tau = run.result.tau[true.t > stopped + 0.1]
    flips = np.sum(np.diff(np.sign(np.diff(tau, axis=0)), axis=0) != 0, axis=0)
    assert np.all(np.abs(np.diff(tau, axis=0)) < 0.5) and flips.max() < len(tau) // 2


def test_default_guards_follow_what_the_urdf_gives(scara):
    reference = LSPB([0.0, 0.0], [0.3, -0.2], 1.0, 4.0)
    pd = PDController(scara, kp=[900.0, 300.0], kd=[60.0, 25.0])
    names = [g.name for g in default_guards(pd, reference, 1e-3)]
    assert names == ["finite", "stale", "position", "velocity", "tracking"]
    kinova = scara_pin.load_robot("kinova")  # continuous joints have no position limits to guard
    moving = LSPB(np.zeros(kinova.nv), np.full(kinova.nv, 0.1), 0.5, 1.0)
    kpd = PDController(kinova, kp=50.0, kd=5.0)
    position = next(g for g in default_guards(kpd, moving, 1e-3) if g.name == "position")
    assert set(position.joints) == set(np.flatnonzero(np.isfinite(kinova.position_upper)))


@pytest.mark.parametrize(
    ("make", "error", "message"),
    [
        (lambda r: PositionGuard(r, control_period=0.0), InvalidArgument, "control_period must be a finite"),
        (lambda r: PositionGuard(r, control_period=1e-3, brake_fraction=1.5), InvalidArgument, r"brake_fraction"),
        (lambda r: PositionGuard(r, control_period=1e-3, latency=-1e-3), InvalidArgument, "latency must be a finite"),
        (lambda r: PositionGuard("scara"), InvalidArgument, "PositionGuard needs a Braking or a Robot, got str"),
        (lambda r: VelocityGuard(r, factor=math.nan), InvalidArgument, "factor must be a number"),
        (lambda r: TrackingGuard(r, [0.1, -0.1]), InvalidGain, "tracking tolerance must be > 0"),
        (lambda r: TrackingGuard(r, "wide"), InvalidGain, "tracking tolerance must be a number"),
        (lambda r: StaleStateGuard(0), InvalidArgument, "stale periods must be a whole number >= 1"),
        (lambda r: TorqueRateLimit([1.0], r.joint_names), InvalidGain, "torque rate must be a scalar or have 2"),
        (lambda r: SafeCommand(r, "damping", braking=r), InvalidArgument, "braking must be a scara_pin.safety Braking"),
        (lambda r: Braking(r, control_period=1e-3, brake_fraction=0), InvalidArgument, "brake_fraction must be"),
    ],
)
def test_bad_guard_settings_are_named(scara, make, error, message):
    with pytest.raises(error, match=message):
        make(scara)


def _replayed_safe_torque(loop, run, k):
    """The safe state's torques for the logged states from row ``k`` on, replayed by a fresh SafeCommand."""
    safe = SafeCommand(loop.controller.robot, braking=loop.braking)
    result = run.result
    return np.array([safe.torque(result.t[i], result.q[i], result.v[i]) for i in range(k, len(result.t))])


class _Servo(PDController):
    """A velocity servo on one joint (computed torque), the other joints held: the speed ramps to ``top``."""

    def __init__(self, robot, joint, top, ramp_time):
        super().__init__(robot, kp=2500.0, kd=100.0)
        self.joint, self.top, self.ramp_time = joint, top, ramp_time

    def _control(self, t, q, v, ref):
        command = -2500.0 * (q - ref.q) - 100.0 * v
        desired = self.top * min(t / self.ramp_time, 1.0)
        command[self.joint] = self.top / self.ramp_time + 200.0 * (desired - v[self.joint])
        return self.robot.inverse_dynamics(q, v, command)


def test_a_velocity_that_ramps_past_the_limit_trips_on_the_first_tick_over_and_the_arm_brakes(scara):
    reference = LSPB([-1.5, 0.0], [-1.5, 0.0], 1.0, 1.0)
    law = _Servo(scara, 0, 1.3 * scara.velocity_limit[0], 0.5)  # 3.9 rad/s after 0.5 s: past 3 at 0.385 s
    loop, _driver, run = _run(scara, law, reference, [FiniteGuard(scara.joint_names), VelocityGuard(scara)], 0.6)
    assert [(trip.guard, trip.joint) for trip in run.trips] == [("velocity", "joint1")]
    speed = np.abs(run.result.v[:, 0])
    k = int(np.flatnonzero(speed > 3.0)[0])
    assert run.trips[0].t == run.result.t[k]  # the first tick past the limit, not later
    assert speed[k] < 3.0 + 1e-3 * 1.3 * 3.0 / 0.5 + 1e-6  # one tick's ramp past it
    np.testing.assert_allclose(run.result.tau[k:], _replayed_safe_torque(loop, run, k), rtol=1e-12, atol=1e-12)
    assert speed[-1] < 1e-6  # braked to rest


def test_a_tracking_error_that_grows_trips_on_the_first_tick_over_its_bound(scara):
    class Stuck(PDController):  # holds the start whatever the reference says
        def _control(self, t, q, v, ref):
            return super()._control(t, q, v, ref._replace(q=np.array([0.0, 0.0]), v=np.zeros(2)))

    reference = LSPB([0.0, 0.0], [1.0, -0.5], 2.0, 2.0)
    law = Stuck(scara, kp=[900.0, 300.0], kd=[60.0, 25.0])
    tolerance = np.array([0.05, 0.08])
    loop, _driver, run = _run(scara, law, reference, [TrackingGuard(scara, tolerance)], 1.0)
    error = np.abs(run.result.position_error)
    k = int(np.flatnonzero((error > tolerance).any(axis=1))[0])
    assert [trip.guard for trip in run.trips] == ["tracking"] and run.trips[0].t == run.result.t[k]
    np.testing.assert_allclose(run.result.tau[k:], _replayed_safe_torque(loop, run, k), rtol=1e-12, atol=1e-12)


def test_a_torque_rate_spike_trips_that_tick_and_the_spike_is_never_written(scara):
    class Spiking(PDController):
        def _control(self, t, q, v, ref):
            tau = super()._control(t, q, v, ref)
            if t >= 0.2:
                tau[1] += 100.0
            return tau

    reference = LSPB([0.2, 0.1], [0.3, -0.2], 1.0, 4.0)
    law = Spiking(scara, kp=[900.0, 300.0], kd=[60.0, 25.0])
    guard = TorqueRateLimit([20000.0, 12000.0], scara.joint_names, trip=True)
    loop, _driver, run = _run(scara, law, reference, [guard], 0.4)
    assert [(trip.guard, trip.joint) for trip in run.trips] == [("torque-rate", "joint2")]
    k = int(np.searchsorted(run.result.t, 0.2 - 1e-9))
    assert run.trips[0].t == pytest.approx(0.2) and run.result.t[k] == pytest.approx(0.2)
    assert np.abs(np.diff(run.result.tau[:k], axis=0)).max() < 20.0  # the law's torque, smooth, up to the trip
    assert abs(run.result.tau[k, 1] - run.result.tau[k - 1, 1]) < 90.0  # the 100 N m step never written
    np.testing.assert_allclose(run.result.tau[k:], _replayed_safe_torque(loop, run, k), rtol=1e-12, atol=1e-12)


def test_states_that_stop_coming_trip_after_the_promised_periods_and_the_arm_is_held_then_braked():
    ur5 = scara_pin.load_robot("ur5")
    start = np.array([0.0, -1.0, 1.0, -1.0, 0.5, 0.0])
    reference = LSPB(start, start + 0.5, 1.0, 2.0)
    law = PDController(ur5, kp=[900.0, 1200.0, 700.0, 90.0, 80.0, 60.0], kd=[60.0, 80.0, 40.0, 6.0, 5.0, 4.0])

    class Silent(SimulatedDriver):  # no state from tick 100 to 109 (the plant runs on, as a drive would)
        def read(self, timeout=0.0):
            state = super().read(timeout)
            if state is not None and 100 <= self._tick < 110:
                self.write(self._held)  # the drive keeps the last command over the silent period
                return None
            return state

        def write(self, torque):
            self._held = np.array(torque, dtype=float)
            super().write(torque)

    driver = Silent(ur5, initial_position=start)
    driver._held = np.zeros(6)
    loop = ControlLoop(law, reference, driver, guards=[StaleStateGuard(4)], check=False, give_up_after=1.0)
    run = loop.run(0.3)
    assert [trip.guard for trip in run.trips] == ["stale"]
    assert run.trips[0].t == pytest.approx(0.099 + 4e-3)  # four periods after the last state
    k = int(np.searchsorted(run.result.t, 0.11 - 1e-9))  # the first state after the silence
    assert run.result.t[k - 1] == pytest.approx(0.099)  # the silence is not logged
    np.testing.assert_allclose(run.result.tau[k:], _replayed_safe_torque(loop, run, k), rtol=1e-12, atol=1e-12)
    assert np.abs(driver.true_result(run.result).v[-1]).max() < 1e-3  # braked to rest
