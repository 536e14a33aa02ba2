"""The option groups the commands share, each defined once, and how they are read back into a scenario.

A command module adds the groups it takes (``add_*``) and reads them with :func:`scenario_from_args`;
enum-valued options (controller, integrator, plant preset) take their choices from the library's
registries here and nowhere else.
"""

from __future__ import annotations

import argparse

from .values import parse_names, parse_numbers, parse_point


def gain_dest(option: str) -> str:
    """The argparse destination of gain option ``option``."""
    return "gain_" + option.replace("-", "_")


def add_gain_options(target, describe) -> None:
    """One option per declared gain of the registry; ``describe(help, controllers, flag)`` words its help."""
    for option, (_, text, flag, owners) in gain_options().items():
        help_text = describe(text, owners, flag)
        if flag:
            target.add_argument(
                f"--{option}", dest=gain_dest(option), action=argparse.BooleanOptionalAction, help=help_text
            )
        else:
            target.add_argument(f"--{option}", dest=gain_dest(option), type=parse_numbers, help=help_text)


def gain_options() -> dict[str, tuple[str, str, bool, list[str]]]:
    """CLI option -> (gain name, help, flag, controllers), from the controller registry."""
    from ..controllers import CONTROLLERS

    options: dict[str, tuple[str, str, bool, list[str]]] = {}
    for name, cls in CONTROLLERS.items():
        for gain in cls.gains:
            entry = options.setdefault(gain.option, (gain.name, gain.help, gain.flag, []))
            entry[3].append(name)
    return options


def add_controller_option(parser) -> None:
    """``--controller``, one of the registry's controllers."""
    from ..controllers import CONTROLLERS

    parser.add_argument("--controller", choices=list(CONTROLLERS), help="controller [default: vs]")


def add_integrator_option(parser) -> None:
    """``--integrator``, one of :class:`scara_pin.plant.Integrator`'s values."""
    from ..plant import Integrator

    parser.add_argument(
        "--integrator", choices=[kind.value for kind in Integrator], help="plant integrator [default: rk4]"
    )


def add_scenario_options(parser: argparse.ArgumentParser) -> None:
    """What every command that builds a scenario takes: the TOML file, the robot, its locks, period and hold."""
    parser.add_argument("--config", metavar="SCENARIO.toml", help="a TOML scenario; options given here override it")
    parser.add_argument("--robot", help="catalog name (see `scara-pin robots`) or URDF path [default: scara]")
    parser.add_argument(
        "--lock", action="append", metavar="JOINT[=VALUE]", help="lock a joint (repeatable; replaces the default lock)"
    )
    parser.add_argument(
        "--unlock", action="append", metavar="JOINT", help="free a joint the default locks (a gripper; repeatable)"
    )
    parser.add_argument("--control-period", type=float, metavar="S", help="controller period [s] [default: 0.001]")
    parser.add_argument("--hold", type=float, metavar="S", help="time the goal is held after the motion [default: 0.5]")


def add_model_option(parser: argparse.ArgumentParser) -> None:
    """``--model``: the controller's model from an identified model file (the plant stays the URDF's)."""
    parser.add_argument(
        "--model",
        metavar="MODEL.toml",
        help="control with this identified model (`scara-pin identify --out`); the plant stays the URDF's arm",
    )


def add_duration_option(parser: argparse.ArgumentParser) -> None:
    """``--duration`` of a simulation."""
    parser.add_argument("--duration", type=float, metavar="S", help="simulated time [s] [default: reference + hold]")


def add_plant_model_options(parser: argparse.ArgumentParser) -> None:
    """The plant's masses and integration: ``--mass-scale``, ``--plant-substeps``, ``--integrator``."""
    parser.add_argument(
        "--mass-scale", type=float, metavar="S", help="plant masses/inertias times S; model stays nominal"
    )
    parser.add_argument("--plant-substeps", type=int, metavar="N", help="plant steps per control period [default: 1]")
    add_integrator_option(parser)


def add_tool_frame_option(parser: argparse.ArgumentParser) -> None:
    """``--tool-frame``: the frame whose task-space error is reported."""
    parser.add_argument(
        "--tool-frame", metavar="FRAME", help="frame whose task-space error is reported [default: the robot's tool]"
    )


def add_gains_group(parser: argparse.ArgumentParser) -> None:
    """One option per declared gain, in a group of its own."""
    gains = parser.add_argument_group("gains (a number, or one per joint comma-separated)")
    add_gain_options(gains, lambda text, owners, flag: f"{'/'.join(owners)}: {text}")


