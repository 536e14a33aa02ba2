"""Controllers: each law against an independent statement of it, limits, anti-windup, embedding, validation.

Gains differ per joint and are not 1, so that a dropped or swapped gain changes the answer.
"""

from __future__ import annotations

import threading

import numpy as np
import pytest

from scara_pin import InvalidGain, InvalidReference, InvalidState
from scara_pin.controllers import (
    CONTROLLERS,
    ComputedTorqueController,
    EquivalentControlSlidingMode,
    PDController,
    PDGravityController,
    PIDController,
    SlidingModeController,
)
from scara_pin.trajectories import Reference

from .conftest import random_state

K1 = [7.0, 13.0, 4.0, 9.0]
K2 = [0.6, 1.7, 0.35, 2.5]
U0 = [30.0, 12.0, 400.0, 3.0]
EPS = [0.08, 0.2, 0.05, 0.3]


def reference(q, v=None, a=None):
    q = np.asarray(q, dtype=float)
    zero = np.zeros_like(q)
    return Reference(q, zero if v is None else np.asarray(v, float), zero if a is None else np.asarray(a, float))


def vs_gains(nv, **overrides):
    return {"k1": K1[:nv], "k2": K2[:nv], "switching_gain": U0[:nv], "boundary_layer": EPS[:nv], **overrides}


SAMPLE = {
    "k1": [12.0, 7.0],
    "k2": [1.3, 0.6],
    "switching_gain": [30.0, 12.0],
    "boundary_layer": [0.08, 0.2],
    "kp": [50.0, 20.0],
    "ki": [3.0, 2.0],
    "kd": [1.0, 2.0],
    "alpha": [30.0, 11.0],
    "beta": [900.0, 300.0],
    "integral_rate": [40.0, 15.0],
    "integral_bound": [3.0, 1.5],
    "integral_deadband": [4e-3, 2e-3],
}


def sample_gains(name, **overrides):
    """Per-joint gains, not 1 and different per joint, for every declared gain of a registered controller."""
    values = {**SAMPLE, **overrides}
    return {gain.name: values[gain.name] for gain in CONTROLLERS[name].gains if not gain.flag}


def sat(x):
    return x if abs(x) < 1.0 else float(np.sign(x))


def paper_law_by_hand(k1, k2, u0, eps, e, de):
    """Eqs. (9)-(10), (14), joint by joint, written out without numpy broadcasting."""
    sigma = [k1[i] * e[i] + k2[i] * de[i] for i in range(len(e))]
    tau = [-u0[i] * (sat(sigma[i] / eps[i]) if eps[i] > 0 else float(np.sign(sigma[i]))) for i in range(len(e))]
    return np.array(sigma), np.array(tau)


def state_near(robot, rng, scale):
    """A state and a reference close enough that some joints are inside their layer, some not."""
    q, v = random_state(robot, rng, speed=0.5)
    coords = robot.coordinates(q)
    ref = reference(coords + rng.normal(0, scale, robot.nv), v + rng.normal(0, 10 * scale, robot.nv))
    return q, v, ref


# --------------------------------------------------------------------------- the laws themselves
@pytest.mark.parametrize("scale", [1e-3, 1e-2, 1e-1])
def test_vs_is_the_papers_law_joint_by_joint(scara4, rng, scale):
    gains = vs_gains(4)
    controller = SlidingModeController(scara4, **gains)
    for _ in range(20):
        q, v, ref = state_near(scara4, rng, scale)
        tau = controller.compute(0.0, q, v, ref)
        e, de = q - ref.q, v - ref.v
        sigma, switched = paper_law_by_hand(K1, K2, U0, EPS, e, de)
        np.testing.assert_allclose(controller.sigma, sigma, rtol=1e-13, atol=1e-15)
        expected = np.clip(switched + scara4.gravity(q), -scara4.effort_limit, scara4.effort_limit)
        np.testing.assert_allclose(tau, expected, rtol=1e-12, atol=1e-12)


