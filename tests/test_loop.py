import math
import re
import warnings

import numpy as np
import pytest

import scara_pin
from scara_pin.controllers import ImplicitSlidingMode, PDController, SlidingModeController
from scara_pin.errors import InvalidArgument, InvalidState
from scara_pin.loop import ControlLoop, HardwareWarning, Measurement, SimulatedDriver, chatter_rate, preflight
from scara_pin.safety import Braking, PositionGuard
from scara_pin.scenario import scenario_from_dict
from scara_pin.trajectories import LSPB

CASES = {
    "paper": {},
    "realistic": {"controller": "vs-implicit", "plant": {"preset": "realistic"}},
    "ur5": {"robot": "ur5", "controller": "vs-eq"},
    "time-optimal": {"controller": "sta", "reference": {"kind": "time-optimal"}},
}


@pytest.mark.parametrize("case", CASES)
def test_loop_in_lockstep_is_the_simulation_bit_for_bit(case):
    simulation = scenario_from_dict(CASES[case]).build()
    expected = simulation.run()
    driver = SimulatedDriver(
        simulation.effects,
        control_period=simulation.control_period,
        plant_substeps=simulation.plant_substeps,
        initial_position=simulation.reference.start,
    )
    loop = ControlLoop(
        simulation.controller, simulation.reference, driver, control_period=simulation.control_period, check=False
    )
    run = loop.run(simulation.duration)
    assert not run.trips, run.trips  # the default guards hold on these runs
    logged = run.result
    for name in ("t", "tau", "saturated", "effort_limit"):
        np.testing.assert_array_equal(getattr(logged, name), getattr(expected, name), err_msg=name)
    for got, want in zip(logged.reference, expected.reference, strict=True):
        np.testing.assert_array_equal(got, want)
    if expected.sigma is not None:
        np.testing.assert_array_equal(logged.sigma, expected.sigma)
    truth = driver.true_result(logged)
    for name in ("q", "v", "position"):
        np.testing.assert_array_equal(getattr(truth, name), getattr(expected, name), err_msg=name)
    if simulation.effects.ideal:  # exact sensors: what the loop measured is the truth
        np.testing.assert_array_equal(logged.q, expected.q)


class _Recording(PDController):
    """PD that remembers the times it was called at."""

    def reset(self, batch=None):
        super().reset(batch)
        self.times = []

    def _control(self, t, q, v, ref):
        self.times.append(t)
        return super()._control(t, q, v, ref)


class _Stamped:
    """A drive double: stamped states from a list, the written torques kept."""

    measures_velocity = True

    def __init__(self, robot, stamps, q=None, velocity=True):
        self.joint_names = robot.joint_names
        self.stamps = list(stamps)
        self.q = np.zeros(robot.nq) if q is None else q
        self.velocity = velocity
        self.measures_velocity = velocity
        self.written = []
        self.reads = 0

    def read(self, timeout):
        self.reads += 1
        if not self.stamps:
            return None
        t = self.stamps.pop(0)
        if t is None:
            return None
        q = self.q(t) if callable(self.q) else self.q
        return Measurement(t, np.array(q, dtype=float), np.zeros(len(self.joint_names)) if self.velocity else None)

    def write(self, torque):
        self.written.append(np.array(torque))


@pytest.fixture(scope="module")
def scara():
    return scara_pin.load_robot("scara")


def test_the_law_gets_the_measured_time_not_k_times_the_period(scara):
    reference = LSPB([0.0, 0.0], [0.3, -0.2], 1.0, 4.0)
    controller = _Recording(scara, kp=[900.0, 300.0], kd=[60.0, 25.0])
    stamps = 100.0 + np.cumsum([0.0, 1e-3, 1.3e-3, 0.7e-3, 3.1e-3, 1e-3, 1e-3])  # a drive's clock, jittered and late
    driver = _Stamped(scara, stamps)
    run = ControlLoop(controller, reference, driver, guards=[], check=False).run(stamps[-1] - stamps[0])
    np.testing.assert_array_equal(controller.times, stamps - stamps[0])
    np.testing.assert_array_equal(run.result.t, stamps - stamps[0])
    np.testing.assert_array_equal(run.result.reference.q[3], reference.sample(stamps[3] - stamps[0]).q)
    assert run.late_states == 1  # the 3.1 ms gap
    np.testing.assert_array_equal(driver.written[-1], np.zeros(2))  # a run ends on zero torque


