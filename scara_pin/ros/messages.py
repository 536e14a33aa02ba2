"""Messages <-> arrays by joint name, and stamps <-> time: the ROS-free half of the ROS driver.

Nothing here imports rclpy: a message is read through its fields (``name``, ``position``,
``velocity``, ``header.stamp.sec`` ...), so the same code serves a ``sensor_msgs/JointState`` and
a test's stand-in.

* :class:`JointStateReader` picks the model's joints out of a ``JointState`` by name (other
  joints are ignored) and turns them into the loop's ``(q, v)``; a message it cannot use is
  dropped with a :class:`Drop` reason, counted, and reported once per reason.
* :class:`CommandPacker` orders a torque (the model's joint order) as ``--command-joints`` asks,
  for the ``Float64MultiArray`` of a ``JointGroupEffortController``.
* :class:`StampClock` turns stamps (integer nanoseconds) into seconds since the first one (on the
  control-period grid, the simulation's own clock values) and into tick numbers.
* :class:`StateGaps` counts the states lost from the ticks of those read, against the stream's
  own rate (a 500 Hz stream read by a 1 kHz loop skips every other tick and loses nothing).
"""

from __future__ import annotations

import collections
import enum
import math
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np

from ..errors import InvalidArgument, UnknownJoint

__all__ = [
    "CommandPacker",
    "Drop",
    "DropCounter",
    "JointState",
    "JointStateReader",
    "StampClock",
    "StateGaps",
    "stamp_nanoseconds",
]

NANOSECONDS = 1_000_000_000


class Drop(enum.Enum):
    """Why a joint-state message was not handed to the loop."""

    MISSING_JOINT = "a model joint is missing from the message"
    WRONG_LENGTH = "position (or velocity) does not have one entry per name"
    NOT_FINITE = "a model joint's position or velocity is NaN or infinite"
    NO_VELOCITY = "no velocities while no velocity estimator is chosen"
    OLD_STAMP = "its stamp is not newer than the last state's"
    BAD_STAMP = "its stamp is negative or its nanoseconds are out of [0, 1e9)"


class JointState(NamedTuple):
    """One joint-state message in the model's terms.

    Attributes:
        stamp: the message's stamp [ns since the epoch of its clock].
        position: joint coordinates in the model's order [rad or m], size nv.
        velocity: joint velocities in the model's order [rad/s or m/s], or None when the message has none.
    """

    stamp: int
    position: np.ndarray
    velocity: np.ndarray | None


def stamp_nanoseconds(sec, nanosec) -> int:
    """A ``builtin_interfaces/Time`` as integer nanoseconds.

    Raises:
        InvalidArgument: negative seconds or nanoseconds outside ``[0, 1e9)``.
    """
    sec, nanosec = int(sec), int(nanosec)
    if sec < 0 or not 0 <= nanosec < NANOSECONDS:
        raise InvalidArgument(f"invalid stamp {sec} s {nanosec} ns: seconds >= 0 and nanoseconds in [0, 1e9)")
    return sec * NANOSECONDS + nanosec


class DropCounter:
    """Dropped messages counted per reason; ``report`` is called the first time each reason occurs.

    Args:
        report: called with one line, e.g. the node's logger ``warn``.
        what: the kind of message, for that line.
    """

    def __init__(self, report: Callable[[str], object] | None = None, what: str = "joint state") -> None:
        self.counts: dict[Drop, int] = {}
        self._report = report
        self._what = what

    def __call__(self, reason: Drop, detail: str = "") -> None:
        """Count one dropped message."""
        first = reason not in self.counts
        self.counts[reason] = self.counts.get(reason, 0) + 1
        if first and self._report is not None:
            self._report(
                f"dropping {self._what} messages: {reason.value}{': ' + detail if detail else ''} "
                "(reported once; the count is in the log)"
            )

    @property
    def total(self) -> int:
        """Every dropped message."""
        return sum(self.counts.values())

    def as_dict(self) -> dict[str, int]:
        """``{reason name: count}``, for the log's metadata."""
        return {reason.name.lower(): count for reason, count in self.counts.items()}


