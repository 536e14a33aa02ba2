"""Gain rules: what they promise about the sampled loop, checked against simulation."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from scara_pin import IncompleteModel, InvalidArgument, paper
from scara_pin.controllers import CONTROLLERS
from scara_pin.metrics import tracking_metrics
from scara_pin.scenario import Scenario
from scara_pin.trajectories import LSPB
from scara_pin.tuning import (
    DEFAULT_BANDWIDTH,
    DYNAMICS_SAMPLES,
    LOOP_MARGIN,
    LoopDesign,
    boundary_layer_contraction,
    default_gains,
    dynamics_envelope,
    friction_allowance,
    friction_findings,
    friction_limit,
    layer_stiffness,
    loop_design,
    loop_radius,
    rule_gains,
    sampled_loop_gain,
    switching_coverage,
)


def test_paper_gains_are_the_default_for_the_paper_scara(scara):
    reference = Scenario().trajectory(scara)
    assert default_gains("vs", scara, reference, 1e-3) == paper.PAPER_GAINS


def test_paper_gains_exceed_the_chattering_threshold_at_the_start(scara):
    gain = np.array(paper.PAPER_GAINS["switching_gain"]) / np.array(paper.PAPER_GAINS["boundary_layer"])
    # Independent of the library: eigenvalues of I - T H^-1 K with H from the tables by hand.
    from .test_robot import planar_two_link

    inertia, _ = planar_two_link(np.zeros(2), np.zeros(2))
    by_hand = np.abs(np.linalg.eigvals(np.eye(2) - 1e-3 * np.linalg.inv(inertia) * gain)).max()
    assert boundary_layer_contraction(scara, np.zeros(2), gain, 1e-3) == pytest.approx(by_hand)
    assert by_hand > 1.0 > boundary_layer_contraction(scara, np.array([0.0, 1.0]), gain, 1e-3)


@pytest.mark.parametrize("name", ["ur5", "panda", "kinova", "scara-4dof"])
def test_vs_rule_puts_the_sampled_loop_gain_at_one(load, name):
    robot = load(name)
    reference = Scenario(robot=name).trajectory(robot)
    gains = default_gains("vs", robot, reference, 1e-3)
    velocity_gain = np.array(gains["switching_gain"]) * np.array(gains["k2"]) / np.array(gains["boundary_layer"])
    sampled = sampled_loop_gain(dynamics_envelope(robot, reference), velocity_gain, 1e-3)
    assert sampled == pytest.approx(1.0, rel=1e-9)  # the explicit laws' sign-flip bound
    np.testing.assert_allclose(gains["k1"], 50.0)
    envelope = dynamics_envelope(robot, reference)
    assert np.all(np.array(gains["switching_gain"]) + envelope.max_gravity <= 0.9 * robot.effort_limit + 1e-9)


def test_rule_gains_on_the_papers_arm_and_move_do_not_chatter(scara):
    rule = rule_gains("vs", scara, Scenario().trajectory(scara), 1e-3)
    assert rule["k1"] == [50.0, 50.0]
    metrics = tracking_metrics(Scenario(gains=rule).build().run())
    paper_metrics = tracking_metrics(Scenario().build().run())
    assert metrics.torque_total_variation.max() < 500.0 < paper_metrics.torque_total_variation.min()
    assert np.all(metrics.max_abs_position_error < paper_metrics.max_abs_position_error)


def test_arm_too_weak_for_its_weight_is_reported(tmp_path):
    from scara_pin import load_robot

    urdf = pendulum_urdf(tmp_path / "weak.urdf", mass=10, inertia=0.1, effort=5)
    robot = load_robot(urdf)
    reference = Scenario(robot=str(urdf)).trajectory(robot)
    with pytest.raises(IncompleteModel, match=r"\['shoulder'\] cannot hold the arm against gravity"):
        default_gains("vs", robot, reference, 1e-3)


@pytest.mark.parametrize("controller", ["pd", "pdg", "pid"])
def test_classical_defaults_respect_the_sampled_bound_on_a_coupled_arm(load, controller):
    robot = load("xarm7")
    reference = Scenario(robot="xarm7").trajectory(robot)
    gains = default_gains(controller, robot, reference, 1e-3)
    loop = sampled_loop_gain(dynamics_envelope(robot, reference), np.array(gains["kd"]), 1e-3)
    assert loop <= 1.0 + 1e-9
    result = Scenario(robot="xarm7", controller=controller, hold=0.2).build().run()
    assert tracking_metrics(result).torque_total_variation.max() < 1000.0


# ---------------------------------------------------------- the rules, recomputed independently
def envelope_by_hand(robot, reference):
    """m_i, h_i, tau_ff_i, max |G_i| and H^-1 at the rule's sample instants, by the Robot API only."""
    times = np.linspace(0.0, reference.duration, DYNAMICS_SAMPLES)
    inverses, feedforward, gravity, diagonal = [], [], [], []
    for t in times:
        desired = reference.sample(t)
        q = robot.configuration(desired.q)
        inertia = robot.mass_matrix(q)
        inverses.append(np.linalg.inv(inertia))
        diagonal.append(np.diag(inertia))
        g = robot.gravity(q)
        feedforward.append(np.abs(robot.inverse_dynamics(q, desired.v, desired.a) - g))
        gravity.append(np.abs(g))
    inverses = np.array(inverses)
    speed = np.max([np.abs(reference.sample(t).v) for t in times], axis=0)
    return {
        "speed": speed,
        # the friction allowance: breakaway 4.5 % of the effort, viscous 2 % of it per rad/s at the peak
        # speed; joint i's share of every joint's, sum_j |(H^-1)_ij| F_j / (H^-1)_ii, at its worst sample
        "friction": np.max(
            [
                sum(abs(inverse[:, j]) * robot.effort_limit[j] * (0.045 + 0.02 * speed[j]) for j in range(robot.nv))
                / np.diag(inverse)
                for inverse in inverses
            ],
            axis=0,
        ),
        "m": np.max(diagonal, axis=0),
        "h": np.max([np.diag(x) for x in inverses], axis=0),
        "tau_ff": np.max(feedforward, axis=0),
        "g": np.max(gravity, axis=0),
        "inverses": inverses,
    }


