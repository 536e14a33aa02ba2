"""Time-optimal (TOPP-RA), jerk-limited (Ruckig) and time-scaled references, checked by RNEA and closed forms."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from scara_pin import load_robot
from scara_pin.errors import InvalidReference
from scara_pin.feasibility import EFFORT_SHARE, effort_demand, speed_scale_to_fit
from scara_pin.planning import VELOCITY_SHARE, check_move, jerk_limited_reference, time_optimal_reference
from scara_pin.trajectories import LSPB
from scara_pin.trajectories.jerk_limited import JerkLimited
from scara_pin.trajectories.path import JointPath, PathTrajectory
from scara_pin.trajectories.scaled import TimeScaled
from scara_pin.trajectories.time_optimal import TimeOptimalLaw

UR5_START = np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.0])


def test_time_optimal_law_is_constant_acceleration_between_grid_points():
    # Path velocity sqrt(2 a u) up to u = 1/2, then down symmetrically: u = a t^2 / 2 (closed form).
    a = 3.0
    grid = np.linspace(0.0, 1.0, 101)
    speed = np.sqrt(2 * a * np.minimum(grid, 1 - grid))
    law = TimeOptimalLaw(grid, speed)
    half = math.sqrt(1.0 / a)  # time to reach u = 1/2
    assert law.duration == pytest.approx(2 * half, rel=1e-12)
    t = np.linspace(0.0, half, 37)
    samples = law.sample_many(t)
    np.testing.assert_allclose(samples.q[:, 0], a * t**2 / 2, atol=1e-12)
    np.testing.assert_allclose(samples.v[:, 0], a * t, atol=1e-12)
    np.testing.assert_allclose(samples.a[:-1, 0], a, atol=1e-9)
    assert law.sample(2 * half + 1).q[0] == 1.0 and law.sample(-1).q[0] == 0.0


@pytest.mark.parametrize(
    ("name", "start", "goal"),
    [("scara", [0.0, 0.0], [2.0, 1.5]), ("ur5", UR5_START, UR5_START + np.array([0.8, 0.5, -0.6, 0.4, 0.9, -1.0]))],
)
def test_time_optimal_move_uses_the_share_and_no_more(load, name, start, goal):
    robot = load(name)
    reference = time_optimal_reference(robot, [JointPath([0.0, 1.0], [start, goal])])
    check = check_move(robot, reference, sample_period=1e-3)
    assert check.effort_share <= EFFORT_SHARE * (1 + 1e-6)
    assert check.velocity_share <= VELOCITY_SHARE * (1 + 1e-6)
    # Optimal: one of the two bounds is met (within the collocation's 1e-3).
    assert max(check.effort_share / EFFORT_SHARE, check.velocity_share / VELOCITY_SHARE) > 1 - 1e-3
    assert check.position_jump < 1e-9 and check.velocity_jump < 1e-3
    np.testing.assert_allclose(reference.sample(reference.duration).q, goal, atol=1e-12)
    # Faster than the LSPB within the same bounds (the LSPB's speed scaled until one bound is met).
    lspb = LSPB(start, goal, robot.velocity_limit, robot.velocity_limit)
    fit, _ = speed_scale_to_fit(robot, lspb, EFFORT_SHARE, VELOCITY_SHARE)
    assert reference.duration < lspb.duration / fit


def test_time_optimal_scara_move_is_faster_than_the_papers(scara):
    reference = time_optimal_reference(scara, [JointPath([0.0, 1.0], [[0.0, 0.0], [2.0, 1.5]])])
    # Joint 1 at 90 % of 3 rad/s or half its 333 N m: 0.81 s, against the paper's LSPB 1.41 s.
    assert reference.duration == pytest.approx(0.8136, abs=2e-3)


def test_gravity_beyond_the_share_has_no_time_optimal_move(load):
    robot = load("ur5")
    with pytest.raises(InvalidReference, match=r"no time-optimal move|torque within"):
        time_optimal_reference(robot, [JointPath([0.0, 1.0], [UR5_START, UR5_START + 0.2])], effort_share=0.05)


def test_speed_scale_to_fit_is_exact_on_the_samples(scara):
    lspb = LSPB([0.0, 0.0], [2.0, 1.5], 3.0, 4.0)
    fit, binding = speed_scale_to_fit(scara, lspb, 0.5, 10.0)  # velocity out of the way: effort binds
    assert binding.startswith("effort of")
    share = check_move(scara, TimeScaled(lspb, fit)).effort_share
    assert share == pytest.approx(0.5, rel=2e-3)
    velocity_fit, binding = speed_scale_to_fit(scara, lspb, 10.0, 1.0)
    assert binding == "velocity of joint1"
    # LSPB peak (triangle): sqrt(a D) = sqrt(4 * 2) rad/s on joint 1, against its 3 rad/s.
    assert velocity_fit == pytest.approx(3.0 / math.sqrt(8.0), rel=1e-3)


def test_time_scaled_is_the_lspb_with_scaled_limits():
    base = LSPB([0.0, 0.0], [2.0, 1.5], 3.0, 4.0)
    fast = TimeScaled(base, 1.7)
    same = LSPB([0.0, 0.0], [2.0, 1.5], 3.0 * 1.7, 4.0 * 1.7**2)
    times = np.linspace(-0.1, 1.0, 57)
    for ours, theirs in zip(fast.sample_many(times), same.sample_many(times), strict=True):
        np.testing.assert_allclose(ours, theirs, atol=1e-12)
    assert fast.duration == pytest.approx(same.duration, rel=1e-12)
    for t in (0.1, 0.3, 0.6):  # the single-sample path of a control loop agrees
        for ours, theirs in zip(fast.sample(t), same.sample(t), strict=True):
            np.testing.assert_allclose(ours, theirs, atol=1e-12)


@pytest.mark.parametrize("speed", [0.0, -1.0, math.nan, math.inf, "2"])
def test_time_scaled_rejects_bad_speeds(speed):
    with pytest.raises(InvalidReference, match="speed scale must be a finite number > 0"):
        TimeScaled(LSPB([0.0], [1.0], 1.0, 1.0), speed)


def test_jerk_limited_long_move_has_the_closed_form_duration():
    # A move long enough to reach v and a: T = D/v + v/a + a/j (seven-segment profile).
    distance, v, a, j = 3.0, 1.2, 2.5, 20.0
    move = JerkLimited([0.0], [distance], v, a, j)
    assert move.duration == pytest.approx(distance / v + v / a + a / j, rel=1e-9)


def test_jerk_limited_bounds_and_straight_line(scara):
    start, goal = np.array([0.0, 0.0]), np.array([2.0, 1.5])
    v, a, j = np.array([3.0, 2.0]), np.array([4.0, 3.0]), np.array([40.0, 25.0])
    move = JerkLimited(start, goal, v, a, j, robot=scara)
    times = np.arange(0.0, move.duration, 1e-4)
    samples = move.sample_many(times)
    assert np.all(np.abs(samples.v) <= v * (1 + 1e-9))
    assert np.all(np.abs(samples.a) <= a * (1 + 1e-9))
    jerk = np.abs(np.diff(samples.a, axis=0)) / 1e-4
    assert np.all(jerk <= j * (1 + 1e-6))
    fraction = (samples.q - start) / (goal - start)  # phase synchronised: one line in joint space
    np.testing.assert_allclose(fraction[:, 0], fraction[:, 1], atol=1e-9)
    np.testing.assert_allclose(move.sample(move.duration).q, goal)
    ref = move.sample(0.4)
    np.testing.assert_allclose(ref.q, samples.q[4000], atol=1e-12)


def test_path_trajectory_is_the_chain_rule(scara):
    # A straight joint line at the pace of a quintic law on u: v = (goal - start) du/dt.
    path = JointPath([0.0, 1.0], [[0.0, 0.0], [2.0, 1.5]])
    law = LSPB([0.0], [1.0], 0.8, 2.0)
    trajectory = PathTrajectory(path, law)
    joint = LSPB([0.0, 0.0], [2.0, 1.5], [1.6, 1.2], [4.0, 3.0])
    times = np.linspace(0.0, trajectory.duration, 41)
    for ours, theirs in zip(trajectory.sample_many(times), joint.sample_many(times), strict=True):
        np.testing.assert_allclose(ours, theirs, atol=1e-12)


SCARA_PATH = JointPath([0.0, 1.0], [[0.0, 0.0], [0.5, 0.5]])


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"effort_share": 2.0}, r"effort_share must be a number in \(0, 1\] .* got 2.0"),
        ({"velocity_share": 5.0}, r"velocity_share must be a number in \(0, 1\] .* got 5.0"),
        ({"effort_share": 0.0}, r"effort_share must be a number in \(0, 1\]"),
        ({"effort_share": math.nan}, r"effort_share must be a number in \(0, 1\]"),
        ({"velocity_share": True}, r"velocity_share must be a number in \(0, 1\]"),
        ({"sample_period": 0.0}, r"sample_period must be a finite number > 0 \[s\], got 0.0"),
        ({"sample_period": -1e-3}, r"sample_period must be a finite number > 0"),
    ],
)
def test_time_optimal_options_outside_their_range_are_refused(scara, options, match):
    # Shares above 1 planned past the URDF's limits; a zero period was a ZeroDivisionError.
    with pytest.raises(InvalidReference, match=match):
        time_optimal_reference(scara, [SCARA_PATH], **options)


def test_a_time_optimal_move_that_does_not_move_is_refused(scara):
    # It was planned as a 0.2 ms "move" of zero length.
    with pytest.raises(InvalidReference, match="needs a path that moves; this one ends where it starts"):
        time_optimal_reference(scara, [JointPath([0.0, 1.0], np.zeros((2, 2)))])


def test_a_time_optimal_move_on_a_joint_with_a_zero_velocity_limit_names_the_joint(scara, tmp_path):
    text = (Path(__file__).parents[1] / "urdf" / "scara.urdf").read_text()
    urdf = tmp_path / "zero_velocity.urdf"
    urdf.write_text(re.sub(r'velocity="[0-9.]+"', 'velocity="0"', text, count=1))
    robot = load_robot(str(urdf))
    path = JointPath([0.0, 1.0], [np.zeros(robot.nv), np.full(robot.nv, 0.2)])
    with pytest.raises(InvalidReference, match=r"velocity limit finite and > 0; joint joint1 has 0"):
        time_optimal_reference(robot, [path])


def test_check_move_refuses_a_zero_sample_period(scara):
    with pytest.raises(InvalidReference, match="sample_period must be a finite number > 0"):
        check_move(scara, LSPB([0.0, 0.0], [1.0, 1.0], 1.0, 1.0), sample_period=0.0)


@pytest.mark.parametrize("speed", [1e-6, 1e-9])
def test_a_move_too_long_to_check_is_refused_before_any_allocation(scara, speed):
    # 1e-6 asked numpy for 10.5 GiB of sample times (1e-9: 10 TiB) before any size check.
    slow = TimeScaled(LSPB([0.0, 0.0], [2.0, 1.5], 3.0, 4.0), speed)
    with pytest.raises(
        InvalidReference, match=r"a move of .* s checked every 0.001 s is .* samples.*larger speed scale"
    ):
        effort_demand(scara, slow)
    with pytest.raises(InvalidReference, match=r"samples"):
        speed_scale_to_fit(scara, slow)


@pytest.mark.parametrize(
    ("limits", "match"),
    [
        # ruckig 0.19's binding has no name for -101 (ErrorTrajectoryDuration): it was a raw ValueError.
        ((1.0, 1.0, 1e-12), r"jerk \[1e-12, 1e-12\].*would last longer than ruckig can synchronise"),
        ((1.0, 1.0, 1e-300), r"ruckig cannot time this move: .* jerk \[1e-300, 1e-300\]"),
        ((1e-300, 1.0, 1.0), r"ruckig cannot time this move: velocity \[1e-300, 1e-300\]"),
        ((1.0, 1.0, 0.0), r"jerk must be > 0"),
    ],
)
def test_jerk_limits_ruckig_cannot_time_are_named(limits, match):
    with pytest.raises(InvalidReference, match=match):
        JerkLimited([0.0, 0.0], [2.0, 1.5], *limits)


def test_the_slowest_jerk_ruckig_times_is_the_closed_form():
    # Far from v and a: the profile is jerk-only, T = (32 D / j)^(1/3); 3.2e3 s is within ruckig's range.
    move = JerkLimited([0.0], [1.0], 1.0, 1.0, 1e-9)
    assert move.duration == pytest.approx((32.0 / 1e-9) ** (1 / 3), rel=1e-6)


@pytest.mark.parametrize("duration", [math.nan, -1.0, "2"])
def test_a_jerk_limited_duration_must_be_a_number_at_least_zero(duration):
    # nan and -1 were silently ignored.
    with pytest.raises(InvalidReference, match="duration must be a finite number >= 0"):
        JerkLimited([0.0], [1.0], 1.0, 1.0, 1.0, duration=duration)


def test_a_jerk_limited_reference_needs_two_points(scara):
    with pytest.raises(InvalidReference, match="needs at least two points"):
        jerk_limited_reference([[0.0, 0.0]], 1.0, 1.0, 1.0, scara)
