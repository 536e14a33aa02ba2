"""The ROS driver: ``sensor_msgs/JointState`` in, ``std_msgs/Float64MultiArray`` efforts out.

It implements the control loop's :class:`~scara_pin.loop.Driver` protocol on an rclpy node:
:meth:`RosDriver.read` spins the node's executor until a usable joint state arrives (so the
subscription's callback, the law and the publish run in one thread, without a hand-over between
threads), :meth:`RosDriver.write` publishes the torque in the effort controller's joint order.

QoS, in one place (:func:`state_qos`, :func:`command_qos`):

* joint states: best effort, keep last 1. The loop wants the newest state and never a late
  retransmission of an old one; a best-effort subscription matches both the reliable publisher of
  ros2_control's ``joint_state_broadcaster`` and a best-effort one.
* commands: reliable, keep last 10, volatile. ``forward_command_controller`` (the base of
  ``JointGroupEffortController``) subscribes reliably, and a best-effort publisher never matches a
  reliable subscription. Depth 10, not 1: with depth 1 a command not yet delivered is replaced by
  the next one (measured: the last law torque lost to the final zero written right after it), and
  the lockstep arm must get every command; ros2_control keeps the newest of those it receives.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..errors import InvalidArgument, ScaraPinError
from ..robot import Robot
from .messages import CommandPacker, DropCounter, JointState, JointStateReader, StampClock, StateGaps

__all__ = [
    "NoJointStates",
    "RosDriver",
    "check_topic_name",
    "command_qos",
    "make_executor",
    "publishers_on",
    "state_qos",
]

RATE_CHECK_GAPS = 20
"""States read before the driver says whether they come at the control period (a stream's rate settles)."""


class NoJointStates(ScaraPinError, TimeoutError):
    """No usable joint state came within the time the user allowed."""


def state_qos():
    """The joint-state subscription's QoS: best effort, keep last 1 (see the module's notes)."""
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)


def command_qos():
    """The command publisher's QoS: reliable, keep last 10, volatile (ros2_control subscribes reliably)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=10,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )


def published_state_qos():
    """What a ``joint_state_broadcaster`` publishes with (the simulated arm's): reliable, keep last 10."""
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE)


EXECUTORS = ("events", "single-threaded")


def make_executor(kind: str, context=None):
    """The executor: rclpy's EventsExecutor (``"events"``, the faster) or its SingleThreadedExecutor."""
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    from rclpy.executors import SingleThreadedExecutor

    return SingleThreadedExecutor(context=context)


def check_topic_name(option: str, name: str, node_name: str) -> str:
    """``name`` expanded for the node ``node_name`` (``~`` and substitutions), or InvalidArgument naming the option.

    rclpy's own validation, before any node exists: a bad name is one line at start-up, not a
    traceback from ``create_subscription`` (or, for a topic subscribed later, mid-run).
    """
    from rclpy.exceptions import NameValidationException
    from rclpy.expand_topic_name import expand_topic_name
    from rclpy.validate_full_topic_name import validate_full_topic_name
    from rclpy.validate_topic_name import validate_topic_name

    try:
        validate_topic_name(name)
        full = expand_topic_name(name, node_name, "/")
        validate_full_topic_name(full)
    except (NameValidationException, ValueError) as exc:
        reason = str(exc).splitlines()[0].removeprefix("Invalid topic name: ").rstrip(":")
        reason = reason.split(", at /")[0]  # rcl's source location
        raise InvalidArgument(f"{option} {name!r} is not a valid ROS 2 topic name: {reason}") from None
    return full


def publishers_on(node, topic: str) -> list[str]:
    """The nodes (``namespace/name``) of every publisher on ``topic`` the graph knows, this node's included."""
    return [f"{info.node_namespace.rstrip('/')}/{info.node_name}" for info in node.get_publishers_info_by_topic(topic)]