class JointStateReader:
    """The model's joints picked out of joint-state messages by name.

    Args:
        joint_names: the model's joints, in its order.
        needs_velocity: True when the loop has no velocity estimator (a message without
            velocities is then dropped).
        drops: where dropped messages are counted.
    """

    def __init__(self, joint_names: Sequence[str], *, needs_velocity: bool, drops: DropCounter | None = None) -> None:
        names = tuple(joint_names)
        if not names or len(set(names)) != len(names) or not all(isinstance(n, str) and n for n in names):
            raise InvalidArgument(f"joint_names must be distinct non-empty names, got {list(names)}")
        self.joint_names = names
        self.needs_velocity = bool(needs_velocity)
        self.drops = drops if drops is not None else DropCounter()
        self._order: tuple[str, ...] | None = None  # the last message's name list ...
        self._index: list[int] = []  # ... and where the model's joints are in it
        self._last_stamp: int | None = None

    def read(self, names: Sequence[str], position: Sequence[float], velocity: Sequence[float], sec, nanosec):
        """The message's state in the model's terms, or None (counted in :attr:`drops`) if it is unusable.

        Args:
            names: the message's joint names.
            position: its positions, one per name.
            velocity: its velocities, one per name, or empty.
            sec: its ``header.stamp.sec``.
            nanosec: its ``header.stamp.nanosec``.
        """
        try:
            stamp = stamp_nanoseconds(sec, nanosec)
        except InvalidArgument:
            self.drops(Drop.BAD_STAMP, f"{sec} s {nanosec} ns")
            return None
        if self._last_stamp is not None and stamp <= self._last_stamp:
            self.drops(Drop.OLD_STAMP)
            return None
        names = tuple(names)
        if len(position) != len(names) or (len(velocity) not in (0, len(names))):
            self.drops(Drop.WRONG_LENGTH, f"{len(names)} names, {len(position)} positions, {len(velocity)} velocities")
            return None
        if names != self._order:
            where = {name: i for i, name in enumerate(names)}
            missing = [name for name in self.joint_names if name not in where]
            if missing:
                self.drops(Drop.MISSING_JOINT, f"{missing} (the message names {list(names)})")
                return None
            self._order, self._index = names, [where[name] for name in self.joint_names]
        index = self._index
        q = np.asarray(position, dtype=float)[index]
        v = np.asarray(velocity, dtype=float)[index] if len(velocity) else None
        if v is None and self.needs_velocity:
            self.drops(Drop.NO_VELOCITY, "choose --estimator or publish velocities")
            return None
        if not np.isfinite(q).all() or (v is not None and not np.isfinite(v).all()):
            self.drops(Drop.NOT_FINITE)
            return None
        self._last_stamp = stamp
        return JointState(stamp, q, v)


class CommandPacker:
    """A torque in the model's joint order, as the command array in ``command_joints`` order.

    Args:
        joint_names: the model's joints, in its order.
        command_joints: the joints of the effort controller, in its order (default: the model's);
            every model joint must be there, and only model joints.

    Raises:
        UnknownJoint: a command joint is not a model joint.
        InvalidArgument: a model joint is missing, or a name is repeated.
    """

    def __init__(self, joint_names: Sequence[str], command_joints: Sequence[str] | None = None) -> None:
        names = tuple(joint_names)
        order = names if command_joints is None else tuple(command_joints)
        if len(set(order)) != len(order):
            raise InvalidArgument(f"command joints repeat a name: {list(order)}")
        unknown = [name for name in order if name not in names]
        if unknown:
            raise UnknownJoint(f"command joint(s) {unknown} are not model joints; the model's are {list(names)}")
        missing = [name for name in names if name not in order]
        if missing:
            raise InvalidArgument(
                f"command joints {list(order)} leave out model joint(s) {missing}: every joint the law drives needs a "
                "command"
            )
        self.joint_names = names
        self.command_joints = order
        self._index = [names.index(name) for name in order]

    def pack(self, torque: np.ndarray) -> list[float]:
        """The command array (Python floats) for ``torque`` in the model's order.

        Raises:
            InvalidArgument: ``torque`` has the wrong size or is not finite.
        """
        torque = np.asarray(torque, dtype=float)
        if torque.shape != (len(self.joint_names),):
            raise InvalidArgument(f"torque must have {len(self.joint_names)} entries, got shape {torque.shape}")
        if not np.isfinite(torque).all():
            raise InvalidArgument(f"torque must be finite, got {torque}")
        return torque[self._index].tolist()

    def unpack(self, data: Sequence[float]) -> np.ndarray:
        """A command array back in the model's order (the simulated arm's side).

        Raises:
            InvalidArgument: the wrong length or a non-finite entry.
        """
        values = np.asarray(data, dtype=float)
        if values.shape != (len(self.command_joints),):
            raise InvalidArgument(f"a command has {len(self.command_joints)} entries, got {values.size}")
        if not np.isfinite(values).all():
            raise InvalidArgument(f"a command must be finite, got {values}")
        torque = np.empty(len(self.joint_names))
        torque[self._index] = values
        return torque


