"""``scara-pin ros-controller``: a controller as a ROS 2 node on ros2_control's effort interface (extra: ros)."""

from __future__ import annotations

import argparse

from .options import add_ros_options, add_ros_scenario_options, scenario_from_args
from .outputs import check_ros_outputs


def register(sub) -> None:
    """Add the ``ros-controller`` command to the subparsers ``sub``."""
    ros_controller = sub.add_parser(
        "ros-controller", help="a controller as a ROS 2 node on ros2_control's effort interface (extra: ros)"
    )
    add_ros_scenario_options(ros_controller, plant=False)
    add_ros_options(ros_controller, controller=True)
    ros_controller.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the controller node until its move ends, a trip, or a signal."""
    from ..ros.dds import import_rclpy

    check_ros_outputs(args)
    import_rclpy()  # one line naming the extra, before any work
    from ..ros.controller import ControllerOptions, run_controller

    scenario = scenario_from_args(args)
    options = ControllerOptions(
        state_topic=args.state_topic,
        command_topic=args.command_topic,
        command_joints=None if args.command_joints is None else tuple(args.command_joints),
        trajectory_topic=args.trajectory_topic,
        duration=args.duration,
        out=args.out,
        safe_state=args.safe_state,
        stale_periods=args.stale_periods,
        estimator=args.estimator,
        start_tolerance=args.start_tolerance,
        diagnostics_rate=args.diagnostics_rate,
        wait_for_states=args.wait_for_states,
        allow_network=args.allow_network,
        executor=args.executor,
        delay_ticks=args.delay_ticks,
        timing=args.timing,
    )
    return run_controller(scenario, options)
