"""Identification against independent truth: RNEA, the SCARA's closed form, a second estimator, a known load."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from scara_pin.errors import (
    InvalidArgument,
    InvalidLog,
    InvalidModelFile,
    InvalidReference,
    MissingDependency,
    NotIdentifiable,
)
from scara_pin.identification import (
    ArmModel,
    FourierExcitation,
    Friction,
    MotionLog,
    ZeroPhaseFilter,
    apply_model,
    base_parameters,
    design_excitation,
    estimate_model,
    estimate_payload,
    load_model,
    parameter_vector,
    pseudo_inertia,
    record_move,
    regressor,
    rest_projection,
    save_model,
)
from scara_pin.identification import estimate as estimate_module
from scara_pin.identification.estimate import base_system, full_system, prepare

# Per-joint friction of the identified form, different on each joint (not 1, not equal).
FRICTION = Friction(np.array([6.5, 3.1]), np.array([9.9, 4.7]), np.array([0.8, -0.35]))
ARMATURE = np.array([0.07, 0.045])


@pytest.fixture(scope="module")
def excitation(scara):
    return design_excitation(scara, base_frequency=0.25, max_evaluations=150, seed=4).trajectory


@pytest.fixture(scope="module")
def truth(scara):
    """A SCARA that is not the URDF's: heavier links, armature, a load at the tool."""
    return scara.with_payload(1.5, (0.02, -0.01, 0.03), (0.002, 0.003, 0.004)).with_armature(ARMATURE)


def exact_log(robot, trajectory, friction: Friction, rate: float = 500.0) -> tuple[MotionLog, tuple]:
    """Signals of the move taken from the trajectory itself, torque by RNEA (armature included) plus friction."""
    t = np.arange(0.0, trajectory.duration, 1.0 / rate)
    ref = trajectory.sample_many(t)
    model, data = robot.model, robot.model.createData()
    torque = np.array(
        [pin.rnea(model, data, robot.configuration(q), v, a) for q, v, a in zip(ref.q, ref.v, ref.a, strict=True)]
    )
    torque += friction.torque(ref.v)  # Pinocchio 3's RNEA adds the armature (robot.model.armature * a) itself
    return MotionLog(t, ref.q, torque, torque), (ref.q, ref.v, ref.a)


def exact_data(robot, log, states):
    """IdentificationData from exact states (no filtering), equations where the joint moves."""
    q, v, a = states
    return estimate_module.IdentificationData(log.t, q, v, a, log.torque, np.abs(v) >= 0.1, ZeroPhaseFilter())


# ----------------------------------------------------------------------------------- regressor
def test_regressor_times_parameters_is_rnea_plus_armature_and_friction(truth, rng):
    q, v, a = rng.uniform(-1.5, 1.5, (3, 20, 2))
    torque = regressor(truth, q, v, a) @ parameter_vector(truth, FRICTION)
    model, data = truth.model, truth.model.createData()
    expected = np.array([pin.rnea(model, data, qi, vi, ai) for qi, vi, ai in zip(q, v, a, strict=True)])
    expected += FRICTION.torque(v)  # Pinocchio 3's RNEA adds the model's armature itself
    np.testing.assert_allclose(torque, expected, rtol=1e-12, atol=1e-10)


def test_scara_base_parameters_are_the_closed_form_groups(scara):
    """The planar two-link arm's groups: ZZ1 + l1^2 m2 + Ia1, ZZ2, l1 MX2, l1 MY2, Ia2, and friction."""
    base = base_parameters(scara)
    names = base.names
    assert base.size == 11
    l1 = 0.25  # Table A1
    index = {name: i for i, name in enumerate(names)}
    groups = np.zeros((5, len(names)))
    groups[0, [index["Izz[joint1]"], index["m[joint2]"], index["armature[joint1]"]]] = (1.0, l1**2, 1.0)
    groups[1, index["Izz[joint2]"]] = 1.0
    groups[2, index["mx[joint2]"]] = 1.0
    groups[3, index["my[joint2]"]] = 1.0
    groups[4, index["armature[joint2]"]] = 1.0
    inertial = base.matrix()[:5]  # the friction rows are the six unit vectors after them
    # The same span: stacking the closed-form groups on the base map adds no rank.
    assert np.linalg.matrix_rank(inertial) == 5
    assert np.linalg.matrix_rank(np.vstack([inertial, groups]), tol=1e-9) == 5
    assert [names[i] for i in base.independent[5:]] == [
        f"{k}[joint{j}]" for k in ("viscous", "coulomb", "offset") for j in (1, 2)
    ]