def test_vs_ideal_relay_switches_on_the_sign_of_sigma(scara):
    controller = SlidingModeController(
        scara, k1=[7.0, 13.0], k2=[0.6, 1.7], switching_gain=[30.0, 12.0], boundary_layer=0
    )
    # sigma_1 = 7 e1 + 0.6 de1 = 7e-9 - 0.6e-8 > 0; sigma_2 = 13e-9 - 1.7e-8 < 0
    tau = controller.compute(0.0, np.array([1e-9, 1e-9]), np.array([-1e-8, -1e-8]), reference([0.0, 0.0]))
    np.testing.assert_array_equal(tau, [-30.0, 12.0])


def test_vs_without_gravity_compensation_is_the_bare_switched_law(scara4, rng):
    controller = SlidingModeController(scara4, **vs_gains(4), gravity_compensation=False)
    q, v, ref = state_near(scara4, rng, 1e-2)
    _, switched = paper_law_by_hand(K1, K2, U0, EPS, q - ref.q, v - ref.v)
    np.testing.assert_allclose(controller.compute(0.0, q, v, ref), switched, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", ["scara-4dof", "ur5", "kinova"])
def test_vs_eq_holds_sigma_dot_at_the_switched_term_by_forward_dynamics(load, rng, name):
    """With an exact model, sigma' = k1 e' + k2 (a - a_d) = k2 H^-1 (-u0 sat(sigma/eps))."""
    robot = load(name)
    nv = robot.nv
    k1, k2 = rng.uniform(3, 30, nv), rng.uniform(0.3, 3, nv)
    u0, eps = rng.uniform(1, 5, nv), rng.uniform(0.05, 0.5, nv)
    controller = EquivalentControlSlidingMode(robot, k1=k1, k2=k2, switching_gain=u0, boundary_layer=eps)
    for _ in range(5):
        q, v, ref = state_near(robot, rng, 1e-2)
        ref = Reference(ref.q, ref.v, rng.uniform(-1, 1, nv))
        tau = controller.compute(0.0, q, v, ref)
        assert not controller.saturated.any()
        a = robot.forward_dynamics(q, v, tau)
        e_dot = v - ref.v
        sigma_dot = k1 * e_dot + k2 * (a - ref.a)
        sigma = k1 * robot.position_error(q, ref.q) + k2 * e_dot
        switched = -u0 * np.clip(sigma / eps, -1, 1)
        expected = k2 * np.linalg.solve(robot.mass_matrix(q), switched)
        np.testing.assert_allclose(sigma_dot, expected, rtol=1e-7, atol=1e-9)


@pytest.mark.parametrize("name", ["scara-4dof", "panda", "kinova"])
def test_computed_torque_gives_the_error_dynamics_it_promises(load, rng, name):
    """e'' = -Kd e' - Kp e with the exact model, checked by forward dynamics."""
    robot = load(name)
    kp, kd = rng.uniform(20, 400, robot.nv), rng.uniform(2, 40, robot.nv)
    controller = ComputedTorqueController(robot, kp=kp, kd=kd)
    q, v, ref = state_near(robot, rng, 1e-3)
    ref = Reference(ref.q, ref.v, rng.uniform(-1, 1, robot.nv))
    tau = controller.compute(0.0, q, v, ref)
    assert not controller.saturated.any()
    e, de = robot.position_error(q, ref.q), v - ref.v
    np.testing.assert_allclose(robot.forward_dynamics(q, v, tau) - ref.a, -kd * de - kp * e, rtol=1e-7, atol=1e-8)


def test_pd_and_pd_gravity_by_hand(scara4, rng):
    kp, kd = np.array([800.0, 300.0, 5e4, 20.0]), np.array([40.0, 9.0, 700.0, 0.7])
    q, v, ref = state_near(scara4, rng, 1e-3)
    e, de = q - ref.q, v - ref.v
    by_hand = np.array([-kp[i] * e[i] - kd[i] * de[i] for i in range(4)])
    np.testing.assert_allclose(PDController(scara4, kp=kp, kd=kd).compute(0.0, q, v, ref), by_hand, rtol=1e-12)
    pdg = PDGravityController(scara4, kp=kp, kd=kd).compute(0.0, q, v, ref)
    np.testing.assert_allclose(pdg, by_hand + np.array([0.0, 0.0, -3.5 * 9.81, 0.0]), rtol=1e-12, atol=1e-9)


def test_pid_integrates_the_error_by_the_rectangle_rule_over_uneven_steps(scara):
    kp, ki, kd = np.array([50.0, 20.0]), np.array([300.0, 70.0]), np.array([3.0, 0.4])
    controller = PIDController(scara, kp=kp, ki=ki, kd=kd)
    times = [0.0, 0.001, 0.0035, 0.004, 0.0101]
    errors = [
        np.array([0.02, -0.01]),
        np.array([0.01, 0.0]),
        np.array([-0.03, 0.02]),
        np.array([0.0, 0.05]),
        np.array([0.04, -0.02]),
    ]
    integral = np.zeros(2)
    for k, (t, e) in enumerate(zip(times, errors, strict=True)):
        if k:
            integral += e * (t - times[k - 1])
        v = np.array([0.1, -0.2])
        tau = controller.compute(t, e, v, reference([0.0, 0.0]))
        np.testing.assert_allclose(controller.integral, integral, rtol=1e-12, atol=1e-18)
        np.testing.assert_allclose(tau, -kp * e - ki * integral - kd * v, rtol=1e-12)


# ------------------------------------------------------------------ every clamp and bound binds
def test_effort_limit_binds_on_both_sides(scara):
    controller = PDController(scara, kp=[1e6, 2e5], kd=0.0)
    tau = controller.compute(0.0, np.array([1.0, -1.0]), np.zeros(2), reference([0.0, 0.0]))
    np.testing.assert_array_equal(tau, [-333.0, 157.0])
    np.testing.assert_array_equal(controller.saturated, [True, True])
    tau = controller.compute(0.0, np.array([-1.0, 1e-4]), np.zeros(2), reference([0.0, 0.0]))
    np.testing.assert_array_equal(tau, [333.0, -20.0])
    np.testing.assert_array_equal(controller.saturated, [True, False])


def test_pid_integrator_bound_binds_at_effort_over_ki(scara):
    """The derivative term keeps the command unsaturated, so only the bound stops the integral."""
    ki = np.array([1000.0, 400.0])
    controller = PIDController(scara, kp=[1.0, 1.0], ki=ki, kd=[1.0, 1.0])
    np.testing.assert_allclose(controller.integral_bound, [333.0 / 1000.0, 157.0 / 400.0])
    e = np.array([0.1, -0.1])
    for k in range(5000):  # 5 s: unbounded, the integral would reach 0.5
        integral = controller.integral
        v = -ki * integral  # -kd v cancels -ki I: the command stays at -kp e, far from the limit
        tau = controller.compute(k * 1e-3, e, v, reference([0.0, 0.0]))
        assert not controller.saturated.any(), tau
    np.testing.assert_allclose(controller.integral, [333.0 / 1000.0, -157.0 / 400.0], rtol=1e-12)


def test_pid_anti_windup_freezes_a_saturated_joint_and_lets_it_unwind(scara):
    controller = PIDController(scara, kp=[1e5, 10.0], ki=[100.0, 50.0], kd=0.0)
    for k in range(1000):
        tau = controller.compute(k * 0.001, np.array([0.1, 0.01]), np.zeros(2), reference([0.0, 0.0]))
    assert tau[0] == -333.0
    # Joint 1 saturated at the first call and never wound up; joint 2 integrated 0.999 s of 0.01.
    assert controller.integral[0] == 0.0
    assert controller.integral[1] == pytest.approx(0.01 * 0.999, rel=1e-9)
    controller.compute(1.0, np.array([-0.1, 0.01]), np.zeros(2), reference([0.0, 0.0]))  # reverses: unwinds
    assert controller.integral[0] == pytest.approx(-0.1 * 0.001)


# --------------------------------------------------------------------- safe to embed in a loop
def test_compute_returns_an_array_the_caller_owns(scara):
    controller = PIDController(scara, kp=[1e5, 10.0], ki=[100.0, 50.0], kd=0.0)
    tau = controller.compute(0.0, np.array([0.1, 0.0]), np.zeros(2), reference([0.0, 0.0]))
    assert controller.saturated.tolist() == [True, False]
    tau[:] = 0.0
    assert controller.saturated.tolist() == [True, False]
    controller.compute(0.001, np.array([0.1, 0.0]), np.zeros(2), reference([0.0, 0.0]))
    assert controller.integral[0] == 0.0  # anti-windup still sees the saturated command

    vs = SlidingModeController(scara, **vs_gains(2))
    vs.compute(0.0, np.array([0.01, 0.0]), np.zeros(2), reference([0.0, 0.0]))
    sigma = vs.sigma.copy()
    vs.sigma[:] = 99.0
    np.testing.assert_array_equal(vs.sigma, sigma)


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_gains_are_read_only_and_parameters_report_what_the_law_uses(scara, name):
    cls = CONTROLLERS[name]
    controller = cls(scara, **sample_gains(name))
    for gain in cls.gains:
        if gain.flag:
            continue
        with pytest.raises(AttributeError, match="read-only"):
            setattr(controller, gain.name, 1.0)
        with pytest.raises(ValueError, match="read-only"):
            getattr(controller, gain.name)[0] = 1.0
    reported = controller.parameters()
    assert reported.pop("name") == name
    assert set(reported) == set(cls.gain_names())
    rebuilt = cls(scara, **reported)
    q, v, ref = np.array([0.01, -0.02]), np.array([0.1, 0.0]), reference([0.0, 0.0])
    np.testing.assert_array_equal(rebuilt.compute(0.0, q, v, ref), controller.compute(0.0, q, v, ref))


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_reset_forgets_everything_a_run_left(scara, name):
    gains = sample_gains(name, kp=[1e5, 10.0], ki=[100.0, 50.0])
    fresh, used = CONTROLLERS[name](scara, **gains), CONTROLLERS[name](scara, **gains)
    for k in range(50):
        used.compute(k * 1e-3, np.array([0.5, 0.01]), np.array([0.3, 0.1]), reference([0.0, 0.0]))
    used.reset()
    np.testing.assert_array_equal(used.saturated, fresh.saturated)
    if fresh.sigma is not None:
        np.testing.assert_array_equal(used.sigma, fresh.sigma)
    if name in ("pid", "vs-implicit"):
        np.testing.assert_array_equal(used.integral, 0.0)
    q, v, ref = np.array([0.02, 0.01]), np.array([0.1, 0.0]), reference([0.0, 0.0])
    for k in range(3):
        np.testing.assert_array_equal(used.compute(k * 1e-3, q, v, ref), fresh.compute(k * 1e-3, q, v, ref))


@pytest.mark.parametrize("name", ["vs", "vs-eq", "ct", "pdg"])
def test_two_controllers_in_two_threads_match_a_sequential_run(load, rng, name):
    robot = load("panda")
    if name.startswith("vs"):
        gains = {"k1": 20.0, "k2": 0.7, "switching_gain": 5.0, "boundary_layer": 0.3}
    else:
        gains = {"kp": 100.0, "kd": 20.0}
    states = [state_near(robot, rng, 1e-2) for _ in range(300)]
    expected = [CONTROLLERS[name](robot, **gains).compute(0.0, *s) for s in states]
    results: dict[int, list[np.ndarray]] = {}

    def work(index: int) -> None:
        controller = CONTROLLERS[name](robot, **gains)
        results[index] = [controller.compute(0.0, *s) for s in states]

    first, second = CONTROLLERS[name](robot, **gains), CONTROLLERS[name](robot, **gains)
    assert first.data is not second.data and first.data is not robot.data
    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    for index in range(2):
        np.testing.assert_array_equal(np.array(results[index]), np.array(expected))


def test_a_torque_law_does_not_need_velocity_limits(tmp_path):
    from scara_pin import load_robot

    urdf = tmp_path / "arm.urdf"
    urdf.write_text(
        """<robot name="arm"><link name="base"/>
        <link name="arm"><inertial><origin xyz="0.5 0 0"/><mass value="2"/>
        <inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
        <joint name="shoulder" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 1 0"/>
        <limit lower="-1" upper="1" effort="50" velocity="0"/></joint></robot>"""
    )
    robot = load_robot(urdf)
    controller = PDGravityController(robot, kp=30.0, kd=2.0)
    tau = controller.compute(0.0, np.array([0.1]), np.zeros(1), reference([0.0]))
    assert tau[0] == pytest.approx(-3.0 + robot.gravity(np.array([0.1]))[0])


# ------------------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    "ref, match",
    [
        (None, "ref is None"),
        (
            Reference(np.zeros(3), np.zeros(2), np.zeros(2)),
            r"size 2 \(one per joint\), got shapes \(3,\), \(2,\), \(2,\)",
        ),
        (Reference(np.zeros(2), np.zeros(2), np.zeros((2, 2))), r"got shapes \(2,\), \(2,\), \(2, 2\)"),
        ("abc", "must be a Reference"),
    ],
)
def test_bad_reference_is_a_library_error(scara, ref, match):
    controller = SlidingModeController(scara, **vs_gains(2))
    with pytest.raises(InvalidReference, match=match):
        controller.compute(0.0, np.zeros(2), np.zeros(2), ref)


