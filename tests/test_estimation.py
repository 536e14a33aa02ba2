"""Velocity estimators against independent truth: closed forms, theory's accuracy orders, batches, wraps."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import scipy.linalg

from scara_pin.errors import InvalidArgument, InvalidState
from scara_pin.estimation import (
    ESTIMATORS,
    ConstantAccelerationKalman,
    FilteredDifference,
    LevantDifferentiator,
    VelocityEstimator,
    acceleration_bound,
    estimate_quality,
    estimator_for,
)
from scara_pin.robot import wrap_angle


def run(estimator: VelocityEstimator, signal, dts) -> tuple[np.ndarray, np.ndarray]:
    """Sample times (after the start) and the estimates, started at rest at ``signal(0)``."""
    t, times, out = 0.0, [], []
    estimator.reset(signal(0.0))
    for dt in dts:
        t += dt
        times.append(t)
        out.append(estimator.update(signal(t), dt))
    return np.array(times), np.array(out)


def jittered(rng, count, period=1e-3, spread=0.5):
    """Sample periods that vary by +-spread of ``period``, as a real loop's do."""
    return period * (1.0 + spread * rng.uniform(-1.0, 1.0, count))


# ------------------------------------------------------------------------- filtered difference
def test_raw_difference_is_exact_on_a_line_at_any_dt(rng):
    slope = np.array([0.7, -1.9])
    _, v = run(FilteredDifference(2), lambda t: 0.3 + slope * t, jittered(rng, 500))
    np.testing.assert_allclose(v, np.broadcast_to(slope, v.shape), rtol=0, atol=1e-10)


