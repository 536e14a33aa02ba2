"""The ROS-free half of scara_pin.ros: names, stamps, command packing, transport choice, JointTrajectory.

None of these tests needs rclpy: messages are read through their fields, stand-ins are SimpleNamespaces.
"""

import math
import re
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from scara_pin.errors import InvalidArgument, InvalidReference, UnknownJoint
from scara_pin.ros import CommandPacker, Drop, DropCounter, JointStateReader, StampClock, stamp_nanoseconds
from scara_pin.ros.dds import LOOPBACK_PROFILE, check_loopback, configure_transport
from scara_pin.trajectories import Reference, TimedPoints

NAMES = ("shoulder", "elbow", "wrist")


def reader(needs_velocity=True, reports=None):
    drops = DropCounter(None if reports is None else reports.append)
    return JointStateReader(NAMES, needs_velocity=needs_velocity, drops=drops)


def test_joint_states_are_matched_by_name_and_other_joints_ignored():
    r = reader()
    state = r.read(
        ["gripper", "wrist", "shoulder", "elbow"], [9.0, 0.3, 0.1, 0.2], [-9.0, -0.3, -0.1, -0.2], 5, 250_000_000
    )
    np.testing.assert_array_equal(state.position, [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(state.velocity, [-0.1, -0.2, -0.3])
    assert state.stamp == 5_250_000_000
    # Another order in the next message is followed too.
    state = r.read(["elbow", "shoulder", "wrist"], [2.0, 1.0, 3.0], [0.0, 0.0, 0.0], 5, 260_000_000)
    np.testing.assert_array_equal(state.position, [1.0, 2.0, 3.0])


@pytest.mark.parametrize(
    ("names", "position", "velocity", "reason"),
    [
        (["shoulder", "elbow"], [0.0, 0.0], [0.0, 0.0], Drop.MISSING_JOINT),
        (list(NAMES), [0.0, 0.0], [0.0, 0.0, 0.0], Drop.WRONG_LENGTH),
        (list(NAMES), [0.0, 0.0, 0.0], [0.0, 0.0], Drop.WRONG_LENGTH),
        (list(NAMES), [0.0, math.nan, 0.0], [0.0, 0.0, 0.0], Drop.NOT_FINITE),
        (list(NAMES), [0.0, 0.0, 0.0], [0.0, 0.0, math.inf], Drop.NOT_FINITE),
        (list(NAMES), [0.0, 0.0, 0.0], [], Drop.NO_VELOCITY),
    ],
)
def test_unusable_joint_states_are_dropped_counted_and_reported_once(names, position, velocity, reason):
    reports = []
    r = reader(reports=reports)
    for nanosec in (1, 2, 3):
        assert r.read(names, position, velocity, 0, nanosec) is None
    assert r.drops.counts == {reason: 3}
    assert len(reports) == 1 and reason.value in reports[0]


def test_a_non_finite_value_of_an_ignored_joint_does_not_drop_the_state():
    r = reader()
    state = r.read([*NAMES, "gripper"], [0.1, 0.2, 0.3, math.nan], [0.0, 0.0, 0.0, math.nan], 0, 1)
    assert state is not None and r.drops.total == 0


def test_positions_only_are_used_when_the_loop_estimates_velocity():
    state = reader(needs_velocity=False).read(list(NAMES), [0.1, 0.2, 0.3], [], 0, 1)
    assert state.velocity is None


def test_stamps_must_advance_and_be_valid():
    r = reader()
    assert r.read(list(NAMES), [0.0] * 3, [0.0] * 3, 2, 0) is not None
    assert r.read(list(NAMES), [0.0] * 3, [0.0] * 3, 2, 0) is None  # the same stamp again
    assert r.read(list(NAMES), [0.0] * 3, [0.0] * 3, 1, 999_999_999) is None  # older
    assert r.read(list(NAMES), [0.0] * 3, [0.0] * 3, 2, 1_000_000_000) is None  # nanoseconds out of range
    assert r.drops.counts == {Drop.OLD_STAMP: 2, Drop.BAD_STAMP: 1}
    with pytest.raises(InvalidArgument, match="invalid stamp"):
        stamp_nanoseconds(-1, 0)


def test_commands_are_packed_in_the_effort_controllers_order_and_back():
    packer = CommandPacker(NAMES, ["wrist", "shoulder", "elbow"])
    assert packer.pack(np.array([1.5, -2.0, 3.25])) == [3.25, 1.5, -2.0]
    np.testing.assert_array_equal(packer.unpack([3.25, 1.5, -2.0]), [1.5, -2.0, 3.25])
    assert CommandPacker(NAMES).pack(np.array([1.0, 2.0, 3.0])) == [1.0, 2.0, 3.0]


@pytest.mark.parametrize(
    ("joints", "error", "match"),
    [
        (["shoulder", "elbow", "gripper"], UnknownJoint, "gripper"),
        (["shoulder", "elbow"], InvalidArgument, "leave out model joint"),
        (["shoulder", "elbow", "wrist", "wrist"], InvalidArgument, "repeat"),
    ],
)
def test_command_joints_are_checked(joints, error, match):
    with pytest.raises(error, match=match):
        CommandPacker(NAMES, joints)


@pytest.mark.parametrize("torque", [[1.0, 2.0], [1.0, math.nan, 0.0], [1.0, 2.0, math.inf]])
def test_a_command_of_the_wrong_size_or_not_finite_is_refused(torque):
    with pytest.raises(InvalidArgument):
        CommandPacker(NAMES).pack(np.array(torque))
    with pytest.raises(InvalidArgument):
        CommandPacker(NAMES).unpack(torque)


@pytest.mark.parametrize("period", [1e-3, 2e-3, 5e-4, 1 / 300, 1 / 1024])
def test_stamps_on_the_grid_give_the_simulations_clock_exactly(period):
    clock = StampClock(period)
    epoch = 1_765_000_000 * 1_000_000_000 + 123_456_789
    ticks = np.arange(0, 200_000, 7)
    stamps = [epoch + round(int(k) * period * 1e9) for k in ticks]
    assert [clock.seconds(s) for s in stamps] == (ticks * period).tolist()  # Simulation: np.arange(n) * period
    assert [clock.tick(s) for s in stamps] == ticks.tolist()


def test_stamps_off_the_grid_keep_their_remainder_and_round_to_the_nearest_tick():
    clock = StampClock(1e-3)
    clock.tick(10_000_000_000)
    assert clock.tick(10_001_499_999) == 1
    assert clock.tick(10_001_500_000) == 2
    assert clock.seconds(10_002_000_300) == 0.0020003  # d / 1e9, correctly rounded
    assert clock.seconds(9_999_000_000) == -1e-3
    with pytest.raises(InvalidArgument):
        StampClock(0.0)


def test_the_default_transport_is_the_loopback_profile():
    env = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_DOMAIN_ID": "42"}
    transport = configure_transport(False, env)
    assert transport.restricted and transport.domain_id == 42
    assert env["FASTDDS_DEFAULT_PROFILES_FILE"] == LOOPBACK_PROFILE
    assert "ROS_AUTOMATIC_DISCOVERY_RANGE" not in env  # it adds a socket on every interface (measured)
    text = open(LOOPBACK_PROFILE).read()
    assert "<useBuiltinTransports>false</useBuiltinTransports>" in text and '<interface name="lo"/>' in text
    assert "multicast" not in text.lower().replace("no multicast", "")


def test_the_network_is_opened_only_on_purpose():
    env = {}
    assert not configure_transport(True, env).restricted and env == {}
    own = {"FASTDDS_DEFAULT_PROFILES_FILE": "/etc/mine.xml"}
    transport = configure_transport(False, own)
    assert not transport.restricted and "/etc/mine.xml" in transport.description
    assert own["FASTDDS_DEFAULT_PROFILES_FILE"] == "/etc/mine.xml"


@pytest.mark.parametrize(
    ("env", "match"),
    [
        ({"ROS_DOMAIN_ID": "233"}, "ROS_DOMAIN_ID"),
        ({"ROS_DOMAIN_ID": "seven"}, "ROS_DOMAIN_ID"),
        ({"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}, "Fast DDS profile"),
    ],
)
def test_bad_transport_settings_are_refused(env, match):
    with pytest.raises(InvalidArgument, match=match):
        configure_transport(False, env)


def test_an_address_outside_loopback_is_refused():
    check_loopback([("udp", "127.0.0.1", 7400), ("udp", "127.0.0.53", 7401)])
    with pytest.raises(InvalidArgument, match=r"0\.0\.0\.0"):
        check_loopback([("udp", "127.0.0.1", 7400), ("udp", "0.0.0.0", 7401)])


def test_importing_the_cli_and_the_ros_package_does_not_import_rclpy():
    code = "import sys, scara_pin, scara_pin.cli, scara_pin.ros, scara_pin.ros.dds; print('rclpy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


@pytest.mark.parametrize("command", ["ros-controller", "ros-sim"])
def test_without_rclpy_the_commands_name_the_extra(command, monkeypatch, capsys):
    from scara_pin.cli import main

    monkeypatch.setitem(sys.modules, "rclpy", None)  # import rclpy raises ImportError
    assert main([command]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and 'pip install "scara_pin[ros]"' in err


# ---- timed points: independent truth is a polynomial the interpolant must reproduce exactly ----


def polynomial(coefficients, t):
    c = np.asarray(coefficients, dtype=float)
    powers = np.arange(c.size)
    q = (c * t[:, None] ** powers).sum(axis=1)
    v = (c[1:] * powers[1:] * t[:, None] ** (powers[1:] - 1)).sum(axis=1)
    a = (c[2:] * powers[2:] * (powers[2:] - 1) * t[:, None] ** (powers[2:] - 2)).sum(axis=1)
    return q, v, a


@pytest.mark.parametrize(
    ("order", "coefficients"),
    [(1, [0.4, -1.3]), (3, [0.1, -0.4, 0.9, -0.6]), (5, [0.1, -0.4, 0.9, 0.3, -0.7, 0.5])],
)
def test_timed_points_reproduce_the_polynomial_of_their_order(order, coefficients):
    knots = np.array([0.0, 0.3, 0.7, 1.2, 1.25])
    q, v, a = polynomial(coefficients, knots)
    given = {1: (None, None), 3: (v, None), 5: (v, a)}[order]
    trajectory = TimedPoints(
        knots, q[:, None] * [1.0, -2.0], *(g if g is None else g[:, None] * [1.0, -2.0] for g in given)
    )
    assert trajectory.order == order and trajectory.duration == 1.25
    times = np.linspace(0.0, 1.2499, 97)
    ref = trajectory.sample_many(times)
    q_true, v_true, a_true = polynomial(coefficients, times)
    np.testing.assert_allclose(ref.q, q_true[:, None] * [1.0, -2.0], atol=1e-13)
    if order > 1:
        np.testing.assert_allclose(ref.v, v_true[:, None] * [1.0, -2.0], atol=1e-12)
    if order > 3:
        np.testing.assert_allclose(ref.a, a_true[:, None] * [1.0, -2.0], atol=2e-10)
    one = trajectory.sample(0.5)
    np.testing.assert_allclose(one.q, trajectory.sample_many([0.5]).q[0], atol=0)


def test_timed_points_hold_before_and_after():
    trajectory = TimedPoints([0.0, 1.0], [[0.0, 1.0], [2.0, 3.0]], [[1.0, 0.0], [0.5, 0.0]])
    before, after = trajectory.sample(-0.5), trajectory.sample(4.0)
    np.testing.assert_array_equal(before.q, [0.0, 1.0])
    np.testing.assert_array_equal(after.q, [2.0, 3.0])
    np.testing.assert_array_equal(after.v, [0.0, 0.0])
    np.testing.assert_array_equal(TimedPoints([0.0], [[1.0, 2.0]]).sample(3.0).q, [1.0, 2.0])


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (([0.0, 1.0, 1.0], [[0.0]] * 3), "increase"),
        (([0.5, 1.0], [[0.0], [1.0]]), "start at 0"),
        (([0.0, 1.0], [[0.0], [1.0], [2.0]]), "one row per time"),
        (([0.0, 1.0], [[0.0], [math.nan]]), "finite"),
        (([0.0, 1.0], [[0.0], [1.0]], None, [[0.0], [0.0]]), "need velocities"),
        (([0.0, 1.0], [[0.0], [1.0]], [[0.0, 1.0], [0.0, 1.0]]), "shape"),
    ],
)
def test_timed_points_refuse_bad_points(args, match):
    with pytest.raises(InvalidReference, match=match):
        TimedPoints(*args)


# ---- JointTrajectory messages through their fields ----


def duration(seconds):
    sec = math.floor(seconds)
    return SimpleNamespace(sec=sec, nanosec=round((seconds - sec) * 1e9))


def trajectory_message(names, points, stamp=(0, 0)):
    return SimpleNamespace(
        joint_names=names,
        header=SimpleNamespace(stamp=SimpleNamespace(sec=stamp[0], nanosec=stamp[1])),
        points=[
            SimpleNamespace(
                positions=p.get("positions", []),
                velocities=p.get("velocities", []),
                accelerations=p.get("accelerations", []),
                time_from_start=duration(p["t"]),
            )
            for p in points
        ],
    )


@pytest.fixture(scope="module")
def scara():
    from scara_pin.robot import load_robot

    return load_robot("scara")


def test_a_joint_trajectory_is_matched_by_name_and_joined_from_the_reference(scara):
    from scara_pin.ros.controller import trajectory_from_message

    names = list(reversed(scara.joint_names))
    message = trajectory_message(
        names,
        [
            {"t": 0.5, "positions": [0.2, 0.1], "velocities": [0.0, 0.0]},
            {"t": 1.5, "positions": [0.4, 0.3], "velocities": [0.0, 0.0]},
        ],
        stamp=(3, 0),
    )
    here = Reference(np.array([0.05, -0.05]), np.array([0.1, 0.0]), np.zeros(2))
    start, trajectory = trajectory_from_message(message, scara, lambda stamp: (stamp * 1e-9 - 2.0, here))
    assert start == 1.0
    assert trajectory.order == 3
    np.testing.assert_allclose(trajectory.sample(0.0).q, here.q)
    np.testing.assert_allclose(trajectory.sample(0.0).v, [0.1, 0.0])
    np.testing.assert_allclose(trajectory.sample(0.5).q, [0.1, 0.2])  # the model's order
    np.testing.assert_allclose(trajectory.sample(1.5).q, [0.3, 0.4])


@pytest.mark.parametrize(
    ("names", "points", "match"),
    [
        (["joint1"], [{"t": 0.0, "positions": [0.0]}], "missing"),
        (["joint1", "joint2", "joint9"], [{"t": 0.0, "positions": [0.0, 0.0, 0.0]}], "unknown"),
        (["joint1", "joint2"], [], "no points"),
        (["joint1", "joint2"], [{"t": 0.0, "positions": [0.0]}], "positions for 2 joints"),
        (["joint1", "joint2"], [{"t": 0.0, "velocities": [0.0, 0.0]}], "positions"),
        (["joint1", "joint2"], [{"t": 0.0, "positions": [0.0, 9.0]}], "outside"),
        (
            ["joint1", "joint2"],
            [{"t": 0.0, "positions": [0.0, 0.0], "velocities": [0.0, 0.0]}, {"t": 1.0, "positions": [0.1, 0.1]}],
            "every point or at none",
        ),
        (["joint1", "joint2"], [{"t": 1.0, "positions": [0.0, 0.0]}, {"t": 0.5, "positions": [0.1, 0.1]}], "increase"),
    ],
)
def test_a_bad_joint_trajectory_is_refused_with_the_reason(scara, names, points, match):
    from scara_pin.ros.controller import trajectory_from_message

    here = Reference(np.zeros(2), np.zeros(2), np.zeros(2))
    with pytest.raises(InvalidReference, match=match):
        trajectory_from_message(trajectory_message(names, points), scara, lambda stamp: (0.0, here))


def test_the_followed_reference_holds_then_follows_each_trajectory_from_its_start(scara):
    from scara_pin.ros.controller import FollowedTrajectory

    followed = FollowedTrajectory(scara, np.array([0.1, 0.2]))
    np.testing.assert_array_equal(followed.sample(5.0).q, [0.1, 0.2])
    first = TimedPoints([0.0, 1.0], [[0.1, 0.2], [0.5, 0.6]])
    followed.follow(2.0, first)
    np.testing.assert_array_equal(followed.sample(1.9).q, [0.1, 0.2])
    np.testing.assert_allclose(followed.sample(2.5).q, [0.3, 0.4])
    followed.follow(2.5, TimedPoints([0.0, 1.0], [[0.3, 0.4], [0.0, 0.0]]))
    np.testing.assert_allclose(followed.sample(2.4).q, first.sample(0.4).q)
    np.testing.assert_allclose(followed.sample(3.0).q, [0.15, 0.2])
    np.testing.assert_allclose(followed.sample(9.0).q, [0.0, 0.0])
    assert followed.duration == 3.5


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["ros-controller", "--command-joints", "joint1,elbow"], "elbow"),
        (["ros-controller", "--command-joints", "joint1"], "leave out"),
        (["ros-controller", "--stale-periods", "0"], "stale-periods"),
        (["ros-controller", "--diagnostics-rate", "0"], "diagnostics-rate"),
        (["ros-controller", "--start-tolerance", "nan"], "start-tolerance"),
        (["ros-controller", "--duration", "inf"], "duration"),
        (["ros-controller", "--wait-for-states", "-1"], "wait-for-states"),
        (["ros-controller", "--out", "run.csv"], r"\.npz"),
        (["ros-controller", "--robot", "pandaa"], "pandaa"),
        (["ros-controller", "--estimator", "psychic"], "estimator"),
        (["ros-sim", "--rate", "0"], "rate"),
        (["ros-sim", "--rate", "nan"], "rate"),
        (["ros-sim", "--duration", "-1"], "duration"),
        (["ros-sim", "--command-joints", "joint2,joint1,joint2"], "repeat"),
        (["ros-sim", "--out", "/no/such/folder/arm.npz"], "does not exist"),
    ],
)
def test_bad_ros_options_are_one_line_before_any_node(argv, match, capsys):
    pytest.importorskip("rclpy", reason="the commands check rclpy first")
    from scara_pin.cli import main

    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("scara-pin: error:")
    assert re.search(match, err), err
    assert "rclpy" not in sys.modules or not _rclpy_initialised()


