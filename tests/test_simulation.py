"""Closed-loop simulation: the paper's case, integration accuracy, plant/model seam, divergence."""

from __future__ import annotations

import numpy as np
import pytest

from scara_pin import DivergenceError, InvalidArgument, paper
from scara_pin.controllers import ComputedTorqueController, Controller, PDController, PDGravityController
from scara_pin.metrics import tracking_metrics
from scara_pin.scenario import Scenario
from scara_pin.simulation import Simulation
from scara_pin.trajectories import LSPB


@pytest.fixture(scope="module")
def paper_run():
    return Scenario().build().run()


def test_paper_case_tracks_within_a_few_milliradians(paper_run):
    metrics = tracking_metrics(paper_run)
    assert np.all(metrics.max_abs_position_error < 5e-3)
    assert np.all(np.abs(metrics.final_position_error) < 1e-4)
    # G(q) = 0 in the planar case, so |u| <= u0 whatever the state, eq. (8).
    assert np.all(metrics.max_abs_torque <= np.array(paper.PAPER_GAINS["switching_gain"]) + 1e-9)
    assert not paper_run.saturated.any()


def test_paper_case_chatters_only_at_the_beginning(paper_run):
    # With a 1 ms hold the boundary layer is unstable near q2 = 0 (see tuning.sampled_loop_gain).
    early = tracking_metrics(paper_run, stop=0.5).torque_total_variation
    late = tracking_metrics(paper_run, start=0.8).torque_total_variation
    assert np.all(early > 100 * late)


def test_plant_integration_converges_to_a_finer_step(scara):
    coarse = Scenario().build()
    fine = Scenario(plant_substeps=10).build()
    a, b = coarse.run(), fine.run()
    assert fine.plant_step == pytest.approx(coarse.plant_step / 10)
    assert np.abs(a.q - b.q).max() < 1e-6
    assert np.abs(a.v - b.v).max() < 1e-5


def test_euler_integrator_is_first_order():
    truth = Scenario(controller="ct", plant_substeps=40).build().run().q
    errors = [
        np.abs(Scenario(controller="ct", integrator="euler", plant_substeps=n).build().run().q - truth).max()
        for n in (2, 4)
    ]
    assert 1.6 < errors[0] / errors[1] < 2.4


def test_computed_torque_with_exact_model_tracks_closely(scara):
    run = Scenario(controller="ct").build().run()
    assert tracking_metrics(run).max_abs_position_error.max() < 5e-4


def test_mass_error_hurts_computed_torque_more_than_sliding_mode():
    metrics = {}
    for controller in ("vs", "ct"):
        run = Scenario(controller=controller, mass_scale=1.5).build().run()
        metrics[controller] = tracking_metrics(run).max_abs_position_error.max()
    assert metrics["vs"] < 6e-3
    assert metrics["vs"] < metrics["ct"]


def test_controller_keeps_the_nominal_model(scara):
    simulation = Scenario(mass_scale=2.0).build()
    q = np.array([0.3, 0.4])
    np.testing.assert_allclose(simulation.plant.mass_matrix(q), 2.0 * simulation.controller.robot.mass_matrix(q))


def test_pd_steady_state_error_against_gravity_is_g_over_kp(scara4):
    kp = np.array([1e3, 1e3, 2e4, 1e2])
    start = np.array([0.0, 0.0, 0.25, 0.0])
    hold = LSPB(start, start, 1.0, 1.0)
    pd = PDController(scara4, kp=kp, kd=2 * np.sqrt(kp * 4.0))
    run = Simulation(scara4, pd, hold, duration=3.0).run()
    expected = -scara4.gravity(scara4.configuration(start)) / kp  # equilibrium: -Kp e = G
    np.testing.assert_allclose(run.position_error[-1], expected, atol=1e-6)
    pdg = PDGravityController(scara4, kp=kp, kd=2 * np.sqrt(kp * 4.0))
    assert np.abs(Simulation(scara4, pdg, hold, duration=3.0).run().position_error[-1]).max() < 1e-9


def test_continuous_joint_arm_runs(load):
    run = Scenario(robot="kinova", controller="ct").build().run()
    assert run.q.shape[1] == 9 and run.position.shape[1] == 6
    assert tracking_metrics(run).max_abs_position_error.max() < 1e-2


class FullTorque(Controller):
    name = "full"

    def _control(self, t, q, v, ref):
        return self._limit.copy()