def test_a_stale_drive_trips_the_watchdog_writes_one_safe_command_then_stays_silent(scara):
    reference = LSPB([0.2, 0.1], [0.3, -0.2], 1.0, 4.0)
    controller = PDController(scara, kp=[900.0, 300.0], kd=[60.0, 25.0])
    q = np.array([0.2, 0.1])
    driver = _Stamped(scara, [0.0, 1e-3, 2e-3, None, None, None, None, None, 8e-3, 9e-3], q=q)
    loop = ControlLoop(controller, reference, driver, check=False, give_up_after=0.05, stale_periods=3)
    run = loop.run(None)
    assert [trip.guard for trip in run.trips] == ["stale"]
    assert run.trips[0].t == pytest.approx(2e-3 + 3e-3)  # reported when the third missing state was due
    # 3 law torques, the stale trip's one safe command, silence, then the safe state on fresh
    # states (never the law again), then the final zero torque.
    assert len(driver.written) == 3 + 1 + 2 + 1
    gravity = scara.gravity(q)
    np.testing.assert_allclose(driver.written[3], gravity)  # held, velocity unknown
    assert run.stale_ticks >= 5
    assert np.isnan(run.result.sigma).all() if run.result.sigma is not None else True


def test_a_non_finite_state_trips_and_the_loop_never_resumes_on_its_own(scara):
    reference = LSPB([0.2, 0.1], [0.3, -0.2], 1.0, 4.0)
    controller = SlidingModeController(
        scara, k1=[9.0, 11.0], k2=[1.0, 1.2], switching_gain=[60.0, 40.0], boundary_layer=[0.1, 0.2]
    )
    states = {0.0: [0.2, 0.1], 1e-3: [math.nan, 0.1], 2e-3: [0.2, 0.1], 3e-3: [0.2, 0.1]}
    driver = _Stamped(scara, list(states), q=lambda t: states[t])
    loop = ControlLoop(controller, reference, driver, check=False, guards=None)
    run = loop.run(3e-3)
    assert [(trip.guard, trip.joint) for trip in run.trips] == [("finite", "joint1")]
    np.testing.assert_allclose(run.result.tau[1], scara.gravity(np.array([0.2, 0.1])))  # held at the last good q
    # Then the braking plan from the first good state, at rest: held where it is (gravity alone).
    np.testing.assert_allclose(run.result.tau[2], scara.gravity(np.array([0.2, 0.1])), atol=1e-12)
    np.testing.assert_allclose(run.result.tau[3], run.result.tau[2])  # still safe: no resume without reset_trip()
    assert np.isnan(run.result.sigma[1:]).all() and np.isfinite(run.result.sigma[0]).all()


def test_reset_trip_lets_the_law_run_again(scara):
    reference = LSPB([0.2, 0.1], [0.3, -0.2], 1.0, 4.0)
    controller = PDController(scara, kp=[900.0, 300.0], kd=[60.0, 25.0])
    states = {0.0: [0.2, 0.1], 1e-3: [math.nan, 0.1], 2e-3: [0.2, 0.1], 3e-3: [0.2, 0.1]}

    class Resetting(_Stamped):
        def read(self, timeout):
            if self.reads == 3:
                loop.reset_trip()
            return super().read(timeout)

    driver = Resetting(scara, list(states), q=lambda t: states[t])
    loop = ControlLoop(controller, reference, driver, check=False)
    run = loop.run(3e-3)
    law = PDController(scara, kp=[900.0, 300.0], kd=[60.0, 25.0])
    expected = law.compute(3e-3, np.array([0.2, 0.1]), np.zeros(2), reference.sample(3e-3))
    np.testing.assert_array_equal(run.result.tau[3], expected)
    assert loop.trip is None and len(run.trips) == 1


def test_a_drive_without_velocities_needs_an_estimator(scara):
    reference = LSPB([0.0, 0.0], [0.3, -0.2], 1.0, 4.0)
    controller = PDController(scara, kp=[900.0, 300.0], kd=[60.0, 25.0])
    with pytest.raises(InvalidArgument, match="measures no velocity: give an estimator"):
        ControlLoop(controller, reference, _Stamped(scara, [0.0], velocity=False), check=False)

    class Difference:
        def reset(self, position):
            self.last = position.copy()

        def update(self, position, dt):
            velocity = (position - self.last) / dt
            self.last = position.copy()
            return velocity

    stamps = [0.0, 1e-3, 2e-3, 3e-3]
    driver = _Stamped(scara, stamps, q=lambda t: [0.5 * t, -2.0 * t], velocity=False)
    run = ControlLoop(controller, reference, driver, check=False, guards=[], estimator=Difference()).run(3e-3)
    np.testing.assert_allclose(run.result.v[1:], [[0.5, -2.0]] * 3, rtol=1e-9)
    np.testing.assert_array_equal(run.result.v[0], [0.0, 0.0])