def worst_radius(inverses, gain, period):
    return max(np.abs(np.linalg.eigvals(period * inverse * gain[None, :])).max() for inverse in inverses)


@pytest.mark.parametrize("name, period", [("ur5", 1e-3), ("panda", 2e-3), ("scara-4dof", 5e-4)])
@pytest.mark.parametrize("controller", ["vs", "vs-eq", "vs-implicit"])
def test_sliding_mode_rule_by_hand(load, name, period, controller):
    robot = load(name)
    reference = Scenario(robot=name).trajectory(robot)
    gains = {k: np.array(v) for k, v in rule_gains(controller, robot, reference, period).items()}
    env = envelope_by_hand(robot, reference)
    effort = robot.effort_limit
    # The loop the rules assume untold: one tick of delay, a 1 ms lag, a 100 Hz velocity filter.
    if controller == "vs-implicit":
        design = loop_design(True, 1, 1e-3 / period, math.exp(-2 * math.pi * 100 * period))
    elif controller == "vs-eq":  # the sign-flip bound is unstable on that loop: the loop's own design
        design = loop_design(False, 1, round(1e-3 / period, 6), round(math.exp(-2 * math.pi * 100 * period), 6))
    else:  # vs: 5 % a tick, T H^-1 K at the sign-flip bound
        design = LoopDesign(0.05, 1.0, 0.05)
    np.testing.assert_allclose(gains["k1"], design.surface_rate / period, rtol=1e-12)
    np.testing.assert_allclose(gains["k2"], 1.0)
    room = 0.9 * effort - env["g"]
    if controller in ("vs", "vs-implicit"):
        u0 = np.minimum(2.0 * env["tau_ff"] + 0.3 * env["g"] + env["friction"] + 0.05 * effort, room)
    else:
        u0 = np.minimum(0.3 * (env["tau_ff"] + env["g"]) + env["friction"] + 0.05 * effort, room)
    np.testing.assert_allclose(gains["switching_gain"], u0, rtol=1e-9)
    if controller == "vs-implicit":
        # The share rho of the one-tick correction: c T h u0 / (eps + c T h u0), c = k1 T + k2.
        wide = (gains["k1"] * period + 1.0) * period * env["h"] * u0
        np.testing.assert_allclose(wide / (gains["boundary_layer"] + wide), design.loop_gain, rtol=1e-9)
        return
    velocity_gain = gains["switching_gain"] * gains["k2"] / gains["boundary_layer"]
    # K_i proportional to 1 / h_i, scaled so that the worst T H^-1 K has spectral radius 1.
    np.testing.assert_allclose(velocity_gain * env["h"], (velocity_gain * env["h"])[0], rtol=1e-9)
    assert worst_radius(env["inverses"], velocity_gain, period) == pytest.approx(design.loop_gain, rel=1e-9)


