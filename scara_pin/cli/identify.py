"""``scara-pin identify``: find the arm's model from its own motion and write it as a model file.

The excitation and a held-out move run through the same guarded control loop and driver as any
move: the scenario's plant behind the simulated driver (``--plant``, ``--config``), or a ROS 2 arm
(``--ros``, the ROS driver of ``ros-controller``). The model is then estimated from the log,
validated on the held-out move and written (``--out``, complete or not at all) for ``--model``.
``--payload --model ARM.toml`` estimates only the tool's load on an arm whose model is known.
"""

from __future__ import annotations

import argparse
import dataclasses

from .options import (
    add_model_option,
    add_plant_model_options,
    add_plant_options,
    add_ros_arm_options,
    add_ros_connection_options,
    add_scenario_options,
    scenario_from_args,
)


def register(sub) -> None:
    """Add the ``identify`` command to the subparsers ``sub``."""
    identify = sub.add_parser("identify", help="identify the arm's dynamic model from an excitation move")
    add_options(identify)
    identify.set_defaults(func=run)


def add_options(parser: argparse.ArgumentParser) -> None:
    """The scenario and its plant (or a ROS 2 arm), the excitation, and the files to write."""
    add_scenario_options(parser)
    add_plant_model_options(parser)
    add_plant_options(parser)
    add_model_option(parser)
    excitation = parser.add_argument_group("the excitation (a Fourier series from rest to rest)")
    excitation.add_argument(
        "--base-frequency",
        type=float,
        metavar="HZ",
        help="its base frequency; it lasts 1/HZ [default: 0.1; 0.5 with --payload]",
    )
    excitation.add_argument("--harmonics", type=int, default=5, metavar="N", help="harmonics [default: %(default)s]")
    excitation.add_argument(
        "--evaluations", type=int, metavar="N", help="candidates the search tries [default: 3000; 30 with --payload]"
    )
    excitation.add_argument("--seed", type=int, default=0, metavar="N", help="the search's seed [default: 0]")
    excitation.add_argument(
        "--no-consistent",
        dest="consistent",
        action="store_false",
        help="skip the physically consistent estimate (least squares only; no cvxpy needed)",
    )
    excitation.add_argument(
        "--guard",
        type=float,
        metavar="S",
        help="drop the equations within S seconds of a joint's slow samples, where the filtered torque still "
        "carries the stick and breakaway friction [default: the filter's reach, 0.09 s; 0 with --payload]",
    )
    excitation.add_argument(
        "--payload",
        action="store_true",
        help="estimate only the tool's load, the arm being --model's (a short move)",
    )
    excitation.add_argument(
        "--from-log",
        metavar="RUN.npz",
        help="estimate from a recorded excitation log (an earlier --log) instead of running a move",
    )
    excitation.add_argument(
        "--validation-log", metavar="RUN.npz", help="with --from-log: the held-out move's log to validate on"
    )
    ros = parser.add_argument_group("a ROS 2 arm instead of the simulated one (extra: ros)")
    ros.add_argument("--ros", action="store_true", help="run the moves on a ROS 2 arm through the ROS driver")
    add_ros_connection_options(ros)
    add_ros_arm_options(ros, start="the excitation's start")
    out = parser.add_argument_group("outputs")
    out.add_argument("--out", required=True, metavar="MODEL.toml", help="the model file (for --model)")
    out.add_argument(
        "--log", metavar="RUN.npz", help="the excitation's log (scara_pin.identification.load_log reads it)"
    )
    out.add_argument("--plot", metavar="FIG.png", help="measured vs predicted torque, parameters, the excitation")


IDENTIFY_OUTPUTS = (("out", (".toml",)), ("log", (".npz",)), ("plot", (".png", ".svg", ".pdf")))


def check_outputs(args: argparse.Namespace) -> None:
    """Refuse outputs that cannot be written, and missing extras, before any move runs."""
    from ..errors import InvalidArgument, MissingDependency
    from .outputs import check_outputs as check_files

    check_files(args, IDENTIFY_OUTPUTS)  # suffixes, writable, distinct; matplotlib for --plot
    if args.consistent and not args.payload:
        import importlib.util

        if importlib.util.find_spec("cvxpy") is None or importlib.util.find_spec("clarabel") is None:
            # Before the move, not after it: the estimate's last step would refuse.
            raise MissingDependency(
                "the physically consistent estimate needs cvxpy and Clarabel: pip install 'scara_pin[identify]' "
                "(or --no-consistent for least squares alone)"
            )
    if args.plot and args.payload:
        raise InvalidArgument("--plot shows a full identification; --payload has no figure")