def test_the_clock_paced_loop_runs_against_the_wall_clock_driver(scara):
    reference = LSPB([0.0, 0.0], [0.2, -0.1], 1.0, 4.0)
    controller = PDController(scara, kp=[900.0, 300.0], kd=[60.0, 25.0])
    driver = SimulatedDriver(scara, initial_position=[0.0, 0.0], realtime=True, control_period=2e-3)
    run = ControlLoop(controller, reference, driver, control_period=2e-3, pacing="clock", check=False).run(0.1)
    t = run.result.t
    ticks = t / 2e-3
    np.testing.assert_allclose(ticks, np.round(ticks), atol=1e-9)  # states at whole periods of the plant
    assert np.all(np.diff(t) > 0) and t[-1] >= 0.1 - 1e-3
    assert len(run.compute_time) == len(t)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"pacing": "fast"}, "unknown pacing 'fast'"),
        ({"guards": ["position"]}, "guards must be scara_pin.safety Guard objects"),
        ({"control_period": math.nan}, "control_period must be a finite number > 0"),
        ({"safe_state": "brake"}, "unknown safe state 'brake'"),
        ({"braking": "hard"}, "braking must be a scara_pin.safety Braking, got str"),
        ({"give_up_after": -1.0}, "give_up_after must be a finite number > 0"),
        ({"final_torque": "hold"}, "final_torque must be 'zero' or 'safe'"),
        ({"estimator": object()}, "estimator must have reset"),
        ({"duration": 1e9}, "their logs need .* GiB, more than half of this machine's"),
    ],
)
def test_bad_loop_arguments_are_named(scara, change, message):
    reference = LSPB([0.0, 0.0], [0.3, -0.2], 1.0, 4.0)
    controller = PDController(scara, kp=[900.0, 300.0], kd=[60.0, 25.0])
    with pytest.raises(InvalidArgument, match=message):
        ControlLoop(controller, reference, _Stamped(scara, [0.0]), check=False, **change)


def test_a_driver_of_other_joints_is_refused(scara):
    ur5 = scara_pin.load_robot("ur5")
    reference = LSPB([0.0, 0.0], [0.3, -0.2], 1.0, 4.0)
    controller = PDController(scara, kp=[900.0, 300.0], kd=[60.0, 25.0])
    with pytest.raises(InvalidArgument, match=r"driver joints .* differ from the controller's"):
        ControlLoop(controller, reference, _Stamped(ur5, [0.0]), check=False)
    with pytest.raises(InvalidArgument, match="duration must be a finite number"):
        ControlLoop(controller, reference, _Stamped(scara, [0.0]), check=False).run(math.inf)


def test_preflight_names_the_chattering_law_and_the_chattering_free_ones():
    simulation = scenario_from_dict({}).build()  # the paper's vs, (23), 1 ms
    with pytest.warns(HardwareWarning, match="vs chatters at a control period of 1 ms.*use vs-implicit, sta"):
        ControlLoop(simulation.controller, simulation.reference, _Stamped(simulation.plant, [0.0]))
    rate = chatter_rate(simulation.controller, simulation.reference, 1e-3)
    assert rate.max() > 20  # the +-u0 limit cycle: tens of full effort ranges a second
    implicit = scenario_from_dict({"controller": "vs-implicit"}).build()
    quiet = chatter_rate(implicit.controller, implicit.reference, 1e-3)
    assert quiet.max() < 0.5  # the same gains, implicit: far below the bound
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ControlLoop(implicit.controller, implicit.reference, _Stamped(implicit.plant, [0.0]))


def test_preflight_refuses_a_law_told_another_period_and_names_a_gain_above_the_limit(scara):
    reference = LSPB([0.0, 0.0], [0.3, -0.2], 1.0, 4.0)
    implicit = ImplicitSlidingMode(
        scara,
        k1=[9.0, 11.0],
        k2=[1.0, 1.2],
        switching_gain=[400.0, 40.0],
        boundary_layer=[0.1, 0.2],
        control_period=1e-3,
    )
    with pytest.raises(InvalidArgument, match=r"vs-implicit predicts over a control period of 0\.001 s but the loop"):
        preflight(implicit, reference, 2e-3)
    findings = preflight(implicit, reference, 2e-3, allow_period_mismatch=True)
    assert any("runs at 0.002 s" in f for f in findings)
    above = [f for f in findings if "above its effort limit" in f]
    assert len(above) == 1 and "joint1's switching gain 400 is above its effort limit 333" in above[0]