def test_divergence_names_time_and_joint(scara):
    hold = LSPB([0.0, 0.0], [0.0, 0.0], 1.0, 1.0)
    with pytest.raises(DivergenceError, match=r"diverged at t=0\.\d+ s on joint\(s\) \['joint1'"):
        Simulation(scara, FullTorque(scara), hold, duration=5.0).run()


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"duration": 0.0}, "duration must be a finite number > 0"),
        ({"duration": 1.0, "control_period": -1e-3}, "control_period must be"),
        ({"duration": 1.0, "plant_substeps": 0}, "plant_substeps must be an integer >= 1"),
        ({"duration": 1.0, "integrator": "rk45"}, "unknown integrator 'rk45'"),
    ],
)
def test_bad_simulation_settings(scara, kwargs, match):
    hold = LSPB([0.0, 0.0], [0.0, 0.0], 1.0, 1.0)
    with pytest.raises(InvalidArgument, match=match):
        Simulation(scara, PDController(scara, kp=1.0, kd=1.0), hold, **kwargs)


def test_model_and_plant_must_have_the_same_joints(scara, scara4):
    hold = LSPB([0.0, 0.0], [0.0, 0.0], 1.0, 1.0)
    with pytest.raises(InvalidArgument, match="differ from the plant"):
        Simulation(scara, ComputedTorqueController(scara4, kp=1.0, kd=1.0), hold, duration=1.0)


class PushJointOne(Controller):
    """Drives joint 1 with a constant torque, holds joint 2: it leaves its limit, then comes back."""

    name = "push"

    def _control(self, t, q, v, ref):
        return np.array([40.0 if t < 0.6 else -300.0 * v[0] - 400.0 * (q[0] - 2.0), -50.0 * v[1] - 200.0 * q[1]])


def test_joint_limit_violations_are_reported_with_first_time_and_excursion(scara, tmp_path):
    from scara_pin.results import load_result, save_npz

    hold = LSPB([1.5, 0.0], [1.5, 0.0], 1.0, 1.0)
    result = Simulation(scara, PushJointOne(scara), hold, duration=1.5).run()
    position = result.position[:, 0]
    outside = np.flatnonzero(position > 2.25)
    assert outside.size > 0
    (violation,) = result.joint_limit_violations
    assert violation.joint == "joint1"
    assert violation.first_time == pytest.approx(result.t[outside[0]])
    assert violation.largest_excursion == pytest.approx(position.max() - 2.25)
    again = load_result(save_npz(result, tmp_path / "run.npz"))
    assert again.joint_limit_violations == result.joint_limit_violations


def test_no_violation_is_an_empty_list_in_json(capsys):
    import json

    from scara_pin.cli import main

    assert main(["simulate", "--json", "--duration", "0.1"]) == 0
    assert json.loads(capsys.readouterr().out)["joint_limit_violations"] == []


def test_a_violation_is_a_warning_and_a_json_entry(tmp_path, capsys):
    import json

    from scara_pin.cli import main

    scenario = tmp_path / "far.toml"
    scenario.write_text(
        # An underdamped computed-torque loop (zeta = 0.05) overshoots a goal set on the limit.
        "controller = 'ct'\nhold = 0.0\n[gains]\nkp = [400.0, 400.0]\nkd = [2.0, 2.0]\n"
        "[reference]\nstart = [1.5, 0.0]\ngoal = [2.25, 0.0]\nmax_velocity = 3.0\nacceleration = 40.0\n"
    )
    assert main(["simulate", "--config", str(scenario), "--json", "--duration", "0.6"]) == 0
    captured = capsys.readouterr()
    rows = json.loads(captured.out)["joint_limit_violations"]
    assert [row["joint"] for row in rows] == ["joint1"] and rows[0]["largest_excursion"] > 0
    assert "scara-pin: warning: joint joint1 left its position limits at t = " in captured.err


class _FullCounting(FullTorque):
    def __init__(self, robot):
        super().__init__(robot)
        self.calls = 0

    def _control(self, t, q, v, ref):
        self.calls += 1
        return super()._control(t, q, v, ref)


def test_a_run_past_its_limits_stops_early_and_says_so(scara):
    """Full torque from rest leaves the limits for good: the run ends within a check interval of it."""
    from scara_pin.simulation import _CHECK_TICKS

    hold = LSPB([0.0, 0.0], [0.0, 0.0], 1.0, 1.0)
    counting = _FullCounting(scara)
    with pytest.raises(DivergenceError, match="whole joint range past its limit") as error:
        Simulation(scara, counting, hold, duration=20.0).run()
    tick = round(float(str(error.value).split("t=")[1].split(" s")[0]) / 1e-3)
    assert tick < counting.calls <= tick + _CHECK_TICKS + 1 < 20000
    # A run that ends two ticks after the crossing, before the next look: the log's check finds it.
    assert all(k % _CHECK_TICKS for k in range(tick, tick + 3))
    with pytest.raises(DivergenceError, match=f"t={tick * 1e-3:.4f} s"):
        Simulation(scara, FullTorque(scara), hold, duration=(tick + 2) * 1e-3).run()