def test_filtered_difference_on_a_line_is_the_filters_step_response(rng):
    """v_k = b (1 - prod a_i), a_i = exp(-2 pi fc dt_i): the first-order filter's exact step response."""
    slope, cutoff = np.array([0.7, -1.9]), 37.0
    dts = jittered(rng, 400)
    _, v = run(FilteredDifference(2, cutoff), lambda t: 0.3 + slope * t, dts)
    expected = slope * (1.0 - np.cumprod(np.exp(-2 * np.pi * cutoff * dts)))[:, None]
    np.testing.assert_allclose(v, expected, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("cutoff", [100.0, 30.0])
def test_filtered_difference_frequency_response_is_its_closed_form(cutoff):
    """(1 - a)(1 - z^-1) / (T (1 - a z^-1)) at z = e^(j w T), measured by a least-squares fit of the output."""
    period, frequency = 1e-3, np.array([3.0, 80.0])  # one frequency per joint
    omega = 2 * np.pi * frequency
    ticks = 6000
    _, v = run(FilteredDifference(2, cutoff), lambda t: np.sin(omega * t), [period] * ticks)
    k = np.arange(1, ticks + 1)[3000:]
    a = math.exp(-2 * np.pi * cutoff * period)
    for j in range(2):
        basis = np.column_stack([np.sin(omega[j] * k * period), np.cos(omega[j] * k * period)])
        (c_sin, c_cos), *_ = np.linalg.lstsq(basis, v[3000:, j], rcond=None)
        z = np.exp(1j * omega[j] * period)
        expected = (1 - a) * (1 - 1 / z) / (period * (1 - a / z))
        assert abs((c_sin + 1j * c_cos) - expected) <= 1e-8 * abs(expected)
    # the documented low-frequency delay of that response: T/2 (the difference) + a T / (1 - a) (the filter)
    slow = 2 * np.pi * 0.05
    z = np.exp(1j * slow * period)
    delay = -np.angle((1 - a) * (1 - 1 / z) / (period * (1 - a / z)) / (1j * slow)) / slow
    assert delay == pytest.approx(period / 2 + a * period / (1 - a), rel=2e-3)


# ------------------------------------------------------------------------- Levant
def test_first_order_levant_slews_at_most_1_1_l_dt_and_converges_in_the_theorys_time():
    """On a line, z1 starts at 0: it cannot reach b before b / (1.1 L) (its slew bound), and does by twice that."""
    slope, lipschitz, dt = np.array([0.6, 1.2]), np.array([3.0, 7.0]), 1e-3
    t, v = run(LevantDifferentiator(2, lipschitz), lambda t: slope * t, [dt] * 3000)
    steps = np.abs(np.diff(v, axis=0)).max(axis=0)
    np.testing.assert_allclose(steps, 1.1 * lipschitz * dt, rtol=1e-9)  # the bound, and reached
    fastest = slope / (1.1 * lipschitz)
    for j in range(2):
        outside = np.flatnonzero(np.abs(v[:, j] - slope[j]) > 2 * 1.1 * lipschitz[j] * dt)
        converged = t[outside[-1] + 1]
        assert fastest[j] <= converged <= 2.0 * fastest[j]
        # after convergence: within the sampling accuracy O(L dt) of a first-order differentiator
        assert np.abs(v[-500:, j] - slope[j]).max() <= 1.2 * lipschitz[j] * dt


@pytest.mark.parametrize("order, expected_ratio", [(1, 2.0), (2, 4.0)])
def test_levant_velocity_error_shrinks_as_dt_to_the_order(order, expected_ratio):
    """|z1 - f'| <= mu L dt^order after convergence (Livne & Levant): halving dt divides it by 2^order."""
    amplitude, omega = np.array([0.5, 0.2]), np.array([2.0, 5.0])
    lipschitz = amplitude * omega ** (order + 1)  # the bound on |f^(order+1)| of a sine, reached

    def error(dt):
        t, v = run(
            LevantDifferentiator(2, lipschitz, order=order),
            lambda t: amplitude * np.sin(omega * t),
            [dt] * round(6 / dt),
        )
        late = t > 3.0
        return np.abs(v[late] - amplitude * omega * np.cos(omega * t[late, None])).max(axis=0)

    coarse, fine = error(1e-3), error(5e-4)
    np.testing.assert_allclose(coarse / fine, expected_ratio, rtol=0.2)
    assert np.all(coarse <= 4.0 * lipschitz * 1e-3**order)


def test_second_order_levant_is_exact_on_quadratics_as_l_goes_to_zero(rng):
    """f''' = 0, so any L > 0 is a valid bound: the remaining error is mu L dt^2, proportional to L."""
    curvature, lipschitz, dt = np.array([0.8, -0.8]), np.array([0.5, 5.0]), 1e-3
    t, v = run(
        LevantDifferentiator(2, lipschitz, order=2), lambda t: 0.1 + 0.4 * t + curvature * t * t / 2, [dt] * 12000
    )
    error = np.abs(v - (0.4 + curvature * t[:, None]))[-2000:].max(axis=0)
    assert np.all(error <= 2.0 * lipschitz * dt**2)
    assert error[1] / error[0] == pytest.approx(10.0, rel=0.1)  # the error is L's, not the signal's


def test_first_order_levant_noise_error_grows_as_the_square_root_of_the_noise():
    """|z1 - f'| ~ mu (L eps)^(1/2) for position noise of size eps: 16 times the noise, 4 times the error."""
    rng = np.random.default_rng(1)
    dt, ticks, eps = 2e-4, 20000, np.array([1e-5, 1.6e-4])
    amplitude, omega = 0.3, 2.0
    lipschitz = np.full(2, amplitude * omega**2)
    noise = rng.uniform(-1.0, 1.0, (ticks + 1, 2)) * eps
    estimator = LevantDifferentiator(2, lipschitz)
    estimator.reset(noise[0])
    errors = []
    for k in range(1, ticks + 1):
        errors.append(
            estimator.update(amplitude * np.sin(omega * k * dt) + noise[k], dt)
            - amplitude * omega * np.cos(omega * k * dt)
        )
    worst = np.abs(np.array(errors)[ticks // 2 :]).max(axis=0)
    assert 2.8 <= worst[1] / worst[0] <= 5.0
    assert np.all(worst <= 3.0 * np.sqrt(lipschitz * eps) + 3.0 * lipschitz * dt)


# ------------------------------------------------------------------------- Kalman
def test_kalman_is_exact_on_a_parabola_at_any_dt(rng):
    """The constant-acceleration model holds a parabola exactly: the error decays to round-off."""
    filt = ConstantAccelerationKalman(2, [1e4, 3e2], [5e-6, 2e-5])
    t, v = run(filt, lambda t: np.array([0.75 * t * t + 0.3 * t, -t * t]), jittered(rng, 4000, spread=0.3))
    np.testing.assert_allclose(v[-1], [1.5 * t[-1] + 0.3, -2 * t[-1]], atol=1e-8)


def test_kalman_covariance_converges_to_the_riccati_solution():
    """At a steady dt the prior covariance is scipy's discrete algebraic Riccati solution."""
    dt, density, sigma = 1e-3, 2e4, 4.5e-6
    filt = ConstantAccelerationKalman(1, density, sigma)
    run(filt, lambda t: np.array([np.sin(t)]), [dt] * 3000)
    transition = np.array([[1, dt, dt * dt / 2], [0, 1, dt], [0, 0, 1]])
    process = density * np.array(
        [[dt**5 / 20, dt**4 / 8, dt**3 / 6], [dt**4 / 8, dt**3 / 3, dt**2 / 2], [dt**3 / 6, dt**2 / 2, dt]]
    )
    observe = np.array([[1.0, 0.0, 0.0]])
    prior = scipy.linalg.solve_discrete_are(transition.T, observe.T, process, np.array([[sigma**2]]))
    posterior = prior - prior @ observe.T @ observe @ prior / (prior[0, 0] + sigma**2)
    covariance = filt.state[3][0]
    np.testing.assert_allclose(covariance, posterior, rtol=1e-6)


# ------------------------------------------------------------------------- every estimator
def every_estimator(nv, continuous=(), member=0):
    """One of each kind, with per-joint parameters that are not 1 and differ per member."""
    scale = 1.0 + 0.5 * member
    return [
        FilteredDifference(nv, 60.0 * scale, continuous=continuous),
        FilteredDifference(nv, None, continuous=continuous),
        LevantDifferentiator(nv, np.linspace(20.0, 90.0, nv) * scale, continuous=continuous),
        LevantDifferentiator(nv, np.linspace(500.0, 3000.0, nv) * scale, order=2, continuous=continuous),
        ConstantAccelerationKalman(nv, np.linspace(1e3, 1e5, nv) * scale, 1e-5 * scale, continuous=continuous),
    ]


@pytest.mark.parametrize("kind", range(5))
def test_a_batch_member_estimates_bit_for_bit_as_it_does_alone(rng, kind):
    nv, members, ticks = 3, 3, 300
    dts = jittered(rng, ticks)
    positions = np.cumsum(rng.normal(0, 2e-3, (ticks + 1, members, nv)), axis=0)
    alone = [every_estimator(nv, continuous=[2], member=m)[kind] for m in range(members)]
    batch = type(alone[0]).stack([every_estimator(nv, continuous=[2], member=m)[kind] for m in range(members)])
    batch.reset(positions[0])
    for estimator, start in zip(alone, positions[0], strict=True):
        estimator.reset(start)
    for k, dt in enumerate(dts, start=1):
        together = batch.update(positions[k], dt)
        for m, estimator in enumerate(alone):
            assert np.array_equal(estimator.update(positions[k, m], dt), together[m])


@pytest.mark.parametrize("kind", range(5))
def test_a_continuous_joint_wraps_the_short_way(kind):
    """A joint spinning at 40 rad/s, read as angles in [-pi, pi): no 2 pi / dt spikes; its neighbour is untouched."""
    speed, dt = np.array([0.5, 40.0]), 1e-3

    def read(t):
        return np.array([speed[0] * t + 3.0, wrap_angle(speed[1] * t + 3.0)])

    _, v = run(every_estimator(2, continuous=[1])[kind], read, [dt] * 2000)
    # joint 1 crossed pi about 6 times in that window; Levant's order 1 keeps its O(L dt) band (L = 90 there)
    assert np.abs(v[1000:] - speed).max() < 0.12
    _, unwrapped = run(every_estimator(2, continuous=[])[kind], read, [dt] * 2000)
    assert np.abs(unwrapped[1000:, 1] - speed[1]).max() > 10  # the same estimator without the wrap is lost


@pytest.mark.parametrize("kind", range(5))
def test_a_corrupt_sample_is_left_out_and_its_dt_carried(rng, kind):
    dts = jittered(rng, 60)
    positions = np.cumsum(rng.normal(0, 1e-3, (61, 2)), axis=0)
    clean, dirty = every_estimator(2)[kind], every_estimator(2)[kind]
    clean.reset(positions[0])
    dirty.reset(positions[0])
    for k in range(1, 61):
        if k == 30:
            bad = positions[k].copy()
            bad[1] = math.nan
            assert np.isnan(dirty.update(bad, dts[k - 1])).all()
            continue
        dt_clean = dts[k - 1] + (dts[29] if k == 31 else 0.0)  # sample 30's dt, carried
        expected = clean.update(positions[k], dt_clean)
        np.testing.assert_allclose(dirty.update(positions[k], dts[k - 1]), expected, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("kind", range(5))
def test_an_estimator_keeps_its_state_from_the_caller(kind):
    """Arrays passed in and handed out are copies: a caller reusing its buffers changes nothing."""
    samples = [np.array([0.1, 0.2]), np.array([0.1005, 0.2010]), np.array([0.1012, 0.2013])]
    touched, untouched = every_estimator(2)[kind], every_estimator(2)[kind]
    buffer = samples[0].copy()
    touched.reset(buffer)
    untouched.reset(samples[0])
    buffer[:] = 5.0
    for sample in samples[1:]:
        buffer[:] = sample
        out = touched.update(buffer, 1e-3)
        assert np.array_equal(out, untouched.update(sample, 1e-3))
        out[:] = 99.0
        buffer[:] = -3.0


# ------------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: FilteredDifference(2, 0.0), "cutoff must be a number > 0"),
        (lambda: FilteredDifference(2, math.nan), "cutoff must be a number > 0"),
        (lambda: FilteredDifference(2, "100"), "cutoff must be a number > 0"),
        (lambda: FilteredDifference(2, True), "cutoff must be a number > 0"),
        (lambda: FilteredDifference(0), "nv must be a whole number >= 1"),
        (lambda: FilteredDifference(2.0), "nv must be a whole number >= 1"),
        (lambda: FilteredDifference(2, continuous=[2]), r"continuous joint indices \[2\] must lie in 0 .. 1"),
        (lambda: FilteredDifference(2, continuous=["a"]), "continuous must be joint indices"),
        (lambda: LevantDifferentiator(2), r"order 1 needs lipschitz: a bound on \|acceleration\|$"),
        (lambda: LevantDifferentiator(2, order=2), r"order 2 needs lipschitz: a bound on \|jerk\|$"),
        (lambda: LevantDifferentiator(2, 10.0, order=3), r"order must be one of \[1, 2\], got 3"),
        (lambda: LevantDifferentiator(2, 10.0, order=True), "order must be one of"),
        (lambda: LevantDifferentiator(2, [10.0, -1.0]), "lipschitz must be finite and > 0 for every joint"),
        (lambda: LevantDifferentiator(2, [10.0, 0.0]), "lipschitz must be finite and > 0"),
        (lambda: LevantDifferentiator(2, [10.0, math.inf]), "lipschitz must be finite and > 0"),
        (lambda: LevantDifferentiator(2, [1.0, 2.0, 3.0]), r"must be a scalar or have 2 entries .* shape \(3,\)"),
        (lambda: LevantDifferentiator(2, "fast"), "lipschitz must be a number or one number per joint"),
        (lambda: ConstantAccelerationKalman(2, 1e4), "needs jerk_density .* and position_noise"),
        (lambda: ConstantAccelerationKalman(2, 1e4, -1e-6), "position_noise must be finite and > 0"),
        (lambda: ConstantAccelerationKalman(2, math.nan, 1e-6), "jerk_density must be finite and > 0"),
    ],
)
def test_bad_parameters_are_refused_at_construction(make, message):
    with pytest.raises(InvalidArgument, match=message):
        make()


@pytest.mark.parametrize("kind", range(5))
@pytest.mark.parametrize("dt", [0.0, -1e-3, math.nan, math.inf, "1e-3", None])
def test_a_bad_dt_is_refused(kind, dt):
    estimator = every_estimator(2)[kind]
    estimator.reset(np.zeros(2))
    with pytest.raises(InvalidArgument, match="dt must be a finite number of seconds > 0"):
        estimator.update(np.zeros(2), dt)


@pytest.mark.parametrize("kind", range(5))
def test_a_position_of_the_wrong_shape_or_a_non_finite_start_is_refused(kind):
    estimator = every_estimator(2)[kind]
    with pytest.raises(InvalidState, match=r"shape \(2,\), got \(3,\)"):
        estimator.reset(np.zeros(3))
    with pytest.raises(InvalidState, match="starting position must be finite"):
        estimator.reset(np.array([0.0, math.nan]))
    with pytest.raises(InvalidState, match=r"shape \(2,\), got \(1, 2\)"):
        estimator.update(np.zeros((1, 2)), 1e-3)
    with pytest.raises(InvalidState, match="must be numbers"):
        estimator.update(["a", "b"], 1e-3)
    assert isinstance(InvalidState("x"), ValueError)


def test_a_batch_is_refused_across_kinds_orders_joints_and_filtering():
    with pytest.raises(InvalidArgument, match="at least one member"):
        FilteredDifference.stack([])
    with pytest.raises(InvalidArgument, match="member 1 estimates by 'levant', member 0 by 'difference'"):
        FilteredDifference.stack([FilteredDifference(2, 50.0), LevantDifferentiator(2, 5.0)])
    with pytest.raises(InvalidArgument, match="one order"):
        LevantDifferentiator.stack([LevantDifferentiator(2, 5.0), LevantDifferentiator(2, 5.0, order=2)])
    with pytest.raises(InvalidArgument, match="other joints"):
        FilteredDifference.stack([FilteredDifference(2), FilteredDifference(2, continuous=[1])])
    with pytest.raises(InvalidArgument, match="low-passed or none"):
        FilteredDifference.stack([FilteredDifference(2, 50.0), FilteredDifference(2)])
    batch = FilteredDifference.stack([FilteredDifference(2), FilteredDifference(2)])
    with pytest.raises(InvalidArgument, match="is a batch itself"):
        FilteredDifference.stack([batch])


def test_the_registry_builds_for_a_robot_and_names_what_it_knows(scara):
    assert set(ESTIMATORS) == {"difference", "levant", "kalman"}
    levant = estimator_for(scara, "levant")
    assert isinstance(levant, LevantDifferentiator) and levant.order == 1
    np.testing.assert_array_equal(levant.lipschitz, acceleration_bound(scara))
    assert estimator_for(scara, "difference", cutoff=40.0).cutoff == 40.0
    with pytest.raises(InvalidArgument, match="unknown velocity estimator 'levan'; known: difference, levant, kalman"):
        estimator_for(scara, "levan")
    with pytest.raises(InvalidArgument, match=r"velocity estimator 'levant': .*'gain'"):
        estimator_for(scara, "levant", gain=3.0)
    with pytest.raises(InvalidArgument, match="order 2 needs lipschitz"):
        estimator_for(scara, "levant", order=2)


# ------------------------------------------------------------------------- acceleration bound, quality
def test_acceleration_bound_of_a_disc_is_effort_over_inertia(tmp_path):
    """One joint about a vertical axis: no gravity, no Coriolis; |qdd| <= effort / H exactly."""
    from scara_pin import load_robot

    path = tmp_path / "disc.urdf"
    path.write_text(
        """<robot name="disc"><link name="base"/><link name="disc"><inertial><mass value="2"/>
        <inertia ixx="0.3" iyy="0.3" izz="0.4" ixy="0" ixz="0" iyz="0"/></inertial></link>
        <joint name="spin" type="revolute"><parent link="base"/><child link="disc"/><axis xyz="0 0 1"/>
        <limit lower="-3" upper="3" effort="50" velocity="20"/></joint></robot>"""
    )
    np.testing.assert_allclose(acceleration_bound(load_robot(path)), [50.0 / 0.4], rtol=1e-12)


def test_the_realistic_plants_accelerations_stay_within_its_bound(scara):
    """The bound Levant's L is taken from holds on the realistic SCARA under the paper's switched law."""
    from scara_pin.plant import REALISTIC_SCARA
    from scara_pin.scenario import Scenario

    result = Scenario(duration=0.8, plant={"preset": "realistic"}).build().run()
    accelerations = np.abs(np.diff(result.v, axis=0)).max(axis=0) / result.control_period
    bound = acceleration_bound(REALISTIC_SCARA.rigid_body(scara))
    assert np.all(accelerations <= bound)
    assert np.all(accelerations >= 0.05 * bound)  # and is not vacuous: the law does switch hard


def test_estimate_quality_finds_a_known_lag_and_noise():
    rng = np.random.default_rng(7)
    period, lag, sigma = 1e-3, np.array([1.7e-3, 4.2e-3]), np.array([0.01, 0.05])
    t = np.arange(3000) * period
    truth = np.column_stack([np.sin(40 * t), 0.5 * np.cos(70 * t)])
    delayed = np.column_stack([np.sin(40 * (t - lag[0])), 0.5 * np.cos(70 * (t - lag[1]))])
    quality = estimate_quality(delayed + sigma * rng.standard_normal(truth.shape), truth, period)
    np.testing.assert_allclose(quality.lag, lag, atol=period / 20)
    np.testing.assert_allclose(quality.noise, sigma * np.sqrt(1 - 1 / 20), rtol=0.08)
    with pytest.raises(InvalidArgument, match="too few"):
        estimate_quality(truth[:10], truth[:10], period)
    with pytest.raises(InvalidArgument, match="one shape"):
        estimate_quality(truth, truth[:, :1], period)


# ------------------------------------------------------------------------- the plant's encoder
def test_a_plant_spec_chooses_its_encoders_estimator(scara):
    from scara_pin.plant import PlantSpec

    spec = PlantSpec(encoder_counts=400000, mass_scale=1.3, velocity_estimator="levant")
    estimator = spec.build(scara).encoder.velocity_estimator
    assert isinstance(estimator, LevantDifferentiator)
    np.testing.assert_array_equal(estimator.lipschitz, acceleration_bound(spec.rigid_body(scara)))  # the plant's arm
    table = {"name": "kalman", "jerk_density": [1e5, 3e4], "position_noise": 4.5e-6}
    kalman = PlantSpec(encoder_counts=400000, velocity_estimator=table).build(scara).encoder.velocity_estimator
    assert isinstance(kalman, ConstantAccelerationKalman) and kalman.jerk_density.tolist() == [1e5, 3e4]
    inherited = PlantSpec(encoder_counts=1000, velocity_cutoff=45.0, velocity_estimator="difference").build(scara)
    assert inherited.encoder.velocity_estimator.cutoff == 45.0
    raw = PlantSpec(
        encoder_counts=1000, velocity_cutoff=45.0, velocity_estimator={"name": "difference", "cutoff": None}
    )
    assert raw.build(scara).encoder.velocity_estimator.cutoff is None
    assert PlantSpec(encoder_counts=1000, velocity_cutoff=45.0).build(scara).encoder.velocity_estimator.cutoff == 45.0


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"encoder_counts": 1000, "velocity_estimator": "levan"}, "velocity_estimator must be one of difference, lev"),
        ({"encoder_counts": 1000, "velocity_estimator": {"order": 2}}, "or a table with such a name"),
        ({"encoder_counts": 1000, "velocity_estimator": 3}, "velocity_estimator must be one of"),
    ],
)
def test_a_plant_spec_refuses_an_unknown_estimator_at_once(changes, message):
    from scara_pin.plant import PlantSpec

    with pytest.raises(InvalidArgument, match=message):
        PlantSpec(**changes)


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"velocity_estimator": "levant"}, "velocity_estimator needs encoder_counts"),
        ({"encoder_counts": 1000, "velocity_estimator": {"name": "levant", "order": 2}}, "order 2 needs lipschitz"),
        ({"encoder_counts": 1000, "velocity_estimator": {"name": "levant", "gain": 2}}, "'gain'"),
    ],
)
def test_a_plant_spec_refuses_a_bad_estimator_when_built(scara, changes, message):
    from scara_pin.plant import PlantSpec

    with pytest.raises(InvalidArgument, match=message):
        PlantSpec(**changes).build(scara)


