"""``scara-pin ros-controller``: any controller as a ROS 2 node on ros2_control's effort interface.

The node runs :class:`~scara_pin.loop.ControlLoop` (safety included) with :class:`~scara_pin.ros.driver.RosDriver`:
``sensor_msgs/JointState`` in (joints matched by name), ``std_msgs/Float64MultiArray`` out on
``--command-topic`` in ``--command-joints`` order, paced by the joint states. The reference is
the scenario's move (``--config``), or the ``trajectory_msgs/JointTrajectory`` messages received
on ``--trajectory-topic`` (interpolated through their points from their header stamps, as
``joint_trajectory_controller`` does).

Topics besides those two (relative to the node, ``/scara_pin_controller/...``):

* ``~/diagnostics`` (``std_msgs/String``, JSON, ``--diagnostics-rate`` Hz): sigma, saturated
  joints, the safety state and the last trip, overruns, stale ticks, dropped messages.
* ``~/reset`` (``std_msgs/Empty``): the user's acknowledgement of a trip; the law runs again from
  the next fresh state.

Stopping: SIGINT or SIGTERM ends the loop after its tick, publishes zero torque (and waits for the
reliable publish to be acknowledged), writes ``--out`` and exits 0: a signal is how ROS ends a
node (``ros2 launch`` sends SIGINT), and the log says it was stopped. A signal before the first
joint state exits 130 / 143 with nothing written.
"""

from __future__ import annotations

import collections
import json
import math
import time
from typing import Any, NamedTuple

import numpy as np

from ..errors import InvalidArgument, InvalidReference
from ..trajectories import Reference, TimedPoints, Trajectory
from .messages import NANOSECONDS, CommandPacker, stamp_nanoseconds

__all__ = ["ControllerOptions", "FollowedTrajectory", "estimator_spec", "run_controller", "trajectory_from_message"]


class ControllerOptions(NamedTuple):
    """What ``ros-controller`` is asked to do (the CLI's options)."""

    state_topic: str = "/joint_states"
    command_topic: str = "/effort_controller/commands"
    command_joints: tuple[str, ...] | None = None
    trajectory_topic: str | None = None
    duration: float | None = None  # [s]; None: the scenario's run (the move and its hold), or until a signal
    out: str | None = None
    safe_state: str = "damping"
    stale_periods: int = 3
    estimator: str | None = None
    start_tolerance: float = 0.01  # [rad or m] between the first state and the move's start
    diagnostics_rate: float = 10.0  # [Hz]
    wait_for_states: float | None = None  # [s]; None: until a signal
    allow_network: bool = False
    executor: str = "events"
    delay_ticks: int = 0
    timing: str | None = None


def check_arm_options(*, stale_periods, start_tolerance: float, wait_for_states: float | None) -> None:
    """The watchdog, start check and wait of a node on a ROS 2 arm (``ros-controller``, ``identify --ros``).

    Raises:
        InvalidArgument: a stale count that is not a whole number >= 1, a start tolerance that is
            not finite and >= 0, a wait that is not finite and > 0 (one line each, before any node).
    """
    if isinstance(stale_periods, bool) or not isinstance(stale_periods, int) or stale_periods < 1:
        raise InvalidArgument(f"--stale-periods must be a whole number >= 1, got {stale_periods!r}")
    if not (start_tolerance >= 0 and math.isfinite(start_tolerance)):
        raise InvalidArgument(f"--start-tolerance must be a finite number >= 0, got {start_tolerance}")
    if wait_for_states is not None and not (math.isfinite(wait_for_states) and wait_for_states > 0):
        raise InvalidArgument(f"--wait-for-states must be a finite number > 0 [s], got {wait_for_states!r}")


