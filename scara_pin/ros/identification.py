"""``scara-pin identify --ros``: the identification moves on a ROS 2 arm, through the ROS driver.

The moves run as any ``ros-controller`` move does: :class:`~scara_pin.loop.ControlLoop` (guards on)
on :class:`~scara_pin.ros.driver.RosDriver`, paced by the joint states, with computed torque on the
nominal model (:func:`scara_pin.identification.record`). The arm must be at rest at the moves'
start (the excitation's centre); each move ends there, and between moves the loop holds the safe
state (gravity and damping). The torque logged is the commanded one: the effort interface reports
no torque that acted (over ROS 2 the drive's delay and lag, if any, are not corrected).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, NamedTuple, cast

from ..robot import Robot
from ..trajectories import Trajectory

__all__ = ["RosIdentifyOptions", "RosRecordings", "record_over_ros"]


class RosIdentifyOptions(NamedTuple):
    """The ROS side of ``identify --ros`` (the CLI's ROS options)."""

    state_topic: str = "/joint_states"
    command_topic: str = "/effort_controller/commands"
    command_joints: tuple[str, ...] | None = None
    allow_network: bool = False
    executor: str = "events"
    wait_for_states: float | None = None  # [s]; None: until a signal
    start_tolerance: float = 0.01  # [rad or m] between the first state and the moves' start


class RosRecordings(NamedTuple):
    """What the moves gave: each one's :class:`~scara_pin.identification.Recording`, or the signal that stopped them."""

    recordings: list
    stopped_by: int | None


def record_over_ros(
    robot: Robot,
    moves: Sequence[Trajectory],
    options: RosIdentifyOptions,
    *,
    control_period: float,
    say: Callable[[str], object] | None = None,
    **loop_options,
) -> RosRecordings:
    """Run ``moves`` one after the other on the ROS 2 arm and record each.

    SIGINT or SIGTERM stops the move running after its tick (the loop writes its final torque);
    the result then names the signal and holds no recording.

    Args:
        robot: the nominal model (the controller's).
        moves: the moves, each starting where the last ended (at rest).
        options: the topics, the transport and the start check.
        control_period: [s].
        say: where the progress lines go (stderr by default).
        loop_options: for :func:`~scara_pin.identification.record` (its gains, ``stale_periods`` ...).

    Raises:
        NoJointStates: no joint state within ``wait_for_states``.
        InvalidReference: the arm is not at the first move's start.
        InvalidArgument: a move tripped a guard (named).
    """
    from ..identification.workflow import record
    from .controller import _check_start, _first_state, _no_states
    from .driver import RosDriver, check_topic_name
    from .messages import CommandPacker
    from .session import Session

    CommandPacker(robot.joint_names, options.command_joints)  # bad joints: one line before ROS starts
    for option, topic in (("--state-topic", options.state_topic), ("--command-topic", options.command_topic)):
        check_topic_name(option, topic, "scara_pin_identify")  # rclpy's rules, before any node exists
    recordings = []
    with Session(
        "scara_pin_identify", allow_network=options.allow_network, executor=options.executor, log=say
    ) as session:
        node = session.node
        driver = RosDriver(
            node,
            session.executor,
            robot,
            control_period=control_period,
            command_joints=options.command_joints,
            state_topic=options.state_topic,
            command_topic=options.command_topic,
            report=node.get_logger().warning,
        )
        session.announce()
        session.say(
            f"scara_pin_identify: {len(moves)} moves on {robot.name}; states on {options.state_topic}, "
            f"commands on {options.command_topic}"
        )
        # The controller's helpers read only the wait and the state topic, which these options have too.
        waiting = cast(Any, options)
        first = _first_state(session, driver, waiting, session.say)
        if first is None:
            if session.signal is not None:
                return RosRecordings([], session.signal)
            _no_states(waiting)
        _check_start(robot, first.position, moves[0].start, options.start_tolerance)
        for index, move in enumerate(moves):
            session.say(f"scara_pin_identify: move {index + 1} of {len(moves)}, {move.duration:g} s")
            recording = record(
                robot,
                driver,
                move,
                control_period=control_period,
                pacing="driver",
                final_torque="safe",
                before_run=lambda loop: setattr(session, "on_signal", loop.stop),
                **loop_options,
            )
            if session.signal is not None:
                driver.flush(1.0)
                return RosRecordings([], session.signal)
            recordings.append(recording)
        driver.flush(1.0)  # the last write (the safe state's hold) reaches the effort controller
    return RosRecordings(recordings, None)
