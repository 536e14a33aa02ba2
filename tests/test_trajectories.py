"""Reference trajectories: closed-form durations, limits kept, derivatives consistent."""

from __future__ import annotations

import math

import numpy as np
import pytest

from scara_pin import InvalidReference
from scara_pin.trajectories import LSPB, Piecewise, Quintic, Reference


def finite_difference(values, dt):
    return (values[2:] - values[:-2]) / (2 * dt)


def test_paper_reference_is_triangular_and_synchronised():
    lspb = LSPB([0, 0], [2.0, 1.5], 3.0, 4.0)
    # Joint 1 alone: 2 sqrt(D/a) = 2 sqrt(0.5) s; joint 2 keeps a = 4 and lowers its cruise speed.
    assert lspb.duration == pytest.approx(2 * np.sqrt(0.5))
    assert lspb.cruise_velocity[0] == pytest.approx(2 * np.sqrt(0.5) * 2)  # a * T / 2 = 2.83 < 3
    a, T, D = 4.0, lspb.duration, 1.5
    assert lspb.cruise_velocity[1] == pytest.approx((a * T - np.sqrt(a**2 * T**2 - 4 * a * D)) / 2)
    end = lspb.sample(T)
    np.testing.assert_allclose(end.q, [2.0, 1.5], atol=1e-12)
    np.testing.assert_allclose(end.v, 0.0, atol=1e-12)


def test_trapezoid_reaches_cruise_velocity():
    lspb = LSPB([0.0], [10.0], 1.0, 2.0)
    assert lspb.duration == pytest.approx(10.0 / 1.0 + 1.0 / 2.0)
    assert lspb.sample(5.0).v[0] == pytest.approx(1.0)


@pytest.mark.parametrize("profile", [LSPB, Quintic])
def test_limits_and_derivatives(profile):
    start, goal = np.array([0.0, 1.0, -0.5]), np.array([2.0, -1.0, -0.4])
    trajectory = profile(start, goal, [3.0, 2.0, 1.0], [4.0, 6.0, 8.0])
    dt = 1e-4
    t = np.arange(0, trajectory.duration + dt / 2, dt)
    ref = trajectory.sample_many(t)
    assert np.all(np.abs(ref.v) <= np.array([3.0, 2.0, 1.0]) + 1e-9)
    assert np.all(np.abs(ref.a) <= np.array([4.0, 6.0, 8.0]) + 1e-9)
    np.testing.assert_allclose(ref.q[0], start, atol=1e-12)
    np.testing.assert_allclose(ref.q[-1], goal, atol=1e-9)
    np.testing.assert_allclose(finite_difference(ref.q, dt), ref.v[1:-1], atol=1e-3)
    smooth = np.all(np.abs(np.diff(ref.a, axis=0)) < 1e-2, axis=1)  # skip the LSPB's acceleration steps
    inner = smooth[1:] & smooth[:-1]
    np.testing.assert_allclose(finite_difference(ref.v, dt)[inner], ref.a[1:-1][inner], atol=1e-3)


def test_quintic_uses_the_binding_limit():
    quintic = Quintic([0.0], [1.0], 1.0, 100.0)
    peak = np.abs(quintic.sample_many(np.linspace(0, quintic.duration, 2001)).v).max()
    assert peak == pytest.approx(1.0, rel=1e-5)


def test_holds_before_and_after():
    lspb = LSPB([0.0], [1.0], 1.0, 1.0)
    before, after = lspb.sample(-1.0), lspb.sample(lspb.duration + 3.0)
    assert (before.q[0], before.v[0], after.q[0], after.v[0], after.a[0]) == (0.0, 0.0, 1.0, 0.0, 0.0)


def test_longer_duration_is_honoured_and_shorter_rejected():
    lspb = LSPB([0.0], [1.0], 1.0, 1.0, duration=5.0)
    assert lspb.duration == 5.0 and lspb.sample(5.0).q[0] == pytest.approx(1.0)
    with pytest.raises(InvalidReference, match="shorter than"):
        LSPB([0.0], [1.0], 1.0, 1.0, duration=0.5)


