"""``scara-pin ros-sim``: the project's plant as a ROS 2 arm, standing in for ros2_control and the hardware.

Every period it publishes the plant's measured state on ``/joint_states`` (stamped with the
state's time) and steps the plant one period under a held command from ``--command-topic``:

* real time (default): until the first command the arm is held where it is (brakes on, as a
  real arm's before its controller starts; it would fall under gravity with zero torque). Then at
  tick ``k`` it publishes the state of ``k T`` and applies the newest command received before
  that, as ros2_control's read-update-write cycle does (a command published in answer to state
  ``k`` acts from tick ``k + 1``: one tick of delay, so a run with every command on time is
  ``simulate --delay 1``; a command later than a period is one more tick of delay, counted as a
  deadline miss). With no new command it holds the last one.
* ``--lockstep``: after publishing state ``k`` it waits for the command answering it and applies
  that over ``[k T, (k + 1) T]``: the loop ``simulate`` runs (no delay), reproducible whatever
  the host's load. The state is published again every :data:`REPUBLISH` seconds while no command
  came (a controller started later gets it; its driver ignores a stamp it has read).

It logs the plant's true state and the applied torque (``--out``, the result file ``view`` reads).
"""

from __future__ import annotations

import collections
import math
import time
from typing import Any, NamedTuple

import numpy as np

from ..errors import InvalidArgument, ScaraPinError
from .messages import NANOSECONDS, CommandPacker, Drop, DropCounter

__all__ = ["NoCommands", "SimOptions", "run_sim"]

REPUBLISH = 0.2
"""[s] In lockstep, the state is published again after this long without a command."""

NODE_NAME = "scara_pin_sim"


class NoCommands(ScaraPinError, TimeoutError):
    """No command came during the run: the arm was held, and there is no log to write."""


class SimOptions(NamedTuple):
    """What ``ros-sim`` is asked to do (the CLI's options)."""

    rate: float | None = None  # [Hz]; None: 1 / the scenario's control period
    lockstep: bool = False
    duration: float | None = None  # [s] of the arm's clock (held time included); None: until SIGINT/SIGTERM
    out: str | None = None
    state_topic: str = "/joint_states"
    command_topic: str = "/effort_controller/commands"
    command_joints: tuple[str, ...] | None = None
    allow_network: bool = False
    executor: str = "events"
    timing: str | None = None  # npz of per-tick monotonic times (the benchmark reads it)


def run_sim(scenario, options: SimOptions, log=None) -> int:
    """Run the simulated arm until ``options.duration`` of plant time or a signal; 0 when stopped as asked."""
    from ..loop import SimulatedDriver
    from .driver import check_topic_name
    from .session import Session

    for option, topic in (("--state-topic", options.state_topic), ("--command-topic", options.command_topic)):
        check_topic_name(option, topic, NODE_NAME)
    robot = scenario.load_robot()
    robot.check_complete(scenario.requirements())
    reference = scenario.plan_reference(robot).trajectory
    spec = scenario.plant_spec(robot)
    plant = spec.build(robot, integrator=scenario.integrator)
    rate = options.rate if options.rate is not None else 1.0 / scenario.control_period
    if not (isinstance(rate, (int, float)) and math.isfinite(rate) and 0 < rate <= 20_000):
        raise InvalidArgument(f"--rate must be in (0, 20000] Hz, got {rate!r}")
    period = 1.0 / rate
    if options.duration is not None and not (math.isfinite(options.duration) and options.duration > 0):
        raise InvalidArgument(f"--duration must be a finite number > 0 [s], got {options.duration!r}")
    packer = CommandPacker(robot.joint_names, options.command_joints)
    driver = SimulatedDriver(
        plant, control_period=period, plant_substeps=scenario.plant_substeps, initial_position=reference.start
    )
    ticks = None if options.duration is None else round(options.duration / period)
    with Session(NODE_NAME, allow_network=options.allow_network, executor=options.executor, log=log) as session:
        arm = _Arm(session, packer, options)
        session.announce()
        session.say(
            f"scara_pin_sim: {robot.name} ({len(robot.joint_names)} joints), "
            f" plant {scenario.plant.get('preset', 'ideal')}"
            f" at {rate:g} Hz, {'lockstep' if options.lockstep else 'real time'}; states on {options.state_topic}, "
            f"commands on {options.command_topic} {list(packer.command_joints)}"
        )
        wall_start = time.perf_counter()
        applied = arm.run(driver, period, ticks)
        wall = time.perf_counter() - wall_start
    if options.out and not applied:
        raise NoCommands(
            f"no command came on {options.command_topic} "
            + ("before the signal" if session.signal is not None else f"in the {options.duration:g} s run")
            + f": the arm was held still, there is no run to log; {options.out} not written"
        )
    result = _true_log(driver, applied, robot, reference, scenario, spec, period, wall, arm.statistics())
    if options.out:
        from ..files import StagedOutputs
        from ..results import save_npz

        with StagedOutputs() as outputs:
            outputs.stage(options.out, lambda tmp: save_npz(result, tmp))
            if options.timing:
                outputs.stage(options.timing, lambda tmp: _save_timing(tmp, arm))
    elif options.timing:
        from ..files import atomic_write

        atomic_write(options.timing, lambda tmp: _save_timing(tmp, arm))
    stats = arm.statistics()
    session.say(
        f"scara_pin_sim: {len(applied)} periods, {stats['commands_received']} commands, "
        f"{stats['deadline_misses']} deadline misses, {stats['commands_dropped']} dropped"
        + (f"; log {options.out}" if options.out else "")
    )
    return 0