def test_the_encoder_takes_a_cutoff_or_an_estimator_not_both(scara):
    from scara_pin.plant import Encoder

    with pytest.raises(InvalidArgument, match="a velocity_cutoff or a velocity_estimator, not both"):
        Encoder(scara, counts=1000, velocity_cutoff=50.0, velocity_estimator=FilteredDifference(2))
    with pytest.raises(InvalidArgument, match="a VelocityEstimator for 2 joints"):
        Encoder(scara, counts=1000, velocity_estimator=FilteredDifference(3))
    with pytest.raises(InvalidArgument, match="sensor velocity_cutoff must be a number > 0"):
        Encoder(scara, counts=1000, velocity_cutoff=-5.0)


def test_the_controller_sees_what_a_fresh_encoder_replays_from_the_true_positions(scara):
    """What the study relies on: the estimate is a deterministic function of the logged true positions."""
    from scara_pin.controllers import PDController
    from scara_pin.plant import PlantSpec
    from scara_pin.scenario import Scenario
    from scara_pin.simulation import Simulation

    seen = []

    class Recording(PDController):
        def _control(self, t, q, v, ref):
            seen.append(np.array(v))
            return super()._control(t, q, v, ref)

    spec = PlantSpec(encoder_counts=400000, sensor_noise=3e-6, seed=5, actuator_lag=1e-3, velocity_estimator="levant")
    reference = Scenario().trajectory(scara)
    result = Simulation(
        spec.build(scara), Recording(scara, kp=[900.0, 400.0], kd=[60.0, 25.0]), reference, duration=0.3
    ).run()
    encoder = spec.build(scara).encoder
    position = scara.coordinates(result.q)
    encoder.reset(position[0])
    replayed = np.array([encoder.measure(row, result.control_period)[1] for row in position])
    assert np.array_equal(np.array(seen), replayed)
    assert np.abs(replayed - result.v).max() > 0  # it is an estimate