def test_base_parameters_reproduce_the_full_torque(load, rng):
    ur5 = load("ur5")
    base = base_parameters(ur5)
    theta = parameter_vector(ur5) + rng.uniform(0.0, 0.1, len(base.names))
    q, v, a = rng.uniform(-1.0, 1.0, (3, 10, ur5.nv))
    full = regressor(ur5, q, v, a)
    np.testing.assert_allclose(base.columns(full) @ base.from_full(theta), full @ theta, atol=1e-10)


# --------------------------------------------------------------------------------- excitation
def test_fourier_excitation_starts_and_ends_at_rest_and_differentiates(scara, rng):
    sine, cosine = rest_projection(rng.standard_normal((2, 4)), rng.standard_normal((2, 4)))
    move = FourierExcitation([0.1, -0.2], 0.1 * sine, 0.1 * cosine, 0.5, periods=2, robot=scara)
    for t in (0.0, move.duration / 2, move.duration - 1e-12, move.duration + 1.0):
        ref = move.sample(t)
        np.testing.assert_allclose(ref.q, [0.1, -0.2], atol=1e-9)
        np.testing.assert_allclose(ref.v, 0.0, atol=1e-9)
    t = np.linspace(0.3, 1.7, 15)
    h = 1e-6
    ahead, behind, now = move.sample_many(t + h), move.sample_many(t - h), move.sample_many(t)
    np.testing.assert_allclose((ahead.q - behind.q) / (2 * h), now.v, atol=1e-7)
    np.testing.assert_allclose((ahead.v - behind.v) / (2 * h), now.a, atol=1e-6)


def test_fourier_excitation_refuses_coefficients_not_at_rest(scara):
    with pytest.raises(InvalidReference, match="does not start at rest"):
        FourierExcitation([0.0, 0.0], [[0.1, 0.0], [0.0, 0.0]], np.zeros((2, 2)), 0.5)


def test_design_lowers_the_condition_number_inside_the_limits(scara):
    design = design_excitation(scara, base_frequency=0.25, max_evaluations=150, seed=4)
    assert design.condition_after < design.condition_before
    move = design.trajectory
    ref = move.sample_many(np.linspace(0.0, move.duration, 2001))
    assert np.all(ref.q <= scara.position_upper) and np.all(ref.q >= scara.position_lower)
    assert np.all(np.abs(ref.v) <= 0.8 * scara.velocity_limit * (1 + 1e-9))
    assert np.all(design.peak_effort_share <= 0.5)


# ---------------------------------------------------------------------------------- estimation
def test_exact_signals_give_the_parameters_to_1e6(scara, truth, excitation):
    log, states = exact_log(truth, excitation, FRICTION)
    base = base_parameters(scara)
    matrix, torque, joint = base_system(base, scara, exact_data(scara, log, states))
    fit = estimate_module.least_squares(matrix, torque, joint, scara.nv)
    expected = base.from_full(parameter_vector(truth, FRICTION))
    np.testing.assert_allclose(fit.values, expected, rtol=1e-6, atol=1e-9 * np.abs(expected).max())


def test_a_second_estimator_on_rnea_built_columns_agrees(scara, truth, excitation):
    """scipy's minimum-norm lstsq on columns made by RNEA differences, mapped to base parameters."""
    import scipy.linalg

    log, states = exact_log(truth, excitation, FRICTION)
    q, v, a = (s[::5] for s in states)
    tau = log.torque[::5]
    model = scara.model.copy()
    data = model.createData()
    nominal = np.concatenate([model.inertias[i].toDynamicParameters() for i in (1, 2)])

    def rnea_with(parameters):
        for body in (0, 1):
            model.inertias[body + 1] = pin.Inertia.FromDynamicParameters(parameters[10 * body : 10 * body + 10])
        return np.array([pin.rnea(model, data, qi, vi, ai) for qi, vi, ai in zip(q, v, a, strict=True)])

    reference = rnea_with(nominal)
    columns = [rnea_with(nominal + np.eye(20)[p]) - reference for p in range(20)]  # RNEA is linear: exact
    joint_columns = [x[:, j][:, None] * np.eye(2)[j] for x in (a, v, np.sign(v), np.ones_like(v)) for j in range(2)]
    stacked = np.stack(columns + joint_columns, axis=-1).reshape(-1, 28)
    theta, *_ = scipy.linalg.lstsq(stacked, tau.reshape(-1))
    base = base_parameters(scara)
    np.testing.assert_allclose(
        base.from_full(theta), base.from_full(parameter_vector(truth, FRICTION)), rtol=1e-6, atol=1e-8
    )