def run_controller(scenario, options: ControllerOptions, log=None) -> int:
    """Run the node until the move ends, or a signal; 0 when it stopped as asked, 1 after a drive fault.

    The log (``--out``) is written either way: after a fault, up to it (the loop returns it).
    """
    from .driver import check_topic_name
    from .session import Session

    # Names first (rclpy's own validation): a bad one is one line before the model is even loaded.
    topics = {
        "--state-topic": options.state_topic,
        "--command-topic": options.command_topic,
        "--trajectory-topic": options.trajectory_topic,
    }
    for option, topic in topics.items():
        if topic is not None:
            check_topic_name(option, topic, NODE_NAME)
    robot = scenario.controller_robot()  # the URDF's model, or the identified one (--model)
    robot.check_complete(scenario.requirements())
    plan = scenario.plan_reference(robot)
    move = plan.trajectory
    _check_delay_ticks(scenario.controller, options.delay_ticks)
    controller = scenario.build_controller(robot, move, options.delay_ticks)
    period = scenario.control_period
    if options.diagnostics_rate <= 0 or not math.isfinite(options.diagnostics_rate):
        raise InvalidArgument(f"--diagnostics-rate must be a finite number > 0 [Hz], got {options.diagnostics_rate}")
    check_arm_options(
        stale_periods=options.stale_periods,
        start_tolerance=options.start_tolerance,
        wait_for_states=options.wait_for_states,
    )
    estimator = _estimator(options.estimator, robot, period)
    # Everything checkable is checked before ROS starts: bad input is one line, no node made.
    CommandPacker(robot.joint_names, options.command_joints)
    if options.duration is not None and not (math.isfinite(options.duration) and options.duration > 0):
        raise InvalidArgument(f"--duration must be a finite number > 0 [s], got {options.duration!r}")
    if options.safe_state not in ("damping", "zero"):
        raise InvalidArgument(f"unknown safe state {options.safe_state!r}; known: damping, zero")
    if options.trajectory_topic is None:
        duration = options.duration if options.duration is not None else move.duration + scenario.hold
    else:
        duration = options.duration
    with Session(NODE_NAME, allow_network=options.allow_network, executor=options.executor, log=log) as session:
        say = session.say
        from .driver import RosDriver

        node = session.node
        driver = RosDriver(
            node,
            session.executor,
            robot,
            control_period=period,
            measures_velocity=estimator is None,
            command_joints=options.command_joints,
            state_topic=options.state_topic,
            command_topic=options.command_topic,
            report=node.get_logger().warning,
        )
        session.announce()
        say(
            f"scara_pin_controller: {controller.name} on {robot.name} at {1 / period:g} Hz; states on "
            f"{options.state_topic}, commands on {options.command_topic} {list(driver.packer.command_joints)}"
        )
        first = _first_state(session, driver, options, say)
        if first is None:
            return 128 + session.signal if session.signal is not None else _no_states(options)
        _refuse_a_second_controller(session, options.command_topic)
        if options.trajectory_topic is None:
            reference: Trajectory = move
            _check_start(robot, first.position, move.start, options.start_tolerance)
        else:
            reference = FollowedTrajectory(robot, first.position)
        from ..loop import ControlLoop

        loop = ControlLoop(
            controller,
            reference,
            driver,
            control_period=period,
            pacing="driver",
            safe_state=options.safe_state,
            estimator=estimator,
            stale_periods=options.stale_periods,
            give_up_after=None,
            metadata={"scenario": scenario.as_dict(), "reference_time_scale": plan.time_scale},
        )
        session.on_signal = loop.stop
        say(
            "scara_pin_controller: first joint state received; running "
            + (f"{duration:g} s" if duration is not None else "until SIGINT/SIGTERM")
        )
        extras = _Topics(node, loop, driver, reference, options, period, say)
        driver.on_write = extras.after_write
        outcome = loop.run(duration)
        driver.flush(1.0)  # the loop's last write (zero torque) reaches the effort controller
        stopped_by = session.signal
        stats = driver.statistics()
    result = outcome.result
    result.metadata["ros"] = {
        **stats,
        "stopped_by": None if stopped_by is None else _signal_name(stopped_by),
        "executor": options.executor,
        "transport": session.transport.description,
        "trajectories": extras.trajectories,
        "trajectory_rejections": dict(extras.rejections),
        "other_command_publishers": extras.other_publishers,
        "last_command": driver.last_command,
    }
    if options.out:
        _write(options, result, driver)
    say(
        f"scara_pin_controller: {len(result.t)} ticks, {outcome.overruns} overruns, {outcome.stale_ticks} stale, "
        f"{stats['ticks_lost']} states lost, {driver.drops.total} dropped, {len(outcome.trips)} trip(s)"
        + (f", stopped by {_signal_name(stopped_by)}" if stopped_by else "")
        + (f"; log {options.out}" if options.out else "")
    )
    if outcome.fault is not None:  # the log up to the fault is written; the run did not end as asked
        say(f"scara_pin_controller: stopped by a fault of the drive: {outcome.fault.reason}")
        return 1
    return 0