def test_reference_of_plain_lists_is_accepted(scara):
    controller = PDController(scara, kp=[10.0, 20.0], kd=0.0)
    tau = controller.compute(0.0, np.array([0.1, 0.1]), np.zeros(2), Reference([0.0, 0.0], [0.0, 0.0], [0.0, 0.0]))
    np.testing.assert_allclose(tau, [-1.0, -2.0])


@pytest.mark.parametrize(
    "overrides, match",
    [
        ({"k1": [1.0, 2.0, 3.0]}, r"gain k1 must be a scalar or have 2 entries"),
        ({"k2": 0.0}, "gain k2 must be > 0"),
        ({"boundary_layer": -0.1}, r"boundary_layer \(eps\) must be >= 0"),
        ({"switching_gain": np.nan}, r"switching_gain \(u0\) must be finite"),
        ({"k1": "10"}, "gain k1 must be a number"),
        ({"k1": ["10", 3.0]}, "gain k1 must hold numbers only"),
        ({"k2": True}, "gain k2 must be a number"),
        ({"switching_gain": None}, r"switching_gain \(u0\) must be a number"),
        ({"gravity_compensation": "yes"}, "gravity_compensation must be true or false"),
    ],
)
def test_invalid_vs_gains(scara, overrides, match):
    with pytest.raises(InvalidGain, match=match):
        SlidingModeController(scara, **vs_gains(2, **overrides))
    assert issubclass(InvalidGain, ValueError)


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda r: PDController(r, kp=-1.0, kd=1.0), "gain kp must be > 0"),
        (lambda r: PIDController(r, kp=1.0, ki=-1.0, kd=1.0), "gain ki must be >= 0"),
        (lambda r: ComputedTorqueController(r, kp=1.0, kd=[np.inf, 1.0]), "gain kd must be finite"),
    ],
)
def test_invalid_classical_gains(scara, make, match):
    with pytest.raises(InvalidGain, match=match):
        make(scara)