def test_simulate_names_a_switching_gain_above_the_effort_limit(capsys):
    from scara_pin.cli import main

    assert main(["simulate", "--u0", "400,50", "--duration", "0.2"]) == 0
    err = capsys.readouterr().err
    assert "joint1's switching gain 400 is above its effort limit 333: the drive clamps it" in err


def test_a_loop_log_is_a_result_file_the_viewer_and_figures_read(tmp_path):
    from scara_pin.results import load_result, save_csv, save_npz
    from scara_pin.viz import plot_result

    run = scenario_from_dict({"robot": "ur5", "controller": "vs-eq"}).build_loop(check=False).run(0.3)
    saved = load_result(save_npz(run.result, tmp_path / "run.npz"))
    for name in ("t", "q", "v", "tau", "sigma", "position"):
        np.testing.assert_array_equal(getattr(saved, name), getattr(run.result, name))
    assert saved.metadata["loop"]["overruns"] == run.overruns and saved.integrator == "rk4"
    assert saved.tool is not None and saved.tool.frame == "tool0"  # the tool's error, in mm, on a loop's log too
    np.testing.assert_array_equal(saved.tool.position_error_norm, run.result.tool.position_error_norm)
    save_csv(run.result, tmp_path / "run.csv")
    plot_result(saved, tmp_path / "run.png")
    assert (tmp_path / "run.png").stat().st_size > 10_000


def test_an_interrupt_inside_the_loop_leaves_zero_torque_on_the_drive(scara):
    reference = LSPB([0.2, 0.1], [0.3, -0.2], 1.0, 4.0)
    controller = PDController(scara, kp=[900.0, 300.0], kd=[60.0, 25.0])

    class Interrupted(_Stamped):
        def read(self, timeout):
            if self.reads == 4:
                raise KeyboardInterrupt
            return super().read(timeout)

    driver = Interrupted(scara, [0.0, 1e-3, 2e-3, 3e-3, 4e-3, 5e-3], q=np.array([0.21, 0.1]))
    loop = ControlLoop(controller, reference, driver, check=False)
    with pytest.raises(KeyboardInterrupt):
        loop.run(1.0)
    assert len(driver.written) == 5 and np.abs(driver.written[3]).max() > 1.0
    np.testing.assert_array_equal(driver.written[-1], np.zeros(2))


def test_stop_from_another_thread_ends_the_run_with_its_log(scara):
    reference = LSPB([0.2, 0.1], [0.3, -0.2], 1.0, 4.0)
    controller = PDController(scara, kp=[900.0, 300.0], kd=[60.0, 25.0])

    class Stopping(_Stamped):
        def read(self, timeout):
            if self.reads == 6:
                loop.stop()
            return super().read(timeout)

    driver = Stopping(scara, np.arange(100) * 1e-3, q=np.array([0.2, 0.1]))
    loop = ControlLoop(controller, reference, driver, check=False)
    run = loop.run(None)
    assert len(run.result.t) == 7  # the tick that asked to stop still ran
    np.testing.assert_array_equal(driver.written[-1], np.zeros(2))


def test_the_guides_integration_runs_as_written(tmp_path, monkeypatch, capsys):
    """The "On the robot" guide's example, exactly as printed there: no trip, the log saved and drawn."""
    import re
    from pathlib import Path

    guide = (Path(__file__).resolve().parents[1] / "docs" / "guides" / "on-the-robot.md").read_text(encoding="utf-8")
    (code,) = re.findall(r"```python\n(.*?)```", guide, re.S)
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(code, "docs/guides/on-the-robot.md", "exec"), namespace)
    run = namespace["run"]
    assert not run.trips and run.result.metadata["loop"]["driver"] == "SimulatedDriver"
    assert np.abs(run.result.position_error).max() < 0.02  # realistic plant, velocity from positions
    assert (tmp_path / "ur5_run.npz").stat().st_size > 0 and (tmp_path / "ur5_run.png").stat().st_size > 10_000
    assert "trips: []" in capsys.readouterr().out


