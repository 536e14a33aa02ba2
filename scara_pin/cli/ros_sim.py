"""``scara-pin ros-sim``: the project's plant as a ROS 2 arm to test a controller against (extra: ros)."""

from __future__ import annotations

import argparse

from .options import add_ros_options, add_ros_scenario_options, scenario_from_args
from .outputs import check_ros_outputs


def register(sub) -> None:
    """Add the ``ros-sim`` command to the subparsers ``sub``."""
    ros_sim = sub.add_parser("ros-sim", help="the project's plant as a ROS 2 arm to test a controller against")
    add_ros_scenario_options(ros_sim, plant=True)
    add_ros_options(ros_sim, controller=False)
    ros_sim.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Serve the simulated arm until its duration ends or a signal."""
    from ..ros.dds import import_rclpy

    check_ros_outputs(args)
    import_rclpy()
    from ..ros.sim import SimOptions, run_sim

    scenario = scenario_from_args(args)
    options = SimOptions(
        rate=args.rate,
        lockstep=args.lockstep,
        duration=args.duration,
        out=args.out,
        state_topic=args.state_topic,
        command_topic=args.command_topic,
        command_joints=None if args.command_joints is None else tuple(args.command_joints),
        allow_network=args.allow_network,
        executor=args.executor,
        timing=args.timing,
    )
    return run_sim(scenario, options)