def test_the_consistent_estimate_on_exact_data_is_the_least_squares_one_for_every_parameter(load):
    """UR5 with a load and rotors, exact signals: both estimators give every base parameter, the
    smallest included (a wrist's products of inertia are 1e-5 of the largest parameter). At
    Clarabel's default tolerances the consistent solve stopped early there (on the Panda 10 of 48
    base parameters 1-5 % off)."""
    ur5 = load("ur5")
    truth_arm = ur5.with_payload(3.0, (0.01, -0.02, 0.04), (4e-3, 5e-3, 3e-3)).with_armature(np.full(6, 0.02))
    friction = Friction(np.linspace(2.0, 0.5, 6), np.linspace(4.0, 0.8, 6), np.zeros(6))
    move = design_excitation(ur5, max_evaluations=30, seed=2).trajectory
    log, states = exact_log(truth_arm, move, friction, rate=100.0)
    data = exact_data(ur5, log, states)
    base = base_parameters(ur5)
    full, torque, joint = full_system(ur5, data)
    consistent = base.from_full(
        estimate_module.consistent_estimate(ur5, full, torque, joint, parameter_vector(ur5, Friction.zero(6)))
    )
    expected = base.from_full(parameter_vector(truth_arm, friction))
    # measured 7.6e-7 of the largest; the old regularisation 2.6e-4, the default tolerances 2e-5
    np.testing.assert_allclose(consistent, expected, rtol=1e-3, atol=2e-6 * np.abs(expected).max())


def test_filtered_simulated_log_and_weighted_fit_are_close_and_consistent(scara, truth, excitation):
    ideal_friction = Friction(FRICTION.viscous, FRICTION.coulomb, np.zeros(2))
    from scara_pin.plant import JointFriction, Plant

    plant = Plant(truth, friction=JointFriction(truth, viscous=FRICTION.viscous, coulomb=FRICTION.coulomb))
    log = record_move(scara, plant, excitation)
    result = estimate_model(scara, log)
    expected = result.base.from_full(parameter_vector(truth, ideal_friction))
    # Filtering, differences and the friction projection's stick at the reversals: a few per mille.
    np.testing.assert_allclose(result.weighted.values, expected, rtol=0.02, atol=0.02)
    np.testing.assert_allclose(result.base_values, expected, rtol=0.02, atol=0.02)
    for body in range(2):
        assert np.linalg.eigvalsh(pseudo_inertia(result.consistent[10 * body : 10 * body + 10])).min() >= -1e-9
    assert np.all(result.consistent[20:26] >= -1e-9)  # armature, viscous, Coulomb
    assert np.all(result.weighted.std > 0)


def test_frictionless_simulated_log_gives_the_parameters_to_1e3(scara, truth, excitation):
    # The loop's log (the mean applied torque of the two periods around each sample, filtered
    # positions differentiated) on a plant with armature and no friction: the bookkeeping alone.
    # Exact but for the filter and differences (measured 1e-5 relative); the plant's viscous
    # friction is left out because its implicit step biases the apparent inertia by b h / 2.
    log = record_move(scara, truth, excitation)
    result = estimate_model(scara, log, consistent=False)
    expected = result.base.from_full(parameter_vector(truth, Friction.zero(2)))
    np.testing.assert_allclose(result.weighted.values, expected, rtol=1e-3, atol=1e-4)


def test_a_joint_that_did_not_move_names_what_cannot_be_identified(scara, truth, excitation):
    still = FourierExcitation(
        excitation.start, excitation.sine * [[1.0], [0.0]], excitation.cosine * [[1.0], [0.0]], 0.25
    )
    log, _ = exact_log(truth, still, FRICTION)
    with pytest.raises(NotIdentifiable, match=r"joint2"):
        estimate_model(scara, log, consistent=False)