def test_piecewise_passes_through_waypoints():
    a = LSPB([0.0, 0.0], [1.0, 0.5], 1.0, 2.0)
    b = Quintic([1.0, 0.5], [0.0, 1.0], 1.0, 2.0)
    path = Piecewise([a, b])
    assert path.duration == pytest.approx(a.duration + b.duration)
    np.testing.assert_allclose(path.sample(a.duration).q, [1.0, 0.5], atol=1e-12)
    np.testing.assert_allclose(path.sample(path.duration).q, [0.0, 1.0], atol=1e-12)
    with pytest.raises(InvalidReference, match="does not start where"):
        Piecewise([a, Quintic([0.0, 0.0], [1.0, 1.0], 1.0, 1.0)])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"max_velocity": 0.0}, "max_velocity must be > 0"),
        ({"acceleration": -1.0}, "acceleration must be > 0"),
        ({"max_velocity": [1.0, 2.0, 3.0]}, "one per joint"),
        ({"acceleration": np.nan}, "must be finite"),
    ],
)
def test_bad_limits(kwargs, match):
    args = {"max_velocity": 1.0, "acceleration": 1.0, **kwargs}
    with pytest.raises(InvalidReference, match=match):
        LSPB([0.0, 0.0], [1.0, 1.0], args["max_velocity"], args["acceleration"])


def test_goal_outside_joint_limits_is_rejected(scara):
    with pytest.raises(InvalidReference, match=r"goal outside the joint limits: joint1=3 not in \[-2.25, 2.25\]"):
        LSPB([0, 0], [3.0, 0.0], 1.0, 1.0, robot=scara)
    with pytest.raises(InvalidReference, match="scara has 2 joints"):
        Quintic([0, 0, 0], [0, 0, 0], 1.0, 1.0, robot=scara)


@pytest.mark.parametrize("profile", [LSPB, Quintic])
def test_online_sample_matches_batch_sampling(profile):
    trajectory = profile([0.0, 1.0, 0.3], [2.0, -1.0, 0.3], [3.0, 2.0, 1.0], [4.0, 6.0, 8.0])
    times = np.linspace(-0.1, trajectory.duration + 0.1, 97)
    batch = trajectory.sample_many(times)
    for k, t in enumerate(times):
        one = trajectory.sample(t)
        for a, b in zip(one, batch, strict=True):
            np.testing.assert_array_equal(a, b[k])  # bit for bit: a loop sampling online equals a run sampling ahead


def test_piecewise_online_sample_matches_batch():
    path = Piecewise([LSPB([0.0], [1.0], 1.0, 2.0), Quintic([1.0], [-0.5], 1.0, 2.0)])
    times = np.linspace(-0.2, path.duration + 0.2, 53)
    batch = path.sample_many(times)
    for k, t in enumerate(times):
        for a, b in zip(path.sample(t), batch, strict=True):
            np.testing.assert_array_equal(a, b[k])


# ------------------------------------------------------------ closed forms written out by hand
ROOT2 = np.sqrt(2.0)


def paper_reference_by_hand(t):
    """Reference (24) in closed form: T = sqrt(2) s; joint 1 a triangle, joint 2 cruises at sqrt(2)."""
    T = ROOT2
    if t < T / 2:
        j1 = (2 * t**2, 4 * t, 4.0)
    else:
        j1 = (2 - 2 * (T - t) ** 2, 4 * (T - t), -4.0)
    tb = ROOT2 / 4  # joint 2's blend: v_c / a
    if t < tb:
        j2 = (2 * t**2, 4 * t, 4.0)
    elif t <= T - tb:
        j2 = (2 * tb**2 + ROOT2 * (t - tb), ROOT2, 0.0)
    else:
        j2 = (1.5 - 2 * (T - t) ** 2, 4 * (T - t), -4.0)
    return np.array([j1, j2]).T  # rows q, v, a


@pytest.mark.parametrize("t", [1e-3, 0.1, 0.3, 0.5, 0.6, 0.75, 0.9, 1.2, 1.4])
def test_paper_reference_matches_its_closed_form(t):
    lspb = LSPB([0, 0], [2.0, 1.5], 3.0, 4.0)
    expected = paper_reference_by_hand(t)
    for sampled in (lspb.sample(t), Reference(*(x[0] for x in lspb.sample_many([t])))):
        np.testing.assert_allclose(np.array(sampled), expected, rtol=0, atol=1e-12)


