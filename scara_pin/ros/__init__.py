"""ROS 2 as a driver and two entry points (the optional extra ``ros``: ``pip install "scara_pin[ros]"``).

* :mod:`~scara_pin.ros.messages`: joint states and commands <-> arrays by joint name, stamps to
  time and ticks (no rclpy needed).
* :mod:`~scara_pin.ros.driver`: :class:`~scara_pin.ros.driver.RosDriver`, the control loop's driver
  over ``/joint_states`` and an effort controller's command topic, with the QoS in one place.
* :mod:`~scara_pin.ros.controller` and :mod:`~scara_pin.ros.sim`: ``scara-pin ros-controller``
  and ``scara-pin ros-sim``.
* :mod:`~scara_pin.ros.dds`: the transport (loopback and shared memory unless opened).

Importing this package does not import rclpy; the driver and the commands do, when they run.
"""

from .messages import CommandPacker, Drop, DropCounter, JointState, JointStateReader, StampClock, stamp_nanoseconds

__all__ = [
    "CommandPacker",
    "Drop",
    "DropCounter",
    "JointState",
    "JointStateReader",
    "StampClock",
    "stamp_nanoseconds",
]