def test_a_short_log_is_refused_as_truncated(scara, truth, excitation):
    log, _ = exact_log(truth, excitation, FRICTION)
    short = MotionLog(log.t[:300], log.position[:300], log.torque[:300], log.commanded[:300])
    with pytest.raises(InvalidLog, match="at least"):
        estimate_model(scara, short, consistent=False)
    truncated = MotionLog(log.t, log.position, log.torque[:-10], log.commanded)
    with pytest.raises(InvalidLog, match="torque has shape"):
        estimate_model(scara, truncated)


def test_a_log_with_nan_is_refused_naming_the_sample(scara, truth, excitation):
    log, _ = exact_log(truth, excitation, FRICTION)
    position = log.position.copy()
    position[123, 1] = math.nan
    with pytest.raises(InvalidLog, match=r"position is not finite at sample 123"):
        estimate_model(scara, log._replace(position=position))


def test_consistent_estimate_names_the_missing_extra(monkeypatch, scara, truth, excitation):
    def missing():
        raise MissingDependency("needs cvxpy: pip install scara_pin[identify]")

    monkeypatch.setattr(estimate_module, "_cvxpy", missing)
    log, _ = exact_log(truth, excitation, FRICTION)
    with pytest.raises(MissingDependency, match=r"pip install scara_pin\[identify\]"):
        estimate_model(scara, log)


def test_filter_describes_itself_and_refuses_a_cutoff_above_nyquist():
    assert "Butterworth order 4, cutoff 20 Hz" in ZeroPhaseFilter().describe()
    with pytest.raises(ValueError, match="Nyquist"):
        ZeroPhaseFilter(cutoff=600.0).apply(1e-3, np.zeros((100, 2)))


# ------------------------------------------------------------------------------------- payload
@pytest.mark.parametrize("mass", [0.5, 5.0])
def test_payload_mass_within_2_percent_and_center_within_5_mm(scara, mass):
    move = design_excitation(scara, base_frequency=0.5, max_evaluations=30, seed=9).trajectory
    center = np.array([0.035, -0.02, 0.0])
    plant = scara.with_payload(mass, center, (0.004, 0.002, 0.003))
    estimate = estimate_payload(scara, record_move(scara, plant, move))
    assert abs(estimate.load.mass - mass) <= 0.02 * mass
    # The planar arm feels no height: the centre's z is not identified and stays at the tool frame's origin.
    assert "mz" in estimate.not_identified
    assert np.linalg.norm(estimate.load.center - center) <= 5e-3


# ---------------------------------------------------------------------------------- model file
def test_model_file_round_trips_and_applies(tmp_path, scara, truth):
    model = ArmModel.of_robot(truth, FRICTION)
    path = save_model(model, tmp_path / "model.toml")
    loaded = load_model(path, scara)
    np.testing.assert_allclose(loaded.parameters(), model.parameters(), rtol=1e-15)
    applied = apply_model(scara, loaded)
    q = [0.3, -0.8]
    np.testing.assert_allclose(applied.mass_matrix(q), truth.mass_matrix(q), atol=1e-12)
    for applied_term, term in zip(applied.friction, FRICTION, strict=True):
        np.testing.assert_array_equal(applied_term, term)
    np.testing.assert_array_equal(applied.joint_damping, scara.joint_damping)  # the URDF's <dynamics> untouched
    # Kept through a mass scale, as any variant (the inertials scale, the friction and armature stay).
    scaled = applied.with_mass_scale(1.3)
    np.testing.assert_array_equal(scaled.friction.offset, FRICTION.offset)
    np.testing.assert_array_equal(scaled.armature, applied.armature)
    assert not np.allclose(scara.mass_matrix(q), truth.mass_matrix(q))  # the given robot is not changed


def test_model_file_for_another_arm_is_refused(tmp_path, scara, load):
    path = save_model(ArmModel.of_robot(load("ur5")), tmp_path / "ur5.toml")
    with pytest.raises(InvalidModelFile, match=r"for joints .* scara has \['joint1', 'joint2'\]"):
        load_model(path, scara)