class StampClock:
    """Stamps [ns] as seconds since the first stamp, and as ticks of the control period.

    A stamp on the tick grid (``round(k * control_period * 1e9)`` nanoseconds after the first)
    is given the very float a simulation's clock holds, ``k * control_period``, so a lockstep run
    over ROS hands the law the same times as :class:`~scara_pin.simulation.Simulation`; any other
    stamp is its own time, ``d / 1e9`` correctly rounded.

    Args:
        control_period: the period of the states [s], > 0.
    """

    def __init__(self, control_period: float) -> None:
        if not (isinstance(control_period, (int, float)) and math.isfinite(control_period) and control_period > 0):
            raise InvalidArgument(f"control_period must be a finite number > 0 [s], got {control_period!r}")
        if control_period < 1e-9:
            raise InvalidArgument(f"control_period {control_period} s is below a nanosecond")
        self.control_period = float(control_period)
        self.epoch: int | None = None

    def on_grid(self, tick: int) -> int:
        """Nanoseconds from the first stamp to tick ``tick``."""
        return round(tick * self.control_period * NANOSECONDS)

    def tick(self, stamp: int) -> int:
        """The tick nearest ``stamp`` (the first stamp is tick 0)."""
        if self.epoch is None:
            self.epoch = stamp
        return round((stamp - self.epoch) / (self.control_period * NANOSECONDS))

    def seconds(self, stamp: int) -> float:
        """Seconds from the first stamp to ``stamp``."""
        tick = self.tick(stamp)
        elapsed = stamp - self.epoch  # type: ignore[operator]  # tick() set the epoch
        if elapsed == self.on_grid(tick):
            return tick * self.control_period
        return elapsed / NANOSECONDS

    def stamp(self, seconds: float) -> int:
        """The stamp [ns] ``seconds`` after the first one (the epoch must be known)."""
        if self.epoch is None:
            raise InvalidArgument("the clock has no epoch yet: no stamp was seen")
        return self.epoch + round(seconds * NANOSECONDS)


class StateGaps:
    """The gaps between the ticks of the states read, and the states lost against the stream's own rate.

    The stream's stride is its most common gap (the smallest of those if several tie): 1 when the
    states come at the control period, 2 for 500 Hz states read by a 1 kHz loop. A gap of ``g``
    ticks then lost ``round(g / stride) - 1`` states; a gap of 0 (the same tick again) or less is
    not counted (the reader drops stamps that do not advance).
    """

    def __init__(self) -> None:
        self.counts: collections.Counter[int] = collections.Counter()
        self._last: int | None = None

    def add(self, tick: int) -> None:
        """One state read at ``tick``."""
        if self._last is not None and tick > self._last:
            self.counts[tick - self._last] += 1
        self._last = tick

    @property
    def gaps(self) -> int:
        """How many gaps were seen (states read minus one)."""
        return sum(self.counts.values())

    @property
    def stride(self) -> int | None:
        """The stream's period in ticks (None before two states)."""
        if not self.counts:
            return None
        most = max(self.counts.values())
        return min(gap for gap, count in self.counts.items() if count == most)

    @property
    def lost(self) -> int:
        """States the stream's stride says should have come between those read, and did not."""
        stride = self.stride
        if stride is None:
            return 0
        return sum(count * max(0, round(gap / stride) - 1) for gap, count in self.counts.items())