def _check_frequency(frequency: float, harmonics: int) -> None:
    """A base frequency whose move the estimate can use: its harmonics pass the filter, it outlasts the edges."""
    import math

    from ..errors import InvalidArgument
    from ..identification import ZeroPhaseFilter

    if not (math.isfinite(frequency) and frequency > 0):
        raise InvalidArgument(f"--base-frequency must be a finite number > 0 [Hz], got {frequency!r}")
    band = ZeroPhaseFilter()
    if harmonics * frequency >= band.cutoff:
        raise InvalidArgument(
            f"--base-frequency {frequency:g} Hz puts harmonic {harmonics} at {harmonics * frequency:g} Hz, at or past "
            f"the estimate's {band.cutoff:g} Hz filter: give at most {band.cutoff / harmonics:.3g} Hz"
        )
    shortest = 2 * band.edge + 1.0  # the edges the filter drops, and a second of data
    if 1.0 / frequency < shortest:
        raise InvalidArgument(
            f"--base-frequency {frequency:g} Hz makes a {1.0 / frequency:.3g} s move; the estimate drops "
            f"{band.edge:g} s at each end and needs {shortest:g} s: give at most {1.0 / shortest:.3g} Hz"
        )


def run(args: argparse.Namespace) -> int:
    """Identify (or, with ``--payload``, the load alone), print the figures and write the model file."""
    import math

    from ..errors import InvalidArgument
    from ..robot import Requirement

    check_outputs(args)
    for name in ("evaluations", "harmonics"):
        value = getattr(args, name)
        if value is not None and value < 1:
            raise InvalidArgument(f"--{name} must be a whole number >= 1, got {value}")
    if args.base_frequency is not None and args.from_log is None:
        _check_frequency(args.base_frequency, args.harmonics)
    if args.guard is not None and not (math.isfinite(args.guard) and args.guard >= 0):
        raise InvalidArgument(f"--guard must be a finite number >= 0 [s], got {args.guard!r}")
    if args.ros:
        from ..ros.controller import check_arm_options  # no rclpy needed: before the search and any node

        check_arm_options(
            stale_periods=args.stale_periods, start_tolerance=args.start_tolerance, wait_for_states=args.wait_for_states
        )
    if args.payload and args.model is None:
        raise InvalidArgument("--payload needs --model ARM.toml: the arm's identified model the load is added to")
    if args.validation_log is not None and args.from_log is None:
        raise InvalidArgument("--validation-log goes with --from-log (a recorded excitation)")
    if args.from_log is not None and args.log is not None:
        raise InvalidArgument("--from-log reads a log; --log writes the one a move records: give one of them")
    if args.from_log is not None and (args.payload or args.ros):
        raise InvalidArgument("--from-log estimates from a file: it runs no move (no --payload, no --ros)")
    if not args.payload and args.model is not None:
        raise InvalidArgument("--model is the known arm of --payload; a full identification starts from the URDF")
    scenario = scenario_from_args(args)
    arm = scenario.load_robot()
    arm.check_complete((Requirement.DYNAMICS, Requirement.EFFORT, Requirement.VELOCITY, Requirement.POSITION))
    if args.payload:
        return _payload(args, scenario, arm)
    return _identify(args, scenario, arm)


def _record(args, scenario, robot, moves, **gains):
    """Each move's :class:`~scara_pin.identification.Recording`, on the simulated plant or the ROS 2 arm."""
    from ..identification import record
    from .signals import Stopped

    if not args.ros:
        plant = scenario.plant_spec(robot).build(robot, integrator=scenario.integrator)
        return [record(robot, plant, move, control_period=scenario.control_period, **gains) for move in moves]
    from ..ros.dds import import_rclpy

    import_rclpy()  # one line naming the extra, before any work
    from ..ros.identification import RosIdentifyOptions, record_over_ros

    options = RosIdentifyOptions(
        state_topic=args.state_topic,
        command_topic=args.command_topic,
        command_joints=None if args.command_joints is None else tuple(args.command_joints),
        allow_network=args.allow_network,
        executor=args.executor,
        wait_for_states=args.wait_for_states,
        start_tolerance=args.start_tolerance,
    )
    outcome = record_over_ros(
        robot, moves, options, control_period=scenario.control_period, stale_periods=args.stale_periods, **gains
    )
    if outcome.stopped_by is not None:
        raise Stopped(outcome.stopped_by)
    return outcome.recordings