@pytest.mark.parametrize(
    "edit, message",
    [
        (("mass = 11.4", "mass = -11.4"), "mass -11.4 kg is negative"),
        (("coulomb = [9.9, 4.7]", "coulomb = [9.9, -4.7]"), "friction coulomb must be >= 0"),
        (("robot = ", "robot = 1 #"), "robot must be"),
        (("[friction]", "[friction"), "not a TOML file"),
    ],
)
def test_non_physical_or_broken_model_file_is_one_clear_error(tmp_path, scara, edit, message):
    path = save_model(ArmModel.of_robot(scara, FRICTION), tmp_path / "model.toml")
    path.write_text(path.read_text().replace(*edit, 1))
    with pytest.raises(InvalidModelFile, match=message):
        load_model(path, scara)


def test_a_non_physical_model_is_not_written(tmp_path, scara):
    model = ArmModel.of_robot(scara, FRICTION._replace(viscous=np.array([-1.0, 2.0])))
    with pytest.raises(InvalidModelFile, match="viscous must be >= 0"):
        save_model(model, tmp_path / "bad.toml")
    assert list(tmp_path.iterdir()) == []


def test_prepare_keeps_the_equations_where_joints_move(scara, truth, excitation):
    log, _ = exact_log(truth, excitation, FRICTION)
    data = prepare(scara, log, decimation=2, guard=0.0)
    assert data.rows.any(axis=0).all()
    speed = np.abs(data.velocity)
    assert np.all(speed[data.rows] >= 0.1) and np.all(speed[~data.rows] < 0.1)
    full, _, _ = full_system(scara, data)
    assert full.shape[1] == 28


def test_prepare_drops_the_equations_within_the_guard_of_a_slow_sample(scara, truth, excitation):
    """Each kept equation is at least ``guard`` from the joint's slow samples; each dropped one within it."""
    log, _ = exact_log(truth, excitation, FRICTION)
    guard, decimation = 0.07, 2
    data = prepare(scara, log, decimation=decimation, guard=guard)
    moving = prepare(scara, log, decimation=decimation, guard=0.0).rows
    assert np.all(moving[data.rows]) and data.rows.sum() < 0.9 * moving.sum()
    step = decimation * (log.t[1] - log.t[0])  # the kept samples see the full-rate slow ones to within a step
    for j in range(scara.nv):
        slow_times = data.t[~moving[:, j]]
        distance = np.abs(data.t[:, None] - slow_times[None, :]).min(axis=1)
        assert np.all(distance[data.rows[:, j]] > guard - step)
        assert np.all(distance[~data.rows[:, j]] <= guard + step)


def test_a_guard_that_leaves_a_moving_joint_no_equation_is_named(scara, truth, excitation):
    log, _ = exact_log(truth, excitation, FRICTION)
    with pytest.raises(NotIdentifiable, match=r"\['joint1', 'joint2'\] lies within the 3 s guard.*slower excitation"):
        prepare(scara, log, guard=3.0)
    with pytest.raises(InvalidArgument, match="guard must be a finite number >= 0"):
        prepare(scara, log, guard=float("nan"))


@pytest.mark.parametrize(("cutoff", "order"), [(10.0, 4), (20.0, 4), (10.0, 8), (3.0, 2)])
def test_the_filter_reach_is_where_its_zero_phase_response_falls_to_a_percent(cutoff, order):
    """filtfilt's impulse response is the one-pass response's autocorrelation: computed that way instead."""
    import scipy.signal

    period = 1e-3
    b, a = scipy.signal.butter(order, cutoff * 2 * period)
    impulse = np.zeros(20000)
    impulse[0] = 1.0
    one_pass = scipy.signal.lfilter(b, a, impulse)
    autocorrelation = np.correlate(one_pass, one_pass, mode="full")[one_pass.size - 1 :]
    expected = np.flatnonzero(np.abs(autocorrelation) > 0.01 * autocorrelation[0]).max() * period
    assert ZeroPhaseFilter(cutoff=cutoff, order=order).reach(period) == pytest.approx(expected, abs=1.5 * period)