def test_switching_gain_cap_binds_on_a_move_that_needs_more_than_the_room(scara):
    fast = LSPB([0.0, 0.0], [2.0, 1.5], 3.0, 40.0)
    gains = rule_gains("vs", scara, fast, 1e-3)
    env = envelope_by_hand(scara, fast)
    wanted = 2.0 * env["tau_ff"] + 0.3 * env["g"] + 0.05 * scara.effort_limit
    room = 0.9 * scara.effort_limit - env["g"]
    assert np.all(wanted > room)  # this move asks for more than the effort leaves
    np.testing.assert_allclose(gains["switching_gain"], room, rtol=1e-12)


@pytest.mark.parametrize("controller", ["pd", "pdg", "pid"])
@pytest.mark.parametrize("name", ["scara", "xarm7"])
def test_classical_rule_by_hand(load, name, controller):
    robot = load(name)
    reference = Scenario(robot=name).trajectory(robot)
    gains = {k: np.array(v) for k, v in rule_gains(controller, robot, reference, 1e-3).items()}
    env = envelope_by_hand(robot, reference)
    omega = DEFAULT_BANDWIDTH
    kp, kd = env["m"] * omega**2, 2 * env["m"] * omega
    scale = min(1.0, 1.0 / worst_radius(env["inverses"], kd, 1e-3))
    np.testing.assert_allclose(gains["kp"], scale * kp, rtol=1e-9)
    np.testing.assert_allclose(gains["kd"], scale * kd, rtol=1e-9)
    if controller == "pid":
        np.testing.assert_allclose(gains["ki"], 0.1 * scale * kp * omega, rtol=1e-9)
    if name == "xarm7":
        assert scale < 1.0  # the sampled-data bound binds on this coupled arm


def test_computed_torque_rule(scara):
    gains = rule_gains("ct", scara, Scenario().trajectory(scara), 1e-3)
    assert gains == {"kp": [DEFAULT_BANDWIDTH**2] * 2, "kd": [2 * DEFAULT_BANDWIDTH] * 2}


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_every_registered_controller_has_a_rule_giving_its_declared_gains(scara, name):
    gains = rule_gains(name, scara, Scenario().trajectory(scara), 1e-3)
    assert set(gains) <= set(CONTROLLERS[name].gain_names())
    CONTROLLERS[name](scara, **gains)  # and the controller accepts them


def test_unknown_controller_lists_the_registry(scara):
    with pytest.raises(InvalidArgument, match="no gain rule for controller 'smc'; known: vs, vs-implicit, vs-eq, sta"):
        rule_gains("smc", scara, Scenario().trajectory(scara), 1e-3)


def test_a_switching_gain_that_cannot_cover_the_model_error_is_said_before_the_run(tmp_path):
    urdf = tmp_path / "tight.urdf"
    urdf.write_text(
        """<robot name="tight"><link name="base"/>
        <link name="arm"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>
        <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
        <joint name="shoulder" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 1 0"/>
        <limit lower="-1" upper="1" effort="7" velocity="1"/></joint></robot>"""
    )
    # Gravity takes 4.9 of the 0.9 * 7 = 6.3 N m of room; a 30 % error on it alone needs 1.47.
    simulation = Scenario(robot=str(urdf), controller="vs").build()
    robot, reference = simulation.controller.robot, simulation.reference
    (line,) = [w for w in simulation.warnings if "switching gain" in w]
    cover = switching_coverage("vs", robot, reference, 1.395).unpredicted  # the ideal plant: no friction
    assert line.startswith(f"joint shoulder: switching gain 1.395 is below the {cover[0]:.4g}")
    assert cover[0] == pytest.approx(1.6, abs=0.05) and line.endswith("30% model error")
    # A plant with friction adds its breakaway and viscous drag to what u0 must cover.
    realistic = Scenario(robot=str(urdf), controller="vs", plant={"preset": "realistic"}).build()
    (line,) = [w for w in realistic.warnings if "switching gain" in w]
    assert line.endswith("30% model error and the plant's friction")
    assert float(line.split("below the ")[1].split()[0]) > cover[0] + 0.045 * 7
    assert not [
        w for w in Scenario(robot=str(urdf), controller="vs", model_error=0.1).build().warnings if "switching" in w
    ]