NODE_NAME = "scara_pin_controller"

SETTLE = 0.5
"""[s] After the first state, how long discovery is given to show another publisher on the command topic
(one that shows later is reported by the run's graph watch, once a second)."""


def _check_delay_ticks(law: str, delay_ticks) -> None:
    """Refuse a delay that is not a whole number >= 0, or one the law would ignore.

    Raises:
        InvalidArgument: names the laws that predict over a delay.
    """
    import inspect

    from ..controllers import CONTROLLERS

    if isinstance(delay_ticks, bool) or not isinstance(delay_ticks, int) or delay_ticks < 0:
        raise InvalidArgument(f"--delay-ticks must be a whole number >= 0, got {delay_ticks!r}")
    users = [name for name, cls in CONTROLLERS.items() if "delay_ticks" in inspect.signature(cls).parameters]
    if delay_ticks and law not in users:
        raise InvalidArgument(
            f"--delay-ticks {delay_ticks}: {law} does not predict over a delay and would ignore it; "
            f"the laws that do: {', '.join(users)}"
        )


def _refuse_a_second_controller(session, topic: str) -> None:
    """Refuse to command an arm another publisher already commands (two laws fighting over one arm).

    Raises:
        InvalidArgument: names the other publishers' nodes.
    """
    from .driver import publishers_on

    session.spin_for(SETTLE)  # the first state came: the graph is settling, give it a moment
    publishers = publishers_on(session.node, topic)
    if len(publishers) > 1:
        raise InvalidArgument(
            f"{len(publishers) - 1} other publisher(s) already command {topic} (nodes {publishers}, this one "
            "included): two controllers on one arm fight each other; stop the other, or give another --command-topic"
        )


def _write(options: ControllerOptions, result, driver) -> None:
    from ..files import StagedOutputs
    from ..results import save_npz

    assert options.out is not None  # the caller writes only when asked
    with StagedOutputs() as outputs:
        outputs.stage(options.out, lambda tmp: save_npz(result, tmp))
        if options.timing:

            def timing(tmp: str) -> None:
                with open(tmp, "wb") as handle:
                    np.savez(
                        handle,
                        arrival=np.array(driver.arrival),
                        stamp=np.array(driver.stamps_read, dtype=np.int64),
                        written=np.array(driver.write_times),
                        written_values=np.array(driver.written_values),
                        answered=np.array(driver.answered, dtype=np.int64),
                    )

            outputs.stage(options.timing, timing)


def _signal_name(signum: int) -> str:
    import signal

    return signal.Signals(signum).name


def _no_states(options: ControllerOptions) -> int:
    from .driver import NoJointStates

    raise NoJointStates(f"no usable joint state on {options.state_topic} within {options.wait_for_states} s")


def _first_state(session, driver, options: ControllerOptions, say):
    """Spin until the first usable joint state (kept for the loop's first read), a signal or the wait's end."""
    waited = 0.0
    told = False
    while session.signal is None:
        state = driver.wait_for_state(0.1)
        if state is not None:
            return state
        waited += 0.1
        if not told and waited >= 1.0:
            say(f"scara_pin_controller: waiting for joint states on {options.state_topic}")
            told = True
        if options.wait_for_states is not None and waited >= options.wait_for_states:
            return None
    return None


def _check_start(robot, position: np.ndarray, start: np.ndarray, tolerance: float) -> None:
    """Refuse a move that does not start where the arm is.

    Raises:
        InvalidReference: a joint is farther than ``tolerance`` from the move's start.
    """
    gap = np.abs(np.asarray(position) - start)
    far = np.flatnonzero(gap > tolerance)
    if far.size:
        details = ", ".join(f"{robot.joint_names[i]} at {position[i]:.4g}, start {start[i]:.4g}" for i in far)
        raise InvalidReference(
            f"the arm is not at the move's start (tolerance {tolerance:g}): {details}; move it there first, or give "
            "a --config whose start is where it is, or --start-tolerance"
        )