def test_the_log_keeps_its_own_copy_of_a_state_the_driver_reuses(scara):
    reference = LSPB([0.2, 0.1], [0.3, -0.2], 1.0, 4.0)
    controller = PDController(scara, kp=[900.0, 300.0], kd=[60.0, 25.0])
    buffer = np.array([0.2, 0.1])

    class Reusing(_Stamped):  # an SDK that fills one array in place every frame
        def read(self, timeout):
            measurement = super().read(timeout)
            if measurement is None:
                return None
            buffer[:] = [0.2 + measurement.t, 0.1]
            return measurement._replace(q=buffer)

    run = ControlLoop(controller, reference, Reusing(scara, [0.0, 1e-3, 2e-3]), check=False).run(2e-3)
    np.testing.assert_allclose(run.result.q[:, 0], [0.2, 0.201, 0.202])


class _Faulty(_Stamped):
    """A drive double whose frames may be faults: an exception to raise, or a bad measurement."""

    def __init__(self, robot, frames):
        super().__init__(robot, [])
        self.frames = list(frames)

    def read(self, timeout):
        self.reads += 1
        if not self.frames:
            return None
        frame = self.frames.pop(0)
        if isinstance(frame, Exception):
            raise frame
        return frame


def _good(t, q=(0.2, 0.1)):
    return Measurement(t, np.array(q, dtype=float), np.zeros(2))


@pytest.mark.parametrize(
    ("fault", "named"),
    [
        (ConnectionError("bus off"), "the driver's read raised ConnectionError: bus off"),
        (Measurement(2e-3, np.array([0.2]), np.zeros(2)), r"the driver's q has shape \(1,\), the model needs \(2,\)"),
        (Measurement(2e-3, np.array(["a", "b"]), np.zeros(2)), "the driver's q is not numbers"),
        (Measurement(2e-3, np.array([0.2, 0.1]), np.zeros(3)), r"the driver's v has shape \(3,\)"),
        (Measurement(math.inf, np.array([0.2, 0.1]), np.zeros(2)), "the driver's time stamp is inf, not a finite"),
        (Measurement("now", np.array([0.2, 0.1]), np.zeros(2)), "the driver's time stamp is 'now'"),
        ((2e-3, [0.2, 0.1]), "the driver's read gave a tuple, not a Measurement"),
    ],
)
def test_a_driver_fault_ends_the_run_safe_with_its_log_and_names_the_fault(scara, fault, named):
    last_good = np.array([0.2, 0.1])
    reference = LSPB([0.2, 0.1], [0.3, -0.2], 1.0, 4.0)
    controller = PDController(scara, kp=[900.0, 300.0], kd=[60.0, 25.0])
    driver = _Faulty(scara, [_good(0.0), _good(1e-3), fault, _good(3e-3)])
    run = ControlLoop(controller, reference, driver, check=False).run(1.0)
    assert run.fault is not None and run.fault.guard == "driver" and run.trips[-1] is run.fault
    assert re.search(named, run.fault.reason), run.fault.reason
    assert run.result.metadata["loop"]["fault"]["reason"] == run.fault.reason
    np.testing.assert_array_equal(run.result.t, [0.0, 1e-3])  # the log up to the fault
    assert len(driver.written) == 3 and np.isfinite(driver.written).all()
    # The last command is the safe state's hold for the last good state, not zero torque.
    np.testing.assert_allclose(driver.written[-1], scara.gravity(last_good))
    assert driver.reads == 3  # the run ended at the fault


def test_a_driver_fault_holds_the_arm_against_gravity_at_the_last_good_state():
    ur5 = scara_pin.load_robot("ur5")
    q = np.array([0.1, -1.2, 0.8, -0.4, 0.3, 0.2])
    reference = LSPB(q, q, 1.0, 1.0)
    controller = PDController(ur5, kp=300.0, kd=30.0)
    driver = _Faulty(ur5, [Measurement(0.0, q, np.zeros(6)), RuntimeError("EtherCAT frame lost")])
    run = ControlLoop(controller, reference, driver, check=False).run(1.0)
    assert np.abs(ur5.gravity(q)).max() > 10
    np.testing.assert_allclose(driver.written[-1], ur5.gravity(q))
    assert "EtherCAT frame lost" in run.fault.reason
    zero = _Faulty(ur5, [Measurement(0.0, q, np.zeros(6)), RuntimeError("gone")])
    ControlLoop(controller, reference, zero, check=False, safe_state="zero").run(1.0)
    np.testing.assert_array_equal(zero.written[-1], np.zeros(6))