@pytest.mark.parametrize("name", ["scara", "ur5"])
def test_super_twisting_rule_by_hand(load, name):
    """L = ((1 + d) rate of a_d + H^-1 C v, + d rate of H^-1 G) over 20 ms; alpha = 1.5 sqrt(L), beta = 1.1 L."""
    robot = load(name)
    reference = Scenario(robot=name).trajectory(robot)
    gains = rule_gains("sta", robot, reference, 1e-3)
    window = 0.02
    times = np.arange(0.0, reference.duration + window, window / 4)
    motion, gravity, mobility, speed = [], [], [], []
    for t in times:
        desired = reference.sample(t)
        q = robot.configuration(desired.q)
        inverse = np.linalg.inv(robot.mass_matrix(q))
        g = robot.gravity(q)
        motion.append(desired.a + inverse @ (robot.bias(q, desired.v) - g))
        gravity.append(inverse @ g)
        mobility.append(inverse)
        speed.append(np.abs(desired.v))
    motion, gravity = np.array(motion), np.array(gravity)
    rate = lambda x: np.abs(x[4:] - x[:-4]).max(axis=0)  # noqa: E731
    # The friction allowance (breakaway 4.5 %, viscous 2 % per rad/s of the effort) through the worst (H^-1)_ii.
    allowance = robot.effort_limit * (0.045 + 0.02 * np.max(speed, axis=0))
    friction = allowance * np.max([np.diag(inverse) for inverse in mobility], axis=0)
    bound = np.maximum((1.3 * rate(motion) + 0.3 * rate(gravity) + friction) / window, 1.0)
    np.testing.assert_allclose(gains["alpha"], 1.5 * np.sqrt(bound), rtol=1e-9)
    np.testing.assert_allclose(gains["beta"], 1.1 * bound, rtol=1e-9)
    assert gains["k1"] == [50.0] * robot.nv and gains["k2"] == [1.0] * robot.nv


def pendulum_urdf(path, *, mass: float, inertia: float, effort: float):
    """One link 0.5 m out on a horizontal shoulder axis (gravity m g 0.5 at q = 0), written to ``path``."""
    path.write_text(
        f"""<robot name="{path.stem}"><link name="base"/>
        <link name="arm"><inertial><origin xyz="0.5 0 0"/><mass value="{mass}"/>
        <inertia ixx="{inertia}" iyy="{inertia}" izz="{inertia}" ixy="0" ixz="0" iyz="0"/></inertial></link>
        <joint name="shoulder" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 1 0"/>
        <limit lower="-1" upper="1" effort="{effort}" velocity="1"/></joint></robot>"""
    )
    return path


@pytest.mark.parametrize("controller", ["sta", "pd", "ct", "vs-eq"])
def test_gravity_room_is_checked_for_every_law(tmp_path, controller):
    urdf = pendulum_urdf(tmp_path / "weak.urdf", mass=10, inertia=0.1, effort=5)
    with pytest.raises(IncompleteModel, match=r"\['shoulder'\] cannot hold the arm against gravity"):
        Scenario(robot=str(urdf), controller=controller).build()