class _Arm:
    """The node's topics and the per-tick protocol."""

    def __init__(self, session, packer: CommandPacker, options: SimOptions) -> None:
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray

        from .driver import command_qos, published_state_qos

        self.session = session
        self.node = session.node
        self.packer = packer
        self.options = options
        self.drops = DropCounter(self.node.get_logger().warning, "command")
        self._command: np.ndarray | None = None  # the newest command (real time: held)
        self._queue: collections.deque[np.ndarray] = collections.deque()  # lockstep: each command in turn
        self._fresh = False
        self.received = 0
        self.misses = 0
        self.command_publishers: list[str] = []  # the nodes seen commanding this arm when there were several
        self._told_waiting = False
        self.publish_times: list[float] = []
        self.publish_stamps: list[int] = []
        self.command_times: list[float] = []
        self.command_values: list[np.ndarray] = []
        self.message = JointState()
        self.message.name = list(packer.joint_names)
        self.publisher = self.node.create_publisher(JointState, options.state_topic, published_state_qos())
        self.subscription = self.node.create_subscription(
            Float64MultiArray, options.command_topic, self._on_command, command_qos()
        )

    def _on_command(self, message) -> None:
        try:
            torque = self.packer.unpack(message.data)
        except InvalidArgument as exc:
            wrong_length = len(message.data) != len(self.packer.command_joints)
            self.drops(Drop.WRONG_LENGTH if wrong_length else Drop.NOT_FINITE, str(exc))
            return
        self.command_times.append(time.monotonic())
        self.command_values.append(torque)
        self.received += 1
        self._command = torque
        self._fresh = True
        if self.options.lockstep:
            self._queue.append(torque)

    def _publish(self, measurement, stamp: int, robot) -> None:
        message = self.message
        message.header.stamp.sec, message.header.stamp.nanosec = divmod(stamp, NANOSECONDS)
        position = robot.coordinates(measurement.q) if robot.has_continuous else measurement.q
        message.position = position.tolist()
        message.velocity = [] if measurement.v is None else measurement.v.tolist()
        self.publisher.publish(message)
        self.publish_times.append(time.monotonic())
        self.publish_stamps.append(stamp)

    def run(self, driver, period: float, ticks: int | None) -> list[np.ndarray]:
        """Tick until ``ticks`` periods ran (None: until a signal); the torque applied each period."""
        session, robot = self.session, driver.robot
        applied: list[np.ndarray] = []
        epoch = self.node.get_clock().now().nanoseconds
        if self.options.lockstep:
            self._wait_for_subscriber()
        start = time.monotonic()
        k = 0  # ticks of the arm's clock (stamps); len(applied): periods the plant ran under a command
        braked = None
        while session.signal is None and (ticks is None or k <= ticks):
            measurement = driver.read(0.0) or braked  # None: the plant did not move since the last read
            stamp = epoch + round(k * period * NANOSECONDS)  # on StampClock's grid
            if self.options.lockstep:
                self._publish(measurement, stamp, robot)
                if not self._wait_for_command(measurement, stamp, robot):
                    break
                torque = self._queue.popleft()  # the answer to this state, even if the next one came too
            elif self._command is None:  # brakes on until the first command: the arm stays where it is
                self._publish(measurement, stamp, robot)
                braked = measurement
                k += 1
                self._watch_publishers(k, period)
                self._sleep_until(start + k * period)
                continue
            else:
                torque = self._command
                if not self._fresh:  # no new command in the last period
                    self.misses += 1
                self._fresh = False
                self._publish(measurement, stamp, robot)
            applied.append(np.array(torque, dtype=float))
            if ticks is not None and k >= ticks:
                break  # the last state's command is logged, not applied: as a simulation's last row
            driver.write(torque)
            k += 1
            self._watch_publishers(k, period)
            if not self.options.lockstep:
                self._sleep_until(start + k * period)
        return applied

    def _watch_publishers(self, tick: int, period: float) -> None:
        """Once a second: warn (once) when more than one node publishes commands to this arm."""
        if tick % max(1, round(1.0 / period)):
            return
        from .driver import publishers_on

        publishers = publishers_on(self.node, self.options.command_topic)
        if len(publishers) > 1 and not self.command_publishers:
            self.session.say(
                f"scara_pin_sim: warning: {len(publishers)} publishers command this arm on "
                f"{self.options.command_topic} (nodes {publishers}): the newest command of either is applied"
            )
        if len(publishers) > max(1, len(self.command_publishers)):  # the most seen at once
            self.command_publishers = publishers

    def _sleep_until(self, deadline: float) -> None:
        """Handle commands until the monotonic clock reaches ``deadline`` (or a signal)."""
        while self.session.signal is None:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return
            self.session.executor.spin_once(timeout_sec=remaining)

    def _wait_for_subscriber(self) -> None:
        since = time.monotonic()
        while self.session.signal is None and self.publisher.get_subscription_count() == 0:
            self.session.executor.spin_once(timeout_sec=0.05)
            self._say_waiting(since)

    def _say_waiting(self, since: float) -> None:
        """In lockstep, say once (after a second) that the arm's clock waits for a controller."""
        if not self._told_waiting and time.monotonic() - since > 1.0:
            self._told_waiting = True
            self.session.say(
                f"scara_pin_sim: lockstep: waiting for a controller on {self.options.command_topic} "
                "(the arm's clock stands still until its commands come; SIGINT ends)"
            )

    def _wait_for_command(self, measurement, stamp: int, robot) -> bool:
        """Spin until a command comes (publishing the state again now and then); False on a signal."""
        executor = self.session.executor
        last = since = time.monotonic()
        while not self._queue:
            if self.session.signal is not None:
                return False
            executor.spin_once(timeout_sec=0.05)
            if not self.received:
                self._say_waiting(since)
            if not self._queue and time.monotonic() - last > REPUBLISH:
                self._publish(measurement, stamp, robot)
                last = time.monotonic()
        return True

    def statistics(self) -> dict[str, Any]:
        return {
            "commands_received": self.received,
            "deadline_misses": self.misses,
            "commands_dropped": self.drops.total,
            "states_published": len(self.publish_times),
            "lockstep": self.options.lockstep,
            "command_publishers": list(self.command_publishers),
        }