def _estimator(spec: str | None, robot, period: float):
    """The velocity estimator ``NAME[:KEY=VALUE...]`` for ``robot``, or None (see :func:`estimator_spec`)."""
    if spec is None:
        return None
    from ..estimation import estimator_for

    name, parameters = estimator_spec(spec)
    return estimator_for(robot, name, **parameters)


def estimator_spec(spec: str) -> tuple[str, dict[str, Any]]:
    """``--estimator``'s ``NAME[:KEY=VALUE...]`` as the name and its parameters.

    A value is an integer, a number, or numbers comma-separated (one per joint), e.g.
    ``kalman:jerk_density=1e4:position_noise=5e-6,1e-5`` or ``levant:order=2:lipschitz=50``.

    Raises:
        InvalidArgument: a part that is not ``KEY=VALUE`` with a number, or a key given twice.
    """
    name, *parts = spec.split(":")
    parameters: dict[str, Any] = {}
    for part in parts:
        key, equals, text = part.partition("=")
        key = key.strip()
        if not equals or not key.isidentifier() or not text.strip():
            raise InvalidArgument(f"--estimator {spec!r}: each option after the name must be KEY=VALUE, got {part!r}")
        if key in parameters:
            raise InvalidArgument(f"--estimator {spec!r}: {key} is given twice")
        try:
            values = [int(x) if x.strip().lstrip("+-").isdigit() else float(x) for x in text.split(",")]
        except ValueError:
            raise InvalidArgument(f"--estimator {spec!r}: {key} must be numbers, got {text!r}") from None
        parameters[key] = values[0] if len(values) == 1 else values
    return name.strip(), parameters


class FollowedTrajectory(Trajectory):
    """The reference a trajectory topic gives: a hold until the first trajectory, then each one in turn.

    A trajectory received replaces the one followed from its start time (its header stamp, or
    the time it arrived when the stamp is zero, as ``joint_trajectory_controller`` does). When its
    first point comes after that start, the motion is joined from the reference at the start
    time. Before the first trajectory, and after the last one's end, it holds.

    Args:
        robot: the model (joint names and limits).
        hold: where to hold before the first trajectory (the arm's first measured position).
    """

    def __init__(self, robot, hold: np.ndarray) -> None:
        super().__init__(hold, hold)
        self.robot = robot
        self._pieces: list[tuple[float, Trajectory]] = [(-math.inf, TimedPoints([0.0], [np.array(hold)]))]

    @property
    def duration(self) -> float:
        """When the last trajectory received ends, on the loop's clock [s] (0 before any)."""
        start, piece = self._pieces[-1]
        return 0.0 if start == -math.inf else start + piece.duration

    def follow(self, start: float, trajectory: TimedPoints) -> None:
        """Follow ``trajectory`` from ``start`` [s, the loop's clock] on."""
        self._pieces = [*[piece for piece in self._pieces if piece[0] < start][-1:], (start, trajectory)]

    def sample(self, t: float) -> Reference:
        """The reference at ``t`` [s]: the newest trajectory that has started by then."""
        start, piece = self._piece(t)
        return piece.sample(t - start if start != -math.inf else 0.0)

    def _piece(self, t: float) -> tuple[float, Trajectory]:
        for start, piece in reversed(self._pieces):
            if start <= t:
                return start, piece
        return self._pieces[0]

    def sample_many(self, times) -> Reference:
        """The reference at each of ``times`` [s]."""
        rows = [self.sample(float(t)) for t in np.asarray(times, dtype=float)]
        return Reference(np.array([r.q for r in rows]), np.array([r.v for r in rows]), np.array([r.a for r in rows]))