@pytest.mark.parametrize("controller", ["vs", "vs-eq", "vs-implicit", "sta"])
def test_the_stated_tolerance_is_the_laws_layer_bound_by_hand(load, controller):
    """vs, vs-eq: eps / k1; vs-implicit: its implicit layer (eps + (k1 T + k2) T h u0) / k1; sta: vs-eq's; >= 0.01."""
    from scara_pin.tuning import tracking_tolerance

    robot = load("ur5")
    period = 2e-3
    reference = Scenario(robot="ur5").trajectory(robot)
    own = rule_gains(controller, robot, reference, period)
    ideal = {"delay_ticks": 0, "actuator_lag": 0.0, "velocity_cutoff": None}  # sta: vs-eq's sign-flip layer
    gains = rule_gains("vs-eq", robot, reference, period, **ideal) if controller == "sta" else own
    k1, k2 = np.array(gains["k1"]), np.array(gains["k2"])
    width = np.array(gains["boundary_layer"])
    if controller == "vs-implicit":
        width = width + (k1 * period + k2) * period * envelope_by_hand(robot, reference)["h"] * np.array(
            gains["switching_gain"]
        )
    expected = np.maximum(width / k1, 0.01)
    assert np.any(width / k1 > 0.01) and np.any(width / k1 < 0.01)  # both branches of the floor are used
    np.testing.assert_allclose(tracking_tolerance(controller, robot, reference, own, period), expected, rtol=1e-9)


@pytest.mark.parametrize("controller", ["sta", "pd", "vs-eq"])
def test_a_motor_that_cannot_also_drive_through_the_plants_friction_is_named_before_the_run(tmp_path, controller):
    """Gravity 1 kg x 9.81 x 0.5 m = 4.9 N m fits 90 % of 5.7 N m (5.13); with the realistic friction it does not."""
    urdf = pendulum_urdf(tmp_path / "tight.urdf", mass=1, inertia=0.01, effort=5.7)
    realistic = Scenario(robot=str(urdf), controller=controller, plant={"preset": "realistic"}).build()
    (line,) = [w for w in realistic.warnings if "the motor cannot give" in w]
    assert line.startswith("joint shoulder: the motor cannot give the ") and "of its effort limit 5.7" in line
    drag = float(line.split("plus the ")[1].split()[0])
    assert drag >= 0.045 * 5.7  # at least the breakaway
    ideal = Scenario(robot=str(urdf), controller=controller).build()
    assert not [w for w in ideal.warnings if "the motor cannot give" in w]  # no friction, nothing to say