class RosDriver:
    """The control loop's driver over ROS topics.

    Args:
        node: the rclpy node the subscription and publisher belong to.
        executor: the executor that spins ``node`` (:meth:`read` spins it).
        robot: the controller's model (its joints, and the configuration of continuous joints).
        control_period: the period of the states [s] (stamps to ticks: a jump of more than one
            tick is a lost state).
        measures_velocity: False when the loop estimates velocities (messages without velocities
            are then used); True drops them.
        command_joints: the effort controller's joints in its order (default: the model's).
        state_topic: the joint states' topic.
        command_topic: the effort commands' topic.
        report: where a dropped message's reason goes, once per reason, and the one warning that the
            states come slower than the control period.
        clock: the monotonic clock [s] (for the read's timeout).
    """

    def __init__(
        self,
        node,
        executor,
        robot: Robot,
        *,
        control_period: float,
        measures_velocity: bool = True,
        command_joints: Sequence[str] | None = None,
        state_topic: str = "/joint_states",
        command_topic: str = "/effort_controller/commands",
        report: Callable[[str], Any] | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        from sensor_msgs.msg import JointState as JointStateMessage
        from std_msgs.msg import Float64MultiArray

        self.robot = robot
        self.joint_names = robot.joint_names
        self.measures_velocity = bool(measures_velocity)
        self.drops = DropCounter(report)
        self.reader = JointStateReader(robot.joint_names, needs_velocity=self.measures_velocity, drops=self.drops)
        self.packer = CommandPacker(robot.joint_names, command_joints)
        self.stamps = StampClock(control_period)
        self._node = node
        self._executor = executor
        self._clock = clock
        self._newest: JointState | None = None
        self._message = Float64MultiArray()
        self.received = 0  # usable states that arrived
        self.superseded = 0  # usable states a newer one replaced before the loop read them
        self.gaps = StateGaps()  # the ticks between states read: the stream's rate and what it lost
        self._rate_checked = False
        self._report = report
        self.written = 0
        self.last_command: list[float] | None = None
        self.first_state: JointState | None = None
        self.arrival: list[float] = []  # monotonic time each state read arrived (for latency figures)
        self.write_times: list[float] = []  # monotonic time of each write
        self.stamps_read: list[int] = []  # the stamp [ns] of each state read
        self.written_values: list[np.ndarray] = []  # each torque written (the model's order)
        self.answered: list[int] = []  # per write, the index of the state read it answers (-1: none)
        self._answering = -1
        self._arrived_at = 0.0
        self._read_at: float | None = None
        self.overruns = 0  # writes later than a control period after their read returned
        self.last_stamp: int | None = None  # the stamp of the last state read [ns]
        self.on_write: Callable[[np.ndarray], Any] | None = None
        self._period = float(control_period)
        self.subscription = node.create_subscription(JointStateMessage, state_topic, self._on_state, state_qos())
        self.publisher = node.create_publisher(Float64MultiArray, command_topic, command_qos())

    def _on_state(self, message) -> None:
        stamp = message.header.stamp
        state = self.reader.read(message.name, message.position, message.velocity, stamp.sec, stamp.nanosec)
        if state is None:
            return
        self.received += 1
        if self._newest is not None:
            self.superseded += 1
        self._newest = state
        self._arrived_at = self._clock()
        if self.first_state is None:
            self.first_state = state

    def wait_for_state(self, timeout: float) -> JointState | None:
        """Spin until a usable state is waiting (it stays for :meth:`read`) or ``timeout`` [s] passed."""
        deadline = self._clock() + timeout
        while self._newest is None:
            remaining = deadline - self._clock()
            if remaining <= 0:
                return None
            self._executor.spin_once(timeout_sec=remaining)
        return self._newest

    def read(self, timeout: float):
        """The newest usable state not read before, waiting up to ``timeout`` [s]; None if none came.

        Its time is the stamp's, in seconds since the first state's stamp (exact on the tick grid).
        """
        from ..loop import Measurement

        if self._newest is None:
            self._executor.spin_once(timeout_sec=0.0)  # whatever is already waiting
            if self.wait_for_state(timeout) is None:
                return None
        state, self._newest = self._newest, None
        assert state is not None  # the loop above waited for one
        self.gaps.add(self.stamps.tick(state.stamp))
        if not self._rate_checked and self.gaps.gaps >= RATE_CHECK_GAPS:
            self._rate_checked = True
            self._check_rate()
        self.last_stamp = state.stamp
        self.stamps_read.append(state.stamp)
        self.arrival.append(self._arrived_at)
        self._read_at = self._clock()
        self._answering = len(self.stamps_read) - 1
        q = self.robot.configuration(state.position) if self.robot.has_continuous else state.position
        return Measurement(self.stamps.seconds(state.stamp), q, state.velocity)

    @property
    def lost(self) -> int:
        """States lost: gaps longer than the stream's own period (:class:`~scara_pin.ros.messages.StateGaps`)."""
        return self.gaps.lost

    @property
    def state_rate(self) -> float | None:
        """The rate the states come at, from their stamps [Hz] (None before two states)."""
        stride = self.gaps.stride
        return None if stride is None else 1.0 / (stride * self._period)

    def _check_rate(self) -> None:
        stride = self.gaps.stride
        if stride is not None and stride > 1 and self._report is not None:
            self._report(
                f"joint states come every {stride} control periods ({self.state_rate:g} Hz) while the controller "
                f"runs at {1 / self._period:g} Hz: the law ticks at the states' rate, with gains for "
                f"{self._period:g} s; give --control-period {stride * self._period:g} to match"
            )

    def write(self, torque: np.ndarray) -> None:
        """Publish ``torque`` (the model's order) as the effort controller's command."""
        self._message.data = self.packer.pack(torque)
        self.publisher.publish(self._message)
        now = self._clock()
        self.write_times.append(now)
        self.written_values.append(np.array(torque, dtype=float))
        self.answered.append(self._answering)
        self._answering = -1
        if self._read_at is not None:
            self.overruns += now - self._read_at > self._period
            self._read_at = None
        self.written += 1
        self.last_command = list(self._message.data)
        if self.on_write is not None:
            self.on_write(torque)

    def flush(self, timeout: float = 1.0) -> bool:
        """Wait until every subscriber acknowledged the last command (reliable); False on timeout."""
        from rclpy.duration import Duration

        return bool(self.publisher.wait_for_all_acked(Duration(nanoseconds=int(timeout * 1e9))))

    def statistics(self) -> dict[str, Any]:
        """What the driver counted, for the log's metadata."""
        return {
            "states_received": self.received,
            "states_superseded": self.superseded,
            "ticks_lost": self.lost,
            "state_rate_hz": self.state_rate,
            "commands_written": self.written,
            "overruns": self.overruns,
            "dropped": self.drops.as_dict(),
            "command_joints": list(self.packer.command_joints),
        }