def _design(args, robot, *, payload: bool):
    from ..identification import design_excitation

    frequency = args.base_frequency if args.base_frequency is not None else (0.5 if payload else 0.1)
    evaluations = args.evaluations if args.evaluations is not None else (30 if payload else 3000)
    if payload:  # a short search: nothing to follow
        return design_excitation(
            robot, base_frequency=frequency, harmonics=args.harmonics, max_evaluations=evaluations, seed=args.seed
        ), frequency
    from ..viz.progress import SearchProgress

    with SearchProgress(evaluations) as progress:  # a bar on a terminal, else a line every few seconds
        design = design_excitation(
            robot,
            base_frequency=frequency,
            harmonics=args.harmonics,
            max_evaluations=evaluations,
            seed=args.seed,
            progress=progress,
        )
    return design, frequency


def _from_log(args, robot) -> int:
    """Estimate from recorded logs: no move runs."""
    from ..identification import estimate_model, load_log

    log = load_log(args.from_log, robot.nv)
    validation = None if args.validation_log is None else load_log(args.validation_log, robot.nv)
    result = estimate_model(robot, log, validation_log=validation, consistent=args.consistent, guard=args.guard)
    _report(robot, result, "as logged")
    _write(args, result.model, None, result, robot)
    return 0


def _report(robot, result, torque_source: str) -> None:
    print(
        f"{robot.name}: {result.base.size} base parameters (of {len(result.base.names)} inertial, armature and "
        f"friction parameters); torque: {torque_source}; filter: {result.data.filter.describe()}; equations "
        f"{result.data.guard:g} s or more from a joint's slow samples"
    )
    if result.validation is not None:
        print("held-out torque prediction error (RMS error / RMS torque where the joint moves):")
        for line in result.validation.lines():
            print("  " + line)


def _identify(args, scenario, robot) -> int:
    from ..identification import design_excitation, estimate_model

    if args.from_log is not None:
        return _from_log(args, robot)
    design, frequency = _design(args, robot, payload=False)
    held_out = design_excitation(
        robot, base_frequency=frequency, harmonics=args.harmonics, max_evaluations=20, seed=args.seed + 1
    ).trajectory
    print(
        f"excitation: {design.trajectory.duration:g} s, base regressor condition number {design.condition_before:.1f} "
        f"-> {design.condition_after:.1f} ({design.evaluations} candidates in {design.seconds:.1f} s)"
    )
    excitation, validation = _record(args, scenario, robot, [design.trajectory, held_out])
    result = estimate_model(
        robot, excitation.log, validation_log=validation.log, consistent=args.consistent, guard=args.guard
    )
    result = result._replace(excitation=design)
    _report(robot, result, excitation.torque_source)
    _write(args, result.model, excitation.log, result, robot)
    return 0


def _payload(args, scenario, arm) -> int:
    from ..identification import apply_model, estimate_payload, load_model

    known = load_model(args.model, arm)
    robot = apply_model(arm, dataclasses.replace(known, load=None))  # the arm without the old load
    design, _ = _design(args, robot, payload=True)
    # Stiff gains: the unknown load's weight must not open a light wrist's error past the tracking guard.
    (recording,) = _record(args, scenario, robot, [design.trajectory], kp=1e4, kd=200.0)
    estimate = estimate_payload(robot, recording.log, guard=0.0 if args.guard is None else args.guard)
    load = estimate.load
    print(
        f"tool load from a {design.trajectory.duration:g} s move: mass {load.mass:.4g} kg "
        f"(std {estimate.std[0]:.2g}), centre of mass {[round(float(x), 4) for x in load.center]} m in the tool frame"
        + (
            f"; not excited (left at the prior): {', '.join(estimate.not_identified)}"
            if estimate.not_identified
            else ""
        )
    )
    _write(args, dataclasses.replace(known, load=load), recording.log)
    return 0


def _write(args, model, log, result=None, robot=None) -> None:
    """The model file, the log and the figure: all of them or none."""
    from ..files import StagedOutputs
    from ..identification import save_log, save_model

    with StagedOutputs() as outputs:
        outputs.stage(args.out, lambda tmp: save_model(model, tmp))
        if args.log and log is not None:
            outputs.stage(args.log, lambda tmp: save_log(log, tmp))
        if args.plot and result is not None:
            outputs.stage(args.plot, lambda tmp: _figure(result, tmp, robot))
    print(
        f"wrote {args.out} (model)"
        + (f", {args.log} (log)" if args.log else "")
        + (f", {args.plot}" if args.plot else "")
    )


def _figure(result, path: str, robot) -> None:
    from ..viz.identification import identification_figure

    identification_figure(result, path, nominal_robot=robot)