# ------------------------------------------------------------ the sampled loop the layer is sized for
def stepped_growth(surface_rate, gain, lag, keep, ticks=400, substeps=200):
    """Growth a tick of the explicit law's loop (one tick of delay), integrated by small Euler steps."""
    rng = np.random.default_rng(3)
    q, v, torque, estimate, last, in_flight = rng.normal(size=6)
    norms = []
    for _ in range(ticks):
        estimate = keep * estimate + (1 - keep) * (q - last)
        last = q
        command = -gain * (surface_rate * q + estimate)
        acting, in_flight = in_flight, command
        for _ in range(substeps):  # T = 1, H = 1: q' = v, v' = torque, lag * torque' = acting - torque
            h = 1.0 / substeps
            q, v, torque = q + h * v, v + h * torque, torque + h * (acting - torque) / lag
        norms.append(np.linalg.norm([q, v, torque, estimate, last, in_flight]))
    return (norms[-1] / norms[ticks // 2]) ** (1.0 / (ticks - 1 - ticks // 2))


@pytest.mark.parametrize("surface_rate, gain", [(0.05, 0.536), (0.2, 0.4)])
def test_loop_radius_is_the_growth_of_the_loop_stepped_by_hand(surface_rate, gain):
    keep = math.exp(-2 * math.pi * 0.1)  # 100 Hz at 1 ms
    radius = loop_radius(False, surface_rate, gain, 1, 1.0, keep)
    assert radius > 1.0  # unstable: the growth is measurable
    assert stepped_growth(surface_rate, gain, 1.0, keep) == pytest.approx(radius, rel=5e-3)


@pytest.mark.parametrize("period", [1e-3, 2e-3])
def test_vs_eq_keeps_the_sign_flip_layer_only_where_the_loop_it_is_told_keeps_it_stable(load, period):
    """Ideal loop: 5 % a tick and T H^-1 K = 1 (stable, radius 0.95); a tick of delay, a lag, a filter: unstable
    there (the loop stepped by hand grows), so the stiffest layer stable within the margin."""
    robot = load("ur5")
    reference = Scenario(robot="ur5").trajectory(robot)
    envelope = dynamics_envelope(robot, reference)
    ideal = rule_gains("vs-eq", robot, reference, period, delay_ticks=0, actuator_lag=0.0, velocity_cutoff=None)
    np.testing.assert_allclose(ideal["k1"], 0.05 / period, rtol=1e-12)
    keep = math.exp(-2 * math.pi * 0.1)  # 100 Hz at 1 ms: the same pole in ticks at both periods
    assert stepped_growth(0.05, 1.0, 1.0, keep) > 1.0  # the sign-flip layer on the realistic loop
    loop = {"delay_ticks": 1, "actuator_lag": period, "velocity_cutoff": 0.1 / period}
    told = {k: np.array(v) for k, v in rule_gains("vs-eq", robot, reference, period, **loop).items()}
    design = loop_design(False, 1, 1.0, round(keep, 6))
    assert design.loop_gain < 0.5 and stepped_growth(design.surface_rate, design.loop_gain, 1.0, keep) < 1.0
    np.testing.assert_allclose(told["k1"], design.surface_rate / period, rtol=1e-12)
    velocity_gain = told["switching_gain"] * told["k2"] / told["boundary_layer"]
    assert sampled_loop_gain(envelope, velocity_gain, period) == pytest.approx(design.loop_gain, rel=1e-9)
    np.testing.assert_allclose(told["switching_gain"], ideal["switching_gain"])  # u0: what the model mispredicts
    vs = rule_gains("vs", robot, reference, period, **loop)
    np.testing.assert_allclose(vs["k1"], 0.05 / period, rtol=1e-12)  # vs keeps the sign-flip rule on every loop


def test_each_lag_the_loop_is_told_softens_the_layer_it_allows():
    keep = math.exp(-2 * math.pi * 0.1)
    for implicit in (True, False):
        stiffness = [loop_design(implicit, *loop).stiffness for loop in [(0, 0, 0), (1, 0, 0), (1, 1, 0), (1, 1, keep)]]
        assert all(a > b for a, b in itertools.pairwise(stiffness)), stiffness
        design = loop_design(implicit, 1, 1.0, keep)
        for ratio in (1 / LOOP_MARGIN, 1.0, LOOP_MARGIN):  # stable over the margin, and at its edge
            assert loop_radius(implicit, design.surface_rate, design.loop_gain, 1, 1.0, keep, ratio) < 1.0
        edge = loop_radius(implicit, design.surface_rate, 1.05 * design.loop_gain, 1, 1.0, keep, 1 / LOOP_MARGIN)
        assert edge > 1.0 or design.loop_gain == 1.0


@pytest.mark.parametrize("period", [1e-3, 2e-3])
def test_vs_implicit_stiffness_is_the_design_times_inertia_over_period_squared(load, period):
    robot = load("ur5")
    reference = Scenario(robot="ur5").trajectory(robot)
    # Told the same loop in ticks at both periods: a tick of delay, a lag of a tick, the same filter pole.
    loop = {"delay_ticks": 1, "actuator_lag": period, "velocity_cutoff": 0.1 / period}
    gains = rule_gains("vs-implicit", robot, reference, period, **loop)
    mobility = dynamics_envelope(robot, reference).mobility
    stiffness = layer_stiffness("vs-implicit", gains, mobility, period)
    design = loop_design(True, 1, 1.0, round(math.exp(-2 * math.pi * 0.1), 6))
    # S_i = s / (T^2 h_i): the joint's lightest inertia 1 / h_i over the period squared.
    np.testing.assert_allclose(stiffness * period**2 * mobility, design.stiffness, rtol=1e-9)
    assert len(set(np.round(stiffness * mobility, 6))) == 1  # one design, scaled by each joint's inertia


def test_friction_limit_is_what_a_realistic_run_of_a_light_arm_shows():
    # The layer alone (no friction integral): the spring the loop allows against the friction.
    layer = {"integral_rate": 0.0}
    simulation = Scenario(robot="so101", controller="vs-implicit", plant={"preset": "realistic"}, gains=layer).build()
    result = simulation.run()
    error = tracking_metrics(result).max_abs_position_error
    robot, reference = simulation.controller.robot, simulation.reference
    parameters = simulation.controller.parameters()
    limit = friction_limit("vs-implicit", robot, reference, parameters, 1e-3)
    bound = limit.error > 0.05  # the joints friction holds off: the wrists
    assert [robot.joint_names[i] for i in np.flatnonzero(bound)] == ["wrist_flex", "wrist_roll"]
    ratio = error[bound] / limit.error[bound]
    assert np.all((0.5 < ratio) & (ratio < 2.0)), ratio  # the number the warning gives, within 2x
    findings = friction_findings("vs-implicit", robot, reference, parameters, 1e-3)
    assert len(findings) == 2 and "wrist_roll" in findings[1] and f"{limit.error[4]:.2g} behind" in findings[1]
    np.testing.assert_allclose(limit.stiffness, parameters["switching_gain"] / layer_bound_of(simulation))
    assert np.all(error < np.array(simulation.metadata["tracking_tolerance"]))  # the promise holds too


def layer_bound_of(simulation):
    from scara_pin.tuning import layer_bound

    c = simulation.controller
    return layer_bound("vs-implicit", c.robot, simulation.reference, c.parameters(), 1e-3)


@pytest.mark.parametrize("controller", ["vs-implicit", "vs"])
def test_the_scenarios_warning_gives_the_error_friction_holds_a_light_joint_at(controller):
    realistic, gains = {"preset": "realistic"}, {"integral_rate": 0.0}  # the layer alone
    simulation = Scenario(robot="so101", controller=controller, plant=realistic, gains=gains).build()
    findings = [w for w in simulation.warnings if "expect it up to" in w]
    assert [w.split(":")[0] for w in findings] == ["joint wrist_flex", "joint wrist_roll"]
    error = tracking_metrics(simulation.run()).max_abs_position_error
    for finding, joint in zip(findings, (3, 4), strict=True):
        expected = float(finding.split("expect it up to ")[1].split()[0])
        assert 0.5 < error[joint] / expected < 2.0, (finding, error[joint])
    ideal = Scenario(robot="so101", controller=controller, gains=gains).build()
    assert not [w for w in ideal.warnings if "expect it up to" in w]  # no friction on it, nothing to beat


def test_with_its_friction_integral_vs_implicit_expects_and_shows_a_light_wrist_on_track():
    simulation = Scenario(robot="so101", controller="vs-implicit", plant={"preset": "realistic"}).build()
    assert not [w for w in simulation.warnings if "expect it up to" in w]
    robot, reference, parameters = simulation.controller.robot, simulation.reference, simulation.controller.parameters()
    limit = friction_limit("vs-implicit", robot, reference, parameters, 1e-3)
    envelope = dynamics_envelope(robot, reference)
    friction = friction_allowance(robot.working_limits().effort, envelope.peak_velocity)
    rate = np.array(parameters["integral_rate"])
    # The rule: R = F / 50 ms and B = F on the joints the layer alone leaves more than 0.01 rad off, else none.
    spring = friction / layer_stiffness("vs-implicit", parameters, envelope.mobility, 1e-3)  # the layer alone
    held = spring > 0.01
    assert held.tolist() == [False, False, True, True, True]  # elbow flex and the wrists
    np.testing.assert_allclose(rate, np.where(held, friction / 0.05, 0.0))
    np.testing.assert_allclose(parameters["integral_bound"], np.where(held, friction, 0.0))
    # Its stick-slip by hand: the 5 mrad deadband, the reference's peak acceleration (5 rad/s^2) for the
    # F / R = 50 ms the integral takes to break the joint free, then the 0.75 rad/s lurch while it unwinds
    # the drop from breakaway (4.5 % of 10 N m) to dry friction (3 %), out and back (at R: the 4 R release
    # lets the joint stick again sooner and slip more often, so the estimate keeps R, measured 1.4x below).
    slip = 2 * 0.75 * (0.015 * 10.0) / rate[held]
    stick_slip = 0.005 + 0.5 * 5.0 * 0.05**2 + slip
    np.testing.assert_allclose(limit.error[held], np.minimum(spring[held], stick_slip), rtol=1e-6)
    assert spring[2] < stick_slip[0] and spring[4] > stick_slip[2]  # the elbow's spring is the lesser, the wrist's not
    error = tracking_metrics(simulation.run()).max_abs_position_error
    assert np.all(error < 0.05) and np.all(error[held] < 2 * limit.error[held]), (error, limit.error)
    assert 0.5 < error[4] / limit.error[4] < 2.0  # the wrist roll, which the layer alone left 0.6 rad off


def test_the_scenario_sizes_the_gains_for_the_loop_its_plant_is(load):
    robot = load("ur5")
    reference = Scenario(robot="ur5").trajectory(robot)
    for plant, loop in [({}, (0, 0.0, None)), ({"preset": "realistic"}, (1, 1e-3, 100.0))]:
        scenario = Scenario(robot="ur5", controller="vs-implicit", plant=plant)
        built = scenario.build().controller.parameters()
        told = default_gains(
            "vs-implicit", robot, reference, 1e-3, delay_ticks=loop[0], actuator_lag=loop[1], velocity_cutoff=loop[2]
        )
        np.testing.assert_allclose(built["k1"], told["k1"])
        np.testing.assert_allclose(built["boundary_layer"], told["boundary_layer"])
    lagged = Scenario(robot="ur5", controller="vs-implicit", plant={"actuator_lag": [0, 0, 0, 0, 0, 2e-3]})
    stiffer = Scenario(robot="ur5", controller="vs-implicit", plant={"actuator_lag": 1e-3})
    # The largest lag of any joint sizes them all: 2 ms gives a softer layer than 1 ms.
    assert lagged.build().controller.parameters()["k1"][0] < stiffer.build().controller.parameters()["k1"][0]


def test_a_controller_for_another_arm_than_the_scenarios_plant_keeps_the_loop_the_rules_assume(load):
    """ros-controller and a loop on another driver: no simulated plant to size the gains for."""
    from scara_pin.loop import SimulatedDriver

    robot = load("ur5")
    scenario = Scenario(robot="ur5", controller="vs-implicit")  # the ideal plant: an ideal loop in simulation
    reference = scenario.trajectory(robot)
    assumed = default_gains("vs-implicit", robot, reference, 1e-3)  # the realistic preset's loop
    np.testing.assert_allclose(scenario.build_controller(robot, reference).parameters()["k1"], assumed["k1"])
    simulated = scenario.build(robot)
    start = simulated.plant.coordinates(simulated.initial_q)
    driver = SimulatedDriver(simulated.effects, control_period=1e-3, initial_position=start)
    on_driver = scenario.build_loop(driver=driver, robot=robot)
    np.testing.assert_allclose(on_driver.controller.parameters()["k1"], assumed["k1"])
    np.testing.assert_allclose(scenario.build_loop(robot=robot).controller.parameters()["k1"], 1.0 / 1e-3)


def test_no_friction_integral_where_breaking_free_would_pass_the_velocity_limit():
    """Kinova's wrists (0.84 rad/s): breaking free lurches 0.75 rad/s past the move, a velocity trip."""
    from scara_pin.plant import realistic_rule
    from scara_pin.tuning import FRICTION_COULOMB_SHARE, stick_slip_lurch

    scenario = Scenario(robot="kinova", controller="vs-implicit", plant={"preset": "realistic"})
    loop = scenario.build_loop()
    robot, gains = loop.controller.robot, loop.controller.parameters()
    coulomb = np.asarray(realistic_rule(robot).friction["coulomb"]) / robot.working_limits().effort
    np.testing.assert_allclose(coulomb, FRICTION_COULOMB_SHARE)  # the preset's dry friction
    assert stick_slip_lurch() == pytest.approx((0.045 - 0.03) / 0.02)
    envelope = dynamics_envelope(robot, loop.reference)
    no_room = envelope.peak_velocity + stick_slip_lurch() >= robot.working_limits().velocity
    assert no_room[[3, 5]].all() and np.all(np.array(gains["integral_rate"])[no_room] == 0.0)
    assert not loop.run().trips  # held behind by friction instead (the scenario's warning says how far)