def test_numpy_scalar_gains_are_numbers(scara):
    controller = SlidingModeController(
        scara, k1=np.float32(7.0), k2=np.int64(2), switching_gain=np.array([30.0, 12.0], np.float32), boundary_layer=0.1
    )
    assert controller.k1.dtype == np.float64 and controller.k2.tolist() == [2.0, 2.0]


def test_bad_state_is_rejected(scara):
    controller = SlidingModeController(scara, **vs_gains(2))
    with pytest.raises(InvalidState, match=r"q of shape \(2,\)"):
        controller.compute(0.0, np.zeros(3), np.zeros(2), reference([0.0, 0.0]))
    with pytest.raises(InvalidState, match="non-finite torque"):
        controller.compute(0.0, np.array([np.nan, 0.0]), np.zeros(2), reference([0.0, 0.0]))
    with pytest.raises(InvalidState, match="time must be finite"):
        PIDController(scara, kp=1.0, ki=1.0, kd=1.0).compute(np.nan, np.zeros(2), np.zeros(2), reference([0.0, 0.0]))


def test_a_large_finite_torque_is_not_called_non_finite():
    """tau' tau overflows past 1e154: the check must still see a finite torque (then clamp it)."""
    from scara_pin import load_robot
    from scara_pin.controllers import PDController
    from scara_pin.trajectories import Reference

    robot = load_robot("scara")
    controller = PDController(robot, kp=[1e300, 2e300], kd=[0.0, 0.0])
    zero = np.zeros(2)
    tau = controller.compute(0.0, robot.configuration([1e-100, 1e-100]), zero, Reference(zero, zero, zero))
    np.testing.assert_array_equal(tau, -robot.effort_limit)