def trajectory_from_message(message, robot, start_of) -> tuple[float, TimedPoints]:
    """A ``trajectory_msgs/JointTrajectory`` as its start [s, the loop's clock] and its motion from there.

    Joints are matched by name; every model joint must be in the message and only model joints.

    Args:
        message: the message (read through its fields).
        robot: the model.
        start_of: ``start_of(stamp_ns) -> (start, reference at start)``; a stamp of 0 means now. A
            first point after time zero is joined from that reference.

    Raises:
        InvalidReference: what is wrong with the message (names, lengths, times, values, limits).
    """
    names = list(message.joint_names)
    unknown = [n for n in names if n not in robot.joint_names]
    missing = [n for n in robot.joint_names if n not in names]
    if unknown or missing or len(set(names)) != len(names):
        raise InvalidReference(
            f"trajectory joints {names} must be the model's {list(robot.joint_names)} in any order"
            + (f" (unknown {unknown})" if unknown else "")
            + (f" (missing {missing})" if missing else "")
        )
    index = [names.index(n) for n in robot.joint_names]
    points = list(message.points)
    if not points:
        raise InvalidReference("a trajectory with no points")
    try:
        stamp = stamp_nanoseconds(message.header.stamp.sec, message.header.stamp.nanosec)
    except InvalidArgument as exc:
        raise InvalidReference(str(exc)) from None
    start, joined_from = start_of(stamp)
    times = []
    for k, point in enumerate(points):
        sec, nanosec = point.time_from_start.sec, point.time_from_start.nanosec
        if not 0 <= nanosec < NANOSECONDS:
            raise InvalidReference(f"point {k}: time_from_start nanoseconds {nanosec} outside [0, 1e9)")
        times.append(sec + nanosec / NANOSECONDS)
    columns: dict[str, list[np.ndarray | None]] = {"positions": [], "velocities": [], "accelerations": []}
    for field, rows in columns.items():
        for k, point in enumerate(points):
            values = list(getattr(point, field))
            if values and len(values) != len(names):
                raise InvalidReference(f"point {k}: {len(values)} {field} for {len(names)} joints")
            rows.append(np.asarray(values, dtype=float)[index] if values else None)
    given = {field: all(r is not None for r in rows) for field, rows in columns.items()}
    if not given["positions"]:
        raise InvalidReference("every point needs positions")
    for field in ("velocities", "accelerations"):
        if not given[field] and any(r is not None for r in columns[field]):
            raise InvalidReference(f"{field} must be given at every point or at none")
    positions = np.array(columns["positions"])
    velocities = np.array(columns["velocities"]) if given["velocities"] else None
    accelerations = np.array(columns["accelerations"]) if given["accelerations"] and given["velocities"] else None
    if times[0] > 0:
        times = [0.0, *times]
        positions = np.vstack([joined_from.q, positions])
        if velocities is not None:
            velocities = np.vstack([joined_from.v, velocities])
        if accelerations is not None:
            accelerations = np.vstack([joined_from.a, accelerations])
    trajectory = TimedPoints(times, positions, velocities, accelerations, robot=robot)
    _check_speeds(robot, trajectory.times, positions)
    return start, trajectory


def _check_speeds(robot, times: np.ndarray, positions: np.ndarray) -> None:
    """Refuse points the arm cannot follow: between two of them a joint's mean speed above its velocity limit.

    The mean is a lower bound of the peak whatever the interpolation, so this refuses only what is
    certainly too fast (2 rad in 1 us was accepted, and the law answered with its full effort).
    """
    if positions.shape[0] < 2:
        return
    speed = np.abs(np.diff(positions, axis=0)) / np.diff(times)[:, None]
    limit = np.asarray(robot.velocity_limit, dtype=float)
    over = speed > limit
    if over.any():
        k, i = np.argwhere(over)[0]
        raise InvalidReference(
            f"between points {k} and {k + 1} joint {robot.joint_names[i]} would move at {speed[k, i]:.4g} on "
            f"average, above its velocity limit {limit[i]:.4g}"
        )


MAX_REASONS = 20
"""Distinct trajectory rejection reasons said and kept; further ones are counted as ``other``."""