def add_reference_options(parser: argparse.ArgumentParser, *, speed: bool) -> None:
    """The move: its time law, start, tool poses and speeds (``speed``: also ``--speed-scale``)."""
    from ..planning import TIME_LAWS

    group = parser.add_argument_group("the move (a tool path: --start and one --tool-pose per line segment)")
    group.add_argument("--kind", choices=list(TIME_LAWS), help="the time law of the move [default: lspb]")
    group.add_argument("--start", type=parse_numbers, metavar="Q,Q,...", help="start joint coordinates [rad or m]")
    group.add_argument(
        "--tool-pose",
        action="append",
        type=parse_point,
        metavar="X,Y[,Z]",
        help="a tool position to move to in a straight line [m] (repeatable; X,Y keeps the start's height)",
    )
    group.add_argument("--tool-speed", type=float, metavar="M/S", help="the tool's cruise speed on a tool path [m/s]")
    group.add_argument("--tool-acceleration", type=float, metavar="M/S2", help="the tool's acceleration [m/s^2]")
    if speed:
        group.add_argument(
            "--speed-scale", type=float, metavar="S", help="run the move S times as fast as planned [default: 1]"
        )


PLANT_OPTIONS = {
    # option: (PlantSpec field, friction key or None, help)
    "friction-coulomb": ("friction", "coulomb", "plant: Coulomb friction per joint [N m or N]"),
    "friction-static": ("friction", "static", "plant: breakaway (static) friction per joint [N m or N]"),
    "friction-viscous": ("friction", "viscous", "plant: viscous friction per joint [N m s/rad or N s/m]"),
    "stribeck-velocity": ("friction", "stribeck_velocity", "plant: Stribeck velocity [rad/s or m/s]"),
    "actuator-lag": ("actuator_lag", None, "plant: first-order torque lag time constant per joint [s]"),
    "armature": ("armature", None, "plant: rotor inertia per joint added to H [kg m^2 or kg]"),
    "encoder-counts": ("encoder_counts", None, "plant: encoder counts per revolution (per metre if prismatic)"),
    "sensor-noise": ("sensor_noise", None, "plant: position noise standard deviation [rad or m]"),
    "velocity-cutoff": ("velocity_cutoff", None, "plant: low-pass cutoff of the velocity estimate [Hz]"),
    "velocity-estimator": ("velocity_estimator", None, "plant: velocity from the encoder's positions by"),
    "delay": ("delay_ticks", None, "plant: computation delay [whole control ticks]"),
    "payload-mass": ("payload", "mass", "plant: payload at the tool [kg]"),
    "sensor-seed": ("seed", None, "plant: seed of the sensor noise"),
}


def add_plant_options(parser: argparse.ArgumentParser) -> None:
    """The plant preset and one option per effect (:data:`PLANT_OPTIONS`)."""
    from ..plant import PLANT_PRESETS

    group = parser.add_argument_group("the plant (what the controller does not know; each effect off by default)")
    group.add_argument("--plant", choices=list(PLANT_PRESETS), help="a plant preset [default: ideal]")
    for option, (field, _, text) in PLANT_OPTIONS.items():
        kind = int if field in ("delay_ticks", "seed") else float if field in ("velocity_cutoff",) else parse_numbers
        if field == "velocity_estimator":
            from ..estimation import ESTIMATORS

            text = f"{text} one of {', '.join(ESTIMATORS)} (its defaults) [default: difference]"
            group.add_argument(f"--{option}", dest="plant_velocity_estimator", choices=list(ESTIMATORS), help=text)
            continue
        group.add_argument(f"--{option}", dest="plant_" + option.replace("-", "_"), type=kind, help=text)


def add_visual_options(parser: argparse.ArgumentParser, *, live_flag: bool) -> None:
    """Seeing the run: a playback page, and with ``live_flag`` the live viewer."""
    group = parser.add_argument_group("seeing the run")
    if live_flag:
        group.add_argument("--view", action="store_true", help="show the run in a live meshcat viewer")
    group.add_argument("--html", metavar="PAGE.html", help="write a self-contained playback page")
    group.add_argument("--view-seconds", type=float, metavar="S", help="close the live viewer after S seconds")


def add_study_scenario_options(parser: argparse.ArgumentParser) -> None:
    """The scenario of a study (compare, montecarlo, tune): a simulate scenario without a controller."""
    add_scenario_options(parser)
    add_model_option(parser)
    add_duration_option(parser)
    parser.add_argument(
        "--controllers", type=parse_names, default=None, metavar="A,B,...", help="controllers [default: all registered]"
    )
    add_tool_frame_option(parser)
    add_plant_options(parser)
    add_reference_options(parser, speed=False)