def test_quintic_matches_its_polynomial():
    quintic = Quintic([0.0, 1.0], [2.0, 0.0], 10.0, 10.0, duration=2.0)
    quarter = quintic.sample(0.5)  # u = 1/4: s = 10/64 - 15/256 + 6/1024
    s = 10 / 64 - 15 / 256 + 6 / 1024
    np.testing.assert_allclose(quarter.q, [2.0 * s, 1.0 - s], atol=1e-14)
    middle = quintic.sample(1.0)  # u = 1/2: s = 1/2, ds/dt = 1.875 / T, d2s/dt2 = 0
    np.testing.assert_allclose(middle.q, [1.0, 0.5], atol=1e-14)
    np.testing.assert_allclose(middle.v, [2.0 * 1.875 / 2.0, -1.875 / 2.0], atol=1e-14)
    np.testing.assert_allclose(middle.a, 0.0, atol=1e-13)


@pytest.mark.parametrize("profile", [LSPB, Quintic])
def test_sample_and_sample_many_agree_exactly_at_the_ends(profile):
    trajectory = profile([0.0, 1.0], [2.0, -1.0], [3.0, 2.0], [4.0, 6.0])
    T = trajectory.duration
    for t in (0.0, T, np.nextafter(T, 0.0), -1e-12, T + 1e-12):
        one, many = trajectory.sample(t), trajectory.sample_many([t])
        for a, b in zip(one, many, strict=True):
            np.testing.assert_array_equal(a, b[0])
    start, end = trajectory.sample(0.0), trajectory.sample(T)
    np.testing.assert_array_equal(start.v, 0.0)
    np.testing.assert_array_equal(end.q, [2.0, -1.0])
    np.testing.assert_array_equal(end.v, 0.0)
    np.testing.assert_array_equal(end.a, 0.0)
    if profile is LSPB:  # at t = 0 the move is starting: the first blend's acceleration
        np.testing.assert_allclose(start.a, [4.0, -6.0], rtol=1e-12)


def test_piecewise_joins_sample_the_next_segment():
    a = LSPB([0.0], [1.0], 1.0, 2.0)
    b = LSPB([1.0], [0.0], 1.0, 3.0)
    path = Piecewise([a, b])
    join = path.sample(a.duration)
    np.testing.assert_allclose(join.q, [1.0])
    np.testing.assert_allclose(join.a, [-3.0])  # b's first blend, right-continuous like a segment alone
    for x, y in zip(join, path.sample_many([a.duration]), strict=True):
        np.testing.assert_array_equal(x, y[0])


@pytest.mark.parametrize("t", [np.nan, np.inf, "0.1", None])
def test_time_must_be_a_finite_number(t):
    lspb = LSPB([0.0], [1.0], 1.0, 1.0)
    with pytest.raises(InvalidReference, match="time must be"):
        lspb.sample(t)
    with pytest.raises(InvalidReference, match="times must be"):
        lspb.sample_many([0.0, np.nan] if t is not None else [[0.0]])


def test_numpy_time_types_are_accepted():
    lspb = LSPB([0.0], [1.0], 1.0, 1.0)
    np.testing.assert_array_equal(lspb.sample(np.float32(0.5)).q, lspb.sample(0.5).q)


@pytest.mark.parametrize("kind", [LSPB, Quintic])
@pytest.mark.parametrize("duration", [None, 2.0])
def test_a_zero_length_move_is_a_hold_of_the_given_duration(kind, duration):
    # Defined, not refused (a hold is how a regulation run is given): it lasted 1e-12 s before.
    hold = kind([0.3, -0.2], [0.3, -0.2], 1.0, 1.0, duration=duration)
    assert hold.duration == (0.0 if duration is None else duration)
    times = np.array([-1.0, 0.0, 1.0, 3.0])
    ref = hold.sample_many(times)
    np.testing.assert_array_equal(ref.q, np.tile([0.3, -0.2], (4, 1)))
    assert not ref.v.any() and not ref.a.any()
    for t in times:
        one = hold.sample(t)
        np.testing.assert_array_equal(one.q, [0.3, -0.2])
        assert not one.v.any() and not one.a.any()


@pytest.mark.parametrize("duration", [math.nan, "5", True])
def test_a_duration_that_is_not_a_number_is_refused(duration):
    with pytest.raises(InvalidReference, match="duration must be a finite number"):
        LSPB([0.0], [1.0], 1.0, 1.0, duration=duration)