def _save_timing(path: str, arm: _Arm) -> None:
    with open(path, "wb") as handle:
        np.savez(
            handle,
            publish=np.array(arm.publish_times),
            stamp=np.array(arm.publish_stamps, dtype=np.int64),
            command=np.array(arm.command_times),
            command_values=np.array(arm.command_values),
        )


def _true_log(driver, applied, robot, reference, scenario, spec, period, wall, statistics):
    """The plant's true state and the torque applied each period, as a result file."""
    from ..results import build_result
    from ..trajectories import Reference

    rows = len(applied)
    t = np.array(driver.true_t[:rows])
    q = np.array(driver.true_q[:rows]).reshape(rows, robot.nq)
    v = np.array(driver.true_v[:rows]).reshape(rows, robot.nv)
    tau = np.array(applied).reshape(rows, robot.nv)
    ref = reference.sample_many(t)
    return build_result(
        robot,
        controller="ros",
        t=t,
        q=q,
        v=v,
        reference=Reference(ref.q, ref.v, ref.a),
        tau=tau,
        sigma=None,
        effort_limit=robot.effort_limit,
        control_period=period,
        plant_step=period / scenario.plant_substeps,
        integrator=scenario.integrator,
        wall_time_s=max(wall, 1e-9),
        parameters={},
        metadata={
            "scenario": scenario.as_dict(),
            "plant": spec.as_dict(),
            "ros_sim": statistics,
            "robot": {
                "spec": robot.name if robot.source == "generated" else robot.source,
                "locked_joints": robot.locked_joints,
            },
        },
    )