def add_ros_scenario_options(parser: argparse.ArgumentParser, *, plant: bool) -> None:
    """The scenario of ``ros-sim`` (``plant``: the plant's options) or ``ros-controller`` (the law and its gains)."""
    add_scenario_options(parser)
    if plant:
        add_plant_model_options(parser)
        add_plant_options(parser)
    else:
        add_controller_option(parser)
        add_model_option(parser)
        add_gains_group(parser)


def add_ros_connection_options(group) -> None:
    """What every ROS 2 command takes: the two topics, the command's joint order, DDS and the executor."""
    from ..ros.driver import EXECUTORS

    group.add_argument(
        "--state-topic", default="/joint_states", metavar="TOPIC", help="sensor_msgs/JointState [default: %(default)s]"
    )
    group.add_argument(
        "--command-topic",
        default="/effort_controller/commands",
        metavar="TOPIC",
        help="std_msgs/Float64MultiArray of an effort controller [default: %(default)s]",
    )
    group.add_argument(
        "--command-joints",
        type=parse_names,
        metavar="A,B,...",
        help="the effort controller's joints, in its order [default: the model's]",
    )
    group.add_argument(
        "--allow-network",
        action="store_true",
        help="do not restrict DDS to loopback and shared memory (Fast DDS defaults, or your own profile)",
    )
    group.add_argument(
        "--executor", choices=list(EXECUTORS), default="events", help="rclpy executor [default: %(default)s]"
    )


def add_ros_arm_options(group, *, start: str) -> None:
    """The watchdog, start check and wait of a node that drives a ROS 2 arm (``ros-controller``, ``identify --ros``).

    ``start`` names what the arm must be at (in the start tolerance's help).
    """
    group.add_argument(
        "--stale-periods",
        type=int,
        default=3,
        metavar="N",
        help="the watchdog trips after N periods without a state [default: %(default)s]",
    )
    group.add_argument(
        "--start-tolerance",
        type=float,
        default=0.01,
        metavar="X",
        help=f"largest gap between the arm and {start} [rad or m] [default: %(default)s]",
    )
    group.add_argument(
        "--wait-for-states", type=float, metavar="S", help="give up after S s without a joint state [default: wait]"
    )


def add_ros_options(parser: argparse.ArgumentParser, *, controller: bool) -> None:
    """The ROS 2 topics, executor and logs; the controller's or the simulated arm's own options."""
    group = parser.add_argument_group("ROS 2")
    add_ros_connection_options(group)
    group.add_argument("--out", metavar="RUN.npz", help="the log (the result file `view` and --plot read)")
    group.add_argument("--timing", metavar="TIMES.npz", help="per-tick monotonic times, for latency figures")
    if controller:
        group.add_argument(
            "--duration",
            type=float,
            metavar="S",
            help="end after S s of measured time [default: the move and its hold; with --trajectory-topic: until "
            "SIGINT/SIGTERM]",
        )
        group.add_argument(
            "--trajectory-topic",
            metavar="TOPIC",
            help="follow trajectory_msgs/JointTrajectory from this topic instead of the scenario's move",
        )
        group.add_argument(
            "--safe-state",
            choices=["damping", "zero"],
            default="damping",
            help="what a trip commands [default: %(default)s]",
        )
        add_ros_arm_options(group, start="the move's start")
        group.add_argument(
            "--estimator",
            metavar="NAME[:KEY=VALUE...]",
            help="estimate velocities from positions (drives without), e.g. "
            "kalman:jerk_density=1e4:position_noise=5e-6",
        )
        group.add_argument(
            "--diagnostics-rate", type=float, default=10.0, metavar="HZ", help="~/diagnostics rate [default: 10]"
        )
        group.add_argument(
            "--delay-ticks",
            type=int,
            default=0,
            metavar="N",
            help="the loop's delay the law predicts over (vs-implicit, sta; refused for the others) [default: 0]",
        )
    else:
        group.add_argument("--rate", type=float, metavar="HZ", help="states per second [default: 1 / control period]")
        group.add_argument("--lockstep", action="store_true", help="wait for each tick's command (reproducible)")
        group.add_argument(
            "--duration",
            type=float,
            metavar="S",
            help="end after S s of the arm's clock, held time before the first command included "
            "[default: until SIGINT/SIGTERM]",
        )