def test_a_state_that_is_no_longer_finite_is_a_divergence(tmp_path):
    """The largest torque a double holds on a light joint: the acceleration overflows to inf, then NaN."""
    from scara_pin import load_robot

    path = tmp_path / "disc.urdf"
    path.write_text(
        """<robot name="disc"><link name="base"/><link name="disc"><inertial><mass value="0.1"/>
        <inertia ixx="1e-6" iyy="1e-6" izz="1e-6" ixy="0" ixz="0" iyz="0"/></inertial></link>
        <joint name="spin" type="continuous"><parent link="base"/><child link="disc"/><axis xyz="0 0 1"/>
        <limit effort="1e308" velocity="50"/></joint></robot>"""
    )
    disc = load_robot(path)
    hold = LSPB([0.0], [0.0], 1.0, 1.0)
    with pytest.raises(DivergenceError, match=r"at t=0\.0010 s on joint\(s\) \['spin'\]: the state is not finite"):
        Simulation(disc, FullTorque(disc), hold, duration=1.0).run()


@pytest.mark.parametrize("batched", [False, True])
def test_a_robot_given_as_the_plant_takes_the_chosen_integrator(scara, batched):
    """integrator="euler" on a bare robot: v1 = v0 + h a(q0, v0), q1 = q0 + h v1 (semi-implicit Euler)."""
    from scara_pin.simulation import BatchSimulation

    hold = LSPB([0.3, -0.2], [0.3, -0.2], 1.0, 1.0)
    controller = PDController(scara, kp=[40.0, 25.0], kd=[3.0, 2.0])
    options = {"duration": 0.003, "integrator": "euler", "initial_velocity": [0.5, -0.7]}
    if batched:
        (result,) = BatchSimulation([scara], controller, hold, **options).run()
    else:
        result = Simulation(scara, controller, hold, **options).run()
    h = 1e-3
    v1 = result.v[0] + h * scara.forward_dynamics(result.q[0], result.v[0], result.tau[0])
    assert result.integrator == "euler"
    np.testing.assert_allclose(result.v[1], v1, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(result.q[1], result.q[0] + h * v1, rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("name", ["vs-implicit", "sta"])
def test_a_law_told_one_control_period_is_refused_at_another_unless_told(scara, name):
    from scara_pin.controllers import CONTROLLERS
    from scara_pin.simulation import BatchSimulation

    scenario = Scenario(controller=name, control_period=2e-3)
    reference = scenario.trajectory(scara)
    controller = scenario.build_controller(scara, reference)
    assert controller.control_period == 2e-3 and name in CONTROLLERS
    with pytest.raises(InvalidArgument, match=rf"controller '{name}' predicts over a control period of 0.002 s"):
        Simulation(scara, controller, reference, duration=0.05, control_period=1e-3)
    with pytest.raises(InvalidArgument, match="allow_period_mismatch=True"):
        BatchSimulation([scara, scara], controller, reference, duration=0.05, control_period=1e-3)
    told = Simulation(scara, controller, reference, duration=0.05, control_period=1e-3, allow_period_mismatch=True)
    assert told.run().t[-1] == pytest.approx(0.05)
    Simulation(scara, controller, reference, duration=0.05, control_period=2e-3)  # its own period: fine


@pytest.mark.parametrize(
    "options, match",
    [
        ({"metadata": "run 1"}, "metadata must be a dict or one dict per plant, got str"),
        ({"metadata": [{}, "x"]}, "metadata must be a dict, got str"),
        ({"warnings": "careful"}, "warnings must be a list of strings"),
        ({"allow_period_mismatch": "yes"}, "allow_period_mismatch must be true or false"),
        ({"integrator": "leapfrog"}, "leapfrog"),
        ({"duration": float("nan")}, "duration must be a finite number > 0"),
    ],
)
def test_batch_simulation_inputs_are_refused_at_construction(scara, options, match):
    from scara_pin.simulation import BatchSimulation

    reference = LSPB([0, 0], [1.0, 0.5], max_velocity=2.0, acceleration=4.0, robot=scara)
    controller = PDController(scara, kp=[50.0, 20.0], kd=[5.0, 2.0])
    arguments = {"duration": 0.05, **options}
    with pytest.raises(InvalidArgument, match=match) as info:
        BatchSimulation([scara, scara.with_mass_scale(1.2)], controller, reference, **arguments)
    assert isinstance(info.value, ValueError)