def test_a_batch_of_plants_with_levant_encoders_is_each_member_alone(scara):
    from scara_pin.plant import PlantSpec
    from scara_pin.scenario import Scenario
    from scara_pin.simulation import BatchSimulation, Simulation

    simulation = Scenario(duration=0.2).build(scara)
    specs = [
        PlantSpec(
            encoder_counts=400000, sensor_noise=2e-6, seed=s, velocity_estimator={"name": "levant", "lipschitz": L}
        )
        for s, L in ((1, [300.0, 700.0]), (2, [90.0, 40.0]))
    ]
    alone = [Simulation(s.build(scara), simulation.controller, simulation.reference, duration=0.2).run() for s in specs]
    together = BatchSimulation(
        [s.build(scara) for s in specs], simulation.controller, simulation.reference, duration=0.2
    ).run()
    for a, b in zip(alone, together, strict=True):
        assert np.array_equal(a.q, b.q) and np.array_equal(a.tau, b.tau)
    assert not np.array_equal(together[0].tau, together[1].tau)


def test_a_scenario_file_and_the_cli_choose_the_estimator(tmp_path, capsys):
    from scara_pin.cli import main
    from scara_pin.scenario import load_scenario

    path = tmp_path / "levant.toml"
    path.write_text(
        '[plant]\npreset = "realistic"\nvelocity_estimator = {name = "levant", order = 2, lipschitz = 1e4}\n'
    )
    scenario = load_scenario(path)
    simulation = scenario.build()
    assert simulation.metadata["plant"]["velocity_estimator"] == {"name": "levant", "order": 2, "lipschitz": 1e4}
    argv = ["simulate", "--duration", "0.2", "--json", "--plant", "realistic"]
    assert main([*argv, "--velocity-estimator", "levant"]) == 0
    levant = json.loads(capsys.readouterr().out)
    assert main(argv) == 0
    difference = json.loads(capsys.readouterr().out)
    assert levant["torque_total_variation"] != difference["torque_total_variation"]
    assert main(["simulate", "--duration", "0.2", "--velocity-estimator", "levant"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "velocity_estimator needs encoder_counts" in err[0]
    assert main(["simulate", "--duration", "0.2", "--plant", "realistic", "--velocity-estimator", "kalman"]) == 2
    assert "needs jerk_density" in capsys.readouterr().err


def test_the_acceleration_bound_at_a_state_is_the_largest_acceleration_over_the_effort_box(scara4):
    """|H^-1| tau_max + |H^-1 n| is reached at a corner of the torque box: Pinocchio's ABA at all 2^nv corners."""
    import itertools

    import pinocchio as pin

    from scara_pin.estimation.levant import _acceleration_bound_at

    rng = np.random.default_rng(3)
    effort = np.asarray(scara4.effort_limit, dtype=float)
    data = scara4.model.createData()
    for _ in range(5):
        position = rng.uniform(np.maximum(scara4.position_lower, -3), np.minimum(scara4.position_upper, 3))
        q, v = scara4.configuration(position), rng.uniform(-2.0, 2.0, scara4.nv)
        corners = [
            np.abs(pin.aba(scara4.model, data, q, v, effort * np.array(signs)))
            for signs in itertools.product((-1.0, 1.0), repeat=scara4.nv)
        ]
        expected = np.max(corners, axis=0)
        np.testing.assert_allclose(_acceleration_bound_at(scara4, data, q, v, effort), expected, rtol=1e-9)


def test_the_encoders_estimator_reads_the_noisy_measured_positions(scara):
    from scara_pin.plant import Encoder

    encoder = Encoder(scara, counts=400000, noise=[2e-5, 5e-5], seed=11)
    rng = np.random.default_rng(2)
    truth = np.cumsum(rng.normal(0, 1e-3, (50, 2)), axis=0)
    encoder.reset(truth[0])
    measured, velocity = zip(*(encoder.measure(row, 1e-3) for row in truth[1:]), strict=True)
    measured, velocity = np.array(measured), np.array(velocity)
    np.testing.assert_allclose(velocity[1:], np.diff(measured, axis=0) / 1e-3, rtol=1e-12)
    assert np.abs(measured - encoder.quantise(truth[1:])).max() > 1e-5  # the noise is there


# ------------------------------------------------------------------------- the control loop
@pytest.mark.parametrize("estimator", ["difference", "levant"])
def test_a_positions_only_loop_estimates_as_the_plants_encoder_does(estimator):
    """The loop's estimator on the drive's positions is the simulated encoder's: one code for both worlds.

    The loop's dt is a difference of measured stamps (``k T - (k-1) T`` in floating point), the
    encoder's is ``T``: the runs agree to round-off, not bit for bit.
    """
    from scara_pin.loop import ControlLoop, SimulatedDriver
    from scara_pin.scenario import scenario_from_dict

    plant = {"preset": "realistic", "velocity_estimator": estimator}
    simulation = scenario_from_dict({"controller": "pd", "plant": plant, "duration": 0.6}).build()
    expected = simulation.run()
    body = simulation.effects.robot  # the plant's arm: Levant's L is its acceleration bound
    parameters = {"cutoff": 100.0} if estimator == "difference" else {}
    driver = SimulatedDriver(simulation.effects, initial_position=simulation.reference.start, measures_velocity=False)
    loop = ControlLoop(
        simulation.controller,
        simulation.reference,
        driver,
        check=False,
        guards=[],
        estimator=estimator_for(body, estimator, **parameters),
    )
    run = loop.run(simulation.duration)
    scale = np.abs(expected.tau).max(axis=0)
    np.testing.assert_allclose(run.result.tau, expected.tau, rtol=0, atol=1e-9 * scale.max())
    assert np.abs(expected.tau).max() > 10.0  # a real move