def test_a_write_that_raises_is_a_fault_too(scara):
    reference = LSPB([0.2, 0.1], [0.3, -0.2], 1.0, 4.0)
    controller = PDController(scara, kp=[900.0, 300.0], kd=[60.0, 25.0])

    class Refusing(_Stamped):
        def write(self, torque):
            if len(self.written) == 2:
                self.written.append(None)
                raise OSError("socket closed")
            super().write(torque)

    driver = Refusing(scara, [0.0, 1e-3, 2e-3, 3e-3], q=np.array([0.2, 0.1]))
    run = ControlLoop(controller, reference, driver, check=False).run(1.0)
    assert "the driver's write raised OSError: socket closed" in run.fault.reason
    assert len(run.result.t) == 2  # the tick whose write failed is not logged as written
    np.testing.assert_allclose(driver.written[-1], scara.gravity(np.array([0.2, 0.1])))


def test_a_nan_first_frame_trips_with_zero_torque_then_the_safe_state_holds_the_good_states(scara):
    reference = LSPB([0.2, 0.1], [0.3, -0.2], 1.0, 4.0)
    controller = PDController(scara, kp=[900.0, 300.0], kd=[60.0, 25.0])
    frames = [Measurement(0.0, np.array([math.nan, 0.1]), np.zeros(2)), _good(1e-3), _good(2e-3)]
    driver = _Faulty(scara, frames)
    run = ControlLoop(controller, reference, driver, check=False).run(2e-3)
    assert [trip.guard for trip in run.trips] == ["finite"] and run.fault is None
    np.testing.assert_array_equal(driver.written[0], np.zeros(2))  # no good state yet: zero, never NaN
    assert np.isfinite(driver.written).all()
    # A NaN velocity once the arm is known: held at the last good state, no NaN written.
    frames = [_good(0.0), Measurement(1e-3, np.array([0.2, 0.1]), np.array([math.nan, 0.0])), _good(2e-3)]
    driver = _Faulty(scara, frames)
    run = ControlLoop(controller, reference, driver, check=False).run(2e-3)
    assert [trip.guard for trip in run.trips] == ["finite"] and np.isfinite(driver.written).all()


def test_a_driver_that_fails_before_any_state_raises_naming_the_fault(scara):
    reference = LSPB([0.2, 0.1], [0.3, -0.2], 1.0, 4.0)
    controller = PDController(scara, kp=[900.0, 300.0], kd=[60.0, 25.0])
    driver = _Faulty(scara, [ConnectionError("no drive")])
    with pytest.raises(InvalidState, match="the driver failed before its first state: the driver's read raised"):
        ControlLoop(controller, reference, driver, check=False).run(1.0)
    np.testing.assert_array_equal(driver.written[-1], np.zeros(2))  # nothing known: zero torque


def test_the_loop_uses_the_drivers_latency_and_one_braking_model(scara):
    reference = LSPB([0.2, 0.1], [0.3, -0.2], 1.0, 4.0)
    controller = PDController(scara, kp=[900.0, 300.0], kd=[60.0, 25.0])
    realistic = scenario_from_dict({"plant": {"preset": "realistic"}}).build().effects
    driver = SimulatedDriver(realistic, initial_position=[0.2, 0.1])
    assert driver.latency == pytest.approx(1e-3 + 1.4e-3)  # one tick of delay and the slower motor's lag
    loop = ControlLoop(controller, reference, driver, check=False)
    position = next(g for g in loop.guards if g.name == "position")
    assert position.braking is loop.braking is loop.safe.braking and loop.braking.latency == driver.latency
    assert ControlLoop(controller, reference, _Stamped(scara, [0.0]), check=False).braking.latency == 1e-3
    guard = PositionGuard(scara, control_period=1e-3, latency=0.0)
    assert ControlLoop(controller, reference, driver, guards=[guard], check=False).safe.braking is guard.braking
    with pytest.raises(InvalidArgument, match="must share one Braking"):
        ControlLoop(controller, reference, driver, guards=[guard], braking=Braking(scara, control_period=1e-3))
    with pytest.raises(InvalidArgument, match=r"the braking model is for .* at 0.002 s"):
        ControlLoop(controller, reference, driver, braking=Braking(scara, control_period=2e-3), check=False)

    class Late(_Stamped):
        latency = -1.0

    with pytest.raises(InvalidArgument, match="driver Late's latency must be a finite number >= 0"):
        ControlLoop(controller, reference, Late(scara, [0.0]), check=False)