def add_execution_options(parser, members: str) -> None:
    """Where a study runs: ``--workers``, ``--scheduler``, ``--cluster-timeout`` and ``--batch``.

    Args:
        parser: the parser or argument group.
        members: what a lockstep batch holds, for its help (``"runs"``, ``"plants"``).
    """
    from ..studies.runner import CLUSTER_TIMEOUT, DEFAULT_BATCH

    parser.add_argument("--workers", type=int, default=None, metavar="K", help="local processes [default: all cores]")
    parser.add_argument("--scheduler", metavar="ADDRESS", help="run on this Dask scheduler (tcp://host:8786)")
    parser.add_argument(
        "--cluster-timeout",
        type=float,
        default=CLUSTER_TIMEOUT,
        metavar="S",
        help=f"give up reaching the scheduler, or waiting with no worker, after S s [default: {CLUSTER_TIMEOUT:g}]",
    )
    parser.add_argument(
        "--batch",
        type=int,
        default=DEFAULT_BATCH,
        metavar="B",
        help=f"{members} per lockstep batch [default: {DEFAULT_BATCH}]",
    )


def study_executor(args: argparse.Namespace):
    """The executor ``--workers``, ``--scheduler`` and ``--cluster-timeout`` ask for (None: this process)."""
    from ..studies import executor_for

    if args.scheduler is None and args.workers == 1:
        return None
    executor = executor_for(args.workers, args.scheduler, cluster_timeout=args.cluster_timeout)
    if args.scheduler is not None:  # the command's failures are its one line, not Dask's logged tracebacks
        import logging

        for name in list(logging.root.manager.loggerDict):
            if name == "distributed" or name.startswith("distributed."):
                logging.getLogger(name).setLevel(logging.CRITICAL + 1)
    return executor


def scenario_from_args(args: argparse.Namespace):
    """The scenario ``--config`` names (or the default), changed by every scenario option given."""
    import dataclasses

    from ..scenario import Scenario, load_scenario

    scenario = load_scenario(args.config) if args.config else Scenario()
    changes: dict = {}
    for option, field in (
        ("robot", "robot"),
        ("controller", "controller"),
        ("control_period", "control_period"),
        ("duration", "duration"),
        ("hold", "hold"),
        ("mass_scale", "mass_scale"),
        ("plant_substeps", "plant_substeps"),
        ("integrator", "integrator"),
        ("tool_frame", "tool_frame"),
        ("model", "model"),
    ):
        value = getattr(args, option, None)
        if value is not None:
            changes[field] = value
    plant = plant_from_args(args, dict(scenario.plant))
    if plant != dict(scenario.plant):
        changes["plant"] = plant
    if getattr(args, "unlock", None):
        changes["unlocked_joints"] = tuple(args.unlock)
    if getattr(args, "lock", None) is not None:
        locked = {}
        for item in args.lock:
            name, _, value = item.partition("=")
            try:
                locked[name] = float(value) if value else 0.0
            except ValueError:
                raise argparse.ArgumentTypeError(f"--lock takes NAME or NAME=VALUE, got '{item}'") from None
        changes["locked_joints"] = locked
    gains = {} if "controller" in changes and changes["controller"] != scenario.controller else dict(scenario.gains)
    for option, (name, *_) in gain_options().items():
        value = getattr(args, gain_dest(option), None)
        if value is not None:
            gains[name] = value
    changes["gains"] = gains
    reference = reference_from_args(args, scenario.reference)
    if reference != scenario.reference:
        changes["reference"] = reference
    return dataclasses.replace(scenario, **changes)


def reference_from_args(args: argparse.Namespace, reference):
    """The scenario's ``[reference]`` changed by ``--kind``, ``--start``, ``--tool-pose`` and the tool speeds."""
    import dataclasses

    changes: dict = {}
    for option in ("kind", "tool_speed", "tool_acceleration", "speed_scale"):
        value = getattr(args, option, None)
        if value is not None:
            changes[option] = value
    start = getattr(args, "start", None)
    if start is not None:
        changes["start"] = tuple(start) if isinstance(start, list) else (start,)
    poses = getattr(args, "tool_pose", None)
    if poses:
        changes["tool_path"] = tuple({"position": pose} for pose in poses)
        changes["goal"] = changes["waypoints"] = None
    return dataclasses.replace(reference, **changes) if changes else reference


def plant_from_args(args: argparse.Namespace, plant: dict) -> dict:
    """The scenario's ``[plant]`` table changed by ``--plant`` and the per-effect options."""
    if getattr(args, "plant", None) is not None:
        plant = {"preset": args.plant}
    for option, (field, key, _) in PLANT_OPTIONS.items():
        value = getattr(args, "plant_" + option.replace("-", "_"), None)
        if value is None:
            continue
        if key is None:
            plant[field] = value
        else:
            table = plant.get(field)
            table = dict(table) if isinstance(table, dict) else {}
            table[key] = value
            plant[field] = table
    return plant