class _Topics:
    """The node's other topics: trajectories in, diagnostics out, reset in."""

    def __init__(self, node, loop, driver, reference, options: ControllerOptions, period: float, say) -> None:
        from std_msgs.msg import Empty, String

        self.node, self.loop, self.driver, self.reference = node, loop, driver, reference
        self.every = max(1, round(1.0 / (options.diagnostics_rate * period)))
        self.trajectories = {"accepted": 0, "rejected": 0}
        self.rejections: collections.Counter[str] = collections.Counter()  # why, per reason
        self.other_publishers: list[str] = []  # the command topic's publishers, when there were several
        self._command_topic = options.command_topic
        self._graph_every = max(1, round(1.0 / period))  # the graph is looked at once a second
        self._message = String()
        self._count = 0
        self._saturated_ticks = 0
        self._limit = np.asarray(loop.controller.robot.effort_limit)
        self._reported = None
        self._say = say
        self.diagnostics = node.create_publisher(String, "~/diagnostics", 10)
        node.create_subscription(Empty, "~/reset", self._on_reset, 10)
        if options.trajectory_topic is not None:
            from trajectory_msgs.msg import JointTrajectory

            node.create_subscription(JointTrajectory, options.trajectory_topic, self._on_trajectory, 10)

    def _look_for_other_publishers(self) -> None:
        from .driver import publishers_on

        publishers = publishers_on(self.node, self._command_topic)
        if len(publishers) > 1 and not self.other_publishers:  # said once, at once; the run goes on
            self._say(
                f"scara_pin_controller: warning: {len(publishers) - 1} other publisher(s) appeared on "
                f"{self._command_topic} (nodes {publishers}, this one included): two controllers command this arm"
            )
        if len(publishers) > max(1, len(self.other_publishers)):  # the most seen at once (a name may be unknown)
            self.other_publishers = publishers

    def _on_reset(self, message) -> None:
        trip = self.loop.trip
        self.node.get_logger().info(f"reset requested{f' (was: {trip})' if trip else ' (no trip)'}")
        self.loop.reset_trip()

    def _on_trajectory(self, message) -> None:
        robot = self.loop.controller.robot

        def start_of(stamp: int) -> tuple[float, Reference]:
            start = self._now() if stamp == 0 or self.driver.stamps.epoch is None else self.driver.stamps.seconds(stamp)
            return start, self.reference.sample(start)

        try:
            start, trajectory = trajectory_from_message(message, robot, start_of)
        except (InvalidReference, InvalidArgument) as exc:
            self.trajectories["rejected"] += 1
            reason = str(exc)
            if reason not in self.rejections and len(self.rejections) >= MAX_REASONS:
                reason = "other"
            if reason not in self.rejections and reason != "other":  # each reason said once, as it comes
                self.node.get_logger().warning(f"rejecting a trajectory: {reason} (the count is in the log)")
            self.rejections[reason] += 1
            return
        self.reference.follow(start, trajectory)
        self.trajectories["accepted"] += 1
        self.node.get_logger().info(f"following a trajectory of {trajectory.duration:.3g} s from t = {start:.3f} s")

    def _now(self) -> float:
        clock = self.driver.stamps
        return 0.0 if clock.epoch is None or self.driver.last_stamp is None else clock.seconds(self.driver.last_stamp)

    def after_write(self, torque: np.ndarray) -> None:
        trip = self.loop.trip
        if trip is not None and trip is not self._reported:  # said at once, not at the end of the run
            self._reported = trip
            self._say(f"scara_pin_controller: {trip}; safe state until ~/reset")
        self._count += 1
        if np.any(np.abs(torque) >= self._limit):
            self._saturated_ticks += 1
        if self._count % self._graph_every == 0:
            self._look_for_other_publishers()
        if self._count % self.every:
            return
        controller, loop = self.loop.controller, self.loop
        sigma = controller.sigma
        trip = loop.trip
        status: dict[str, Any] = {
            "t": self._now(),
            "safety": "tripped" if trip is not None else "ok",
            "trip": None if trip is None else str(trip),
            "torque": [float(x) for x in torque],
            "saturated": [
                name
                for name, x, m in zip(controller.robot.joint_names, torque, self._limit, strict=True)
                if abs(x) >= m
            ],
            "saturated_ticks": self._saturated_ticks,
            "sigma": None if sigma is None else np.asarray(sigma, dtype=float).tolist(),
            "ticks": self._count,
            "overruns": self.driver.overruns,
            "trajectories": dict(self.trajectories),
            "states_lost": self.driver.lost,
            "dropped": self.driver.drops.as_dict(),
            "time": time.time(),
        }
        self._message.data = json.dumps(status)
        self.diagnostics.publish(self._message)