# ------------------------------------------------------------------- friction in the model term
@pytest.mark.parametrize("law", ["ct", "vs-eq"])
def test_a_model_law_feeds_the_model_friction_forward_at_the_desired_velocity(scara, law):
    from scara_pin.controllers import CONTROLLERS
    from scara_pin.robot import FEEDFORWARD_VELOCITY
    from scara_pin.trajectories import Reference

    gains = (
        {"kp": [400.0, 900.0], "kd": [40.0, 60.0]}
        if law == "ct"
        else {"k1": [30.0, 20.0], "k2": [1.0, 1.5], "switching_gain": [7.0, 3.0], "boundary_layer": [0.4, 0.2]}
    )
    believing = CONTROLLERS[law](scara.with_friction(FRICTION), **gains)
    plain = CONTROLLERS[law](scara, **gains)
    q, v = np.array([0.3, -0.8]), np.array([0.5, -0.2])
    # Joint 1 well past the ramp, joint 2 inside it (a quarter of the way): continuous through a reversal.
    desired_velocity = np.array([0.4, -0.25 * FEEDFORWARD_VELOCITY])
    ref = Reference(np.array([0.31, -0.79]), desired_velocity, np.array([1.0, -2.0]))
    expected = FRICTION.viscous * desired_velocity + FRICTION.coulomb * [1.0, -0.25] + FRICTION.offset
    np.testing.assert_allclose(believing.compute(0.0, q, v, ref) - plain.compute(0.0, q, v, ref), expected, rtol=1e-12)
    assert not scara.friction.active  # the URDF's model believes in none: the plain law adds nothing


def test_with_friction_refuses_negative_terms_and_seeds_from_the_urdf(scara, load):
    from scara_pin.errors import InvalidArgument

    with pytest.raises(InvalidArgument, match=r"friction coulomb must be >= 0 on every joint"):
        scara.with_friction(([1.0, 2.0], [1.0, -2.0], 0.0))
    xarm = load("xarm7")
    np.testing.assert_array_equal(xarm.with_friction("urdf").friction.viscous, xarm.joint_damping)
    assert not xarm.friction.active


@pytest.mark.parametrize("mass", [0.5, 5.0])
def test_ur5_payload_mass_within_2_percent_and_center_within_5_mm(load, mass):
    ur5 = load("ur5")
    move = design_excitation(ur5, base_frequency=0.5, max_evaluations=30, seed=9, acceleration_limit=4.0).trajectory
    center = np.array([0.02, -0.03, 0.04])
    plant = ur5.with_payload(mass, center, (0.004, 0.002, 0.003))
    # Stiff gains: the unknown load's weight must not open the light wrist's error past the tracking guard.
    estimate = estimate_payload(ur5, record_move(ur5, plant, move, kp=1e4, kd=200.0))
    assert estimate.not_identified == ()  # a 6-DOF arm feels every parameter of its load
    assert abs(estimate.load.mass - mass) <= 0.02 * mass
    assert np.linalg.norm(estimate.load.center - center) <= 5e-3


def test_vs_eq_with_the_plants_own_model_tracks_a_realistic_payload_plant_closer_than_with_the_urdfs(tmp_path, scara):
    """SCARA with a 2 kg payload, links 15-20 % off, armature, the realistic preset's loop, 0.4 s of the move.

    The controller's model is the plant's own rigid body and friction of the identified form (its dry
    friction; the Stribeck breakaway left out). With the dynamics cancelled the layer is the only feedback,
    and the sign-flip layer's loop is unstable at the model's inertia with a tick of delay and a lag: it
    chatters (TV(u) 7x) and tracks no closer than the URDF's model (0.8x); the loop's own design: 5.9x.
    """
    from scara_pin.metrics import tracking_metrics
    from scara_pin.scenario import Scenario

    payload = {"mass": 2.0, "center": [0.01, -0.02, 0.04], "inertia": [4e-3, 5e-3, 3e-3]}
    plant_table = {
        "preset": "realistic",
        "link_mass_scales": (1.15, 0.8, 1.2, 0.85),
        "payload": payload,
        "armature": (0.85, 0.17),
    }
    base = Scenario(robot="scara", controller="vs-eq", plant=plant_table, duration=0.4)
    plant = base.plant_spec(scara).build(scara)
    friction = plant.friction
    known = ArmModel.of_robot(plant.robot, Friction(friction.viscous, friction.coulomb, np.zeros(2)))
    path = save_model(known, tmp_path / "known.toml")
    runs = (base, base.with_controller("vs-eq", model=str(path)))
    nominal, with_model = (tracking_metrics(scenario.build().run()) for scenario in runs)
    ratio = nominal.max_abs_position_error.max() / with_model.max_abs_position_error.max()
    assert ratio >= 1.5, ratio
    # and no chattering bought for it: the torque's variation within twice the URDF model's run's
    assert with_model.torque_total_variation.sum() < 2.0 * nominal.torque_total_variation.sum()