def _rclpy_initialised() -> bool:
    import rclpy

    return rclpy.ok()


@pytest.mark.parametrize(
    ("ticks", "stride", "lost"),
    [
        (range(0, 40, 2), 2, 0),  # 500 Hz states on a 1 kHz loop: every other tick, nothing lost
        ([0, 2, 4, 8, 10, 12, 14], 2, 1),  # one 500 Hz state missing
        ([0, 1, 2, 3, 6, 7, 8], 1, 2),  # at the control rate, two missing
        ([0, 3, 6, 9, 15, 18], 3, 1),  # 333 Hz
        ([0, 1, 1, 2], 1, 0),  # the same tick again is no gap
    ],
)
def test_states_lost_are_counted_against_the_streams_own_rate(ticks, stride, lost):
    from scara_pin.ros.messages import StateGaps

    gaps = StateGaps()
    for tick in ticks:
        gaps.add(tick)
    assert (gaps.stride, gaps.lost) == (stride, lost)


@pytest.mark.parametrize(
    ("spec", "expected"),
    [
        (
            "kalman:jerk_density=1e4:position_noise=5e-6,1e-5",
            ("kalman", {"jerk_density": 1e4, "position_noise": [5e-6, 1e-5]}),
        ),
        ("levant:order=2:lipschitz=50", ("levant", {"order": 2, "lipschitz": 50})),
        ("difference", ("difference", {})),
    ],
)
def test_an_estimator_is_given_with_its_parameters_on_the_command(spec, expected):
    from scara_pin.ros.controller import estimator_spec

    assert estimator_spec(spec) == expected


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (
            ["ros-controller", "--state-topic", "1bad"],
            r"--state-topic '1bad' is not a valid ROS 2 topic name: .*number",
        ),
        (["ros-controller", "--command-topic", "a//b"], r"--command-topic 'a//b' is not a valid ROS 2 topic name"),
        (["ros-controller", "--trajectory-topic", "1bad"], r"--trajectory-topic '1bad' is not a valid ROS 2 topic"),
        (["ros-sim", "--state-topic", "x/"], r"--state-topic 'x/' .* must not end with a forward slash"),
        (["ros-sim", "--command-topic", "{bad}"], r"--command-topic '\{bad\}' .* unknown substitution"),
        (["ros-controller", "--delay-ticks", "-1"], r"--delay-ticks must be a whole number >= 0, got -1"),
        (["ros-controller", "--controller", "sta", "--delay-ticks", "-1"], r"--delay-ticks must be a whole number"),
        (["ros-controller", "--delay-ticks", "5"], r"--delay-ticks 5: vs does not predict over a delay .* vs-implicit"),
        (["ros-controller", "--controller", "pid", "--delay-ticks", "1"], r"pid does not predict over a delay"),
        (["ros-controller", "--estimator", "kalman"], r"needs jerk_density .* --estimator kalman:jerk_density="),
        (["ros-controller", "--estimator", "kalman:jerk_density"], r"must be KEY=VALUE, got 'jerk_density'"),
        (["ros-controller", "--estimator", "kalman:jerk_density=x"], r"jerk_density must be numbers, got 'x'"),
        (["ros-controller", "--estimator", "kalman:a=1:a=2"], r"a is given twice"),
        (["ros-controller", "--estimator", "kalman:jerk_density=-1:position_noise=1e-5"], r"jerk_density must be"),
    ],
)
def test_bad_topic_names_delays_and_estimators_are_one_line_before_any_node(argv, match, capsys):
    # Topic names ended in rclpy tracebacks (--trajectory-topic only once the arm connected); -1 and ignored
    # delays were accepted; `--estimator kalman` asked for a TOML table the command cannot take.
    pytest.importorskip("rclpy", reason="the commands check rclpy first")
    from scara_pin.cli import main

    assert main([*argv, "--wait-for-states", "1"] if argv[0] == "ros-controller" else argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("scara-pin: error:")
    assert re.search(match, err), err
    assert "rclpy" not in sys.modules or not _rclpy_initialised()


@pytest.mark.parametrize(
    ("points", "match"),
    [
        # Accepted before: 2 rad in 1 us (the law answered with its full effort), and a malformed duration.
        ([{"t": 1e-6, "positions": [2.0, 1.5]}], r"between points 0 and 1 joint joint1 would move at 2e\+06"),
        (
            [{"t": 1.0, "positions": [0.5, 0.0]}, {"t": 1.01, "positions": [0.5, 1.0]}],
            r"joint joint2 would move at 100",
        ),
    ],
)
def test_a_trajectory_faster_than_the_velocity_limits_is_refused(scara, points, match):
    from scara_pin.ros.controller import trajectory_from_message

    here = Reference(np.zeros(2), np.zeros(2), np.zeros(2))
    with pytest.raises(InvalidReference, match=match):
        trajectory_from_message(trajectory_message(["joint1", "joint2"], points), scara, lambda stamp: (0.0, here))


def test_a_time_from_start_with_nanoseconds_past_a_second_is_refused(scara):
    from scara_pin.ros.controller import trajectory_from_message

    message = trajectory_message(["joint1", "joint2"], [{"t": 1.0, "positions": [0.1, 0.0]}])
    message.points[0].time_from_start.nanosec = 2_000_000_000
    here = Reference(np.zeros(2), np.zeros(2), np.zeros(2))
    with pytest.raises(InvalidReference, match=r"point 0: time_from_start nanoseconds 2000000000 outside"):
        trajectory_from_message(message, scara, lambda stamp: (0.0, here))
