"""The ``scara-pin`` command: a thin layer over the library API.

Library errors become one line on stderr and exit code 2; no traceback for bad input.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
from collections.abc import Iterator, Sequence

from ..errors import ScaraPinError

__all__ = ["main"]


class Stopped(BaseException):
    """SIGTERM or SIGHUP arrived: unwinds like Ctrl-C, so temporary files and servers are cleaned up."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


@contextlib.contextmanager
def _stop_on_signals() -> Iterator[None]:
    """Turn SIGTERM and SIGHUP into :class:`Stopped` in the main thread (Ctrl-C already unwinds)."""

    def stop(signum, frame):
        raise Stopped(signum)

    previous = {}
    for name in ("SIGTERM", "SIGHUP"):
        number = getattr(signal, name, None)
        if number is not None:
            try:
                previous[number] = signal.signal(number, stop)
            except ValueError:  # not the main thread: leave signals alone
                pass
    try:
        yield
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)


def _cmd_robots(args: argparse.Namespace) -> int:
    from ..catalog import CATALOG
    from ..robot import load_robot

    for name, entry in CATALOG.items():
        try:
            robot = load_robot(name)
        except ScaraPinError as exc:
            print(f"{name:<12} does not load: {exc}")
            continue
        print(f"{name:<12} {robot.nv} DOF  {entry.description}")
    return 0


def _gain_dest(option: str) -> str:
    return "gain_" + option.replace("-", "_")


def _add_gain_options(target, describe) -> None:
    """One option per declared gain of the registry; ``describe(help, controllers, flag)`` words its help."""
    for option, (_, text, flag, owners) in _gain_options().items():
        help_text = describe(text, owners, flag)
        if flag:
            target.add_argument(
                f"--{option}", dest=_gain_dest(option), action=argparse.BooleanOptionalAction, help=help_text
            )
        else:
            target.add_argument(f"--{option}", dest=_gain_dest(option), type=_numbers, help=help_text)


def _gain_options() -> dict[str, tuple[str, str, bool, list[str]]]:
    """CLI option -> (gain name, help, flag, controllers), from the controller registry."""
    from ..controllers import CONTROLLERS

    options: dict[str, tuple[str, str, bool, list[str]]] = {}
    for name, cls in CONTROLLERS.items():
        for gain in cls.gains:
            entry = options.setdefault(gain.option, (gain.name, gain.help, gain.flag, []))
            entry[3].append(name)
    return options


def _numbers(text: str) -> float | list[float]:
    """A scalar or a comma-separated list of per-joint numbers."""
    try:
        values = [float(part) for part in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number or comma-separated numbers, got '{text}'") from None
    return values[0] if len(values) == 1 else values


def _scenario_from_args(args: argparse.Namespace):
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
    ):
        value = getattr(args, option, None)
        if value is not None:
            changes[field] = value
    plant = _plant_from_args(args, dict(scenario.plant))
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
    for option, (name, *_) in _gain_options().items():
        value = getattr(args, _gain_dest(option), None)
        if value is not None:
            gains[name] = value
    changes["gains"] = gains
    reference = _reference_from_args(args, scenario.reference)
    if reference != scenario.reference:
        changes["reference"] = reference
    return dataclasses.replace(scenario, **changes)


def _reference_from_args(args: argparse.Namespace, reference):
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


def _point(text: str) -> list[float]:
    """``--tool-pose X,Y[,Z]`` [m]."""
    values = _numbers(text)
    if not isinstance(values, list) or len(values) not in (2, 3):
        raise argparse.ArgumentTypeError(f"a tool pose is X,Y or X,Y,Z [m], got '{text}'")
    return values


def _add_reference_options(parser: argparse.ArgumentParser, *, speed: bool) -> None:
    from ..planning import TIME_LAWS

    group = parser.add_argument_group("the move (a tool path: --start and one --tool-pose per line segment)")
    group.add_argument("--kind", choices=list(TIME_LAWS), help="the time law of the move [default: lspb]")
    group.add_argument("--start", type=_numbers, metavar="Q,Q,...", help="start joint coordinates [rad or m]")
    group.add_argument(
        "--tool-pose",
        action="append",
        type=_point,
        metavar="X,Y[,Z]",
        help="a tool position to move to in a straight line [m] (repeatable; X,Y keeps the start's height)",
    )
    group.add_argument("--tool-speed", type=float, metavar="M/S", help="the tool's cruise speed on a tool path [m/s]")
    group.add_argument("--tool-acceleration", type=float, metavar="M/S2", help="the tool's acceleration [m/s^2]")
    if speed:
        group.add_argument(
            "--speed-scale", type=float, metavar="S", help="run the move S times as fast as planned [default: 1]"
        )


_PLANT_OPTIONS = {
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


def _plant_from_args(args: argparse.Namespace, plant: dict) -> dict:
    """The scenario's ``[plant]`` table changed by ``--plant`` and the per-effect options."""
    if getattr(args, "plant", None) is not None:
        plant = {"preset": args.plant}
    for option, (field, key, _) in _PLANT_OPTIONS.items():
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


def _add_plant_options(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("the plant (what the controller does not know; each effect off by default)")
    group.add_argument("--plant", choices=["ideal", "realistic"], help="a plant preset [default: ideal]")
    for option, (field, _, text) in _PLANT_OPTIONS.items():
        kind = int if field in ("delay_ticks", "seed") else float if field in ("velocity_cutoff",) else _numbers
        if field == "velocity_estimator":
            from ..estimation import ESTIMATORS

            text = f"{text} one of {', '.join(ESTIMATORS)} (its defaults) [default: difference]"
            group.add_argument(f"--{option}", dest="plant_velocity_estimator", choices=list(ESTIMATORS), help=text)
            continue
        group.add_argument(f"--{option}", dest="plant_" + option.replace("-", "_"), type=kind, help=text)


def _format_summary(result, metrics, tool=None) -> str:
    lines = [
        f"robot {result.robot}, controller {result.controller}, control period {result.control_period * 1e3:g} ms, "
        f"plant step {result.plant_step * 1e3:g} ms ({result.integrator}), {result.sim_time_s:.3f} s simulated "
        f"in {result.wall_time_s:.3f} s ({result.sim_time_s / result.wall_time_s:.1f}x real time)"
        + _plant_note(result),
        f"{'joint':<20}{'max|e| ':>12}{'max|de|':>12}{'rms e':>12}{'final e':>12}{'max|u|':>10}{'limit':>10}"
        f"{'TV(u)':>12}{'sat':>6}",
    ]
    for i, name in enumerate(result.joint_names):
        lines.append(
            f"{name:<20}{metrics.max_abs_position_error[i]:>12.3e}{metrics.max_abs_velocity_error[i]:>12.3e}"
            f"{metrics.rms_position_error[i]:>12.3e}{metrics.final_position_error[i]:>12.2e}"
            f"{metrics.max_abs_torque[i]:>10.2f}{result.effort_limit[i]:>10.1f}"
            f"{metrics.torque_total_variation[i]:>12.1f}{metrics.saturated_fraction[i]:>6.0%}"
        )
    lines.append("units: rad, rad/s, N m (m, m/s, N for prismatic joints); TV(u) = sum |u[k+1] - u[k]|")
    if tool is not None:
        lines.append(_tool_line(tool))
    tolerance = result.metadata.get("tracking_tolerance")
    if tolerance is not None:
        lines.append("tracking tolerance the gains promise per joint: " + " ".join(f"{x:.3g}" for x in tolerance))
    locked = result.metadata.get("robot", {}).get("locked_joints") or {}
    if locked:
        lines.insert(1, "locked joints: " + ", ".join(f"{name}={value:g}" for name, value in locked.items()))
    scale = result.metadata.get("reference_time_scale", 1.0)
    if scale != 1.0:
        lines.insert(1, f"default move slowed x{scale:.2f} to fit the effort limits")
    move = _move_note(result)
    if move:
        lines.insert(1, move)
    for violation in result.joint_limit_violations:
        lines.append(_violation_line(violation))
    return "\n".join(lines)


def _tool_line(tool) -> str:
    return (
        f"tool {tool.frame}: position error max {tool.max_position_error_mm:.3g} mm, "
        f"rms {tool.rms_position_error_mm:.3g} mm, final {tool.final_position_error_mm:.3g} mm; "
        f"orientation error max {tool.max_orientation_error_mrad:.3g} mrad, "
        f"rms {tool.rms_orientation_error_mrad:.3g} mrad, final {tool.final_orientation_error_mrad:.3g} mrad"
    )


def _move_note(result) -> str:
    """A line on a move other than a plain joint LSPB or quintic: its kind, path and duration."""
    reference = result.metadata.get("scenario", {}).get("reference") or {}
    duration = result.metadata.get("reference_duration")
    kind, speed = reference.get("kind", "lspb"), reference.get("speed_scale", 1.0)
    path = reference.get("tool_path")
    if duration is None or (kind in ("lspb", "quintic") and not path and speed == 1.0):
        return ""
    what = f"{kind} move" + (f" along a tool path of {len(path)} segments" if path else "")
    return f"reference: {what}, {duration:.4g} s" + (f" (x{speed:g} the planned speed)" if speed != 1.0 else "")


def _plant_note(result) -> str:
    plant = result.metadata.get("scenario", {}).get("plant") or {}
    return (
        f", plant {plant.get('preset', 'ideal')}" + (" (changed)" if set(plant) - {"preset"} else "") if plant else ""
    )


def _violation_line(violation) -> str:
    return (
        f"joint {violation.joint} left its position limits at t = {violation.first_time:.3f} s, "
        f"at most {violation.largest_excursion:.3g} past the limit"
    )


def summary_json(result, metrics, tool=None) -> dict:
    """The ``--json`` object: per-joint lists, the tool's ``tool_*`` figures, and run facts."""
    out = {
        "robot": result.robot,
        "controller": result.controller,
        "joint_names": list(result.joint_names),
        "control_period": result.control_period,
        "plant_step": result.plant_step,
        "integrator": result.integrator,
        "effort_limit": result.effort_limit.tolist(),
        "parameters": result.parameters,
        "sim_time_s": result.sim_time_s,
        "wall_time_s": result.wall_time_s,
        "locked_joints": result.metadata.get("robot", {}).get("locked_joints") or {},
        "reference_time_scale": result.metadata.get("reference_time_scale", 1.0),
        "tracking_tolerance": result.metadata.get("tracking_tolerance"),
        "joint_limit_violations": [v._asdict() for v in result.joint_limit_violations],
    }
    out.update(metrics.as_dict())
    if tool is not None:
        out.update(tool.as_dict())
    return out


def _cmd_simulate(args: argparse.Namespace) -> int:
    import json

    from ..loop import chattering_finding, torque_sweep_rate
    from ..metrics import tool_metrics, tracking_metrics, with_tool_path

    scenario = _scenario_from_args(args)
    _check_outputs(args)
    simulation = scenario.build()
    for warning in simulation.warnings:
        print(f"scara-pin: warning: {warning}", file=sys.stderr)
    result = with_tool_path(simulation.run(), simulation.controller.robot, scenario.tool_frame)
    for violation in result.joint_limit_violations:
        print(f"scara-pin: warning: {_violation_line(violation)}", file=sys.stderr)
    if simulation.effects.ideal:  # on its own model: what a hardware user must hear before the first run
        rate = torque_sweep_rate(result.tau, result.effort_limit, result.sim_time_s)
        finding = chattering_finding(
            result.controller, rate, result.joint_names, result.control_period, where="in this run"
        )
        if finding is not None:
            print(f"scara-pin: warning: {finding}", file=sys.stderr)
    metrics, tool = tracking_metrics(result), tool_metrics(result)
    _write_outputs(args, result, simulation.controller.robot)
    if args.json:
        print(json.dumps(summary_json(result, metrics, tool)))
    else:
        print(_format_summary(result, metrics, tool))
    _live_view(args, result, simulation.controller.robot)
    return 0


_OUTPUTS = (
    ("out", (".npz",)),
    ("csv", (".csv",)),
    ("plot", (".png", ".svg", ".pdf")),
    ("html", (".html",)),
)


def _check_outputs(args: argparse.Namespace) -> None:
    """Reject outputs that cannot be written before the run, so a long run never ends in a write error."""
    from pathlib import Path

    from ..errors import InvalidArgument, MissingDependency
    from ..files import check_writable

    seen: dict[Path, str] = {}
    for option, suffixes in _OUTPUTS:
        value = getattr(args, option, None)
        if value is None:
            continue
        path = Path(value)
        if path.suffix.lower() not in suffixes:
            raise InvalidArgument(f"--{option} must end in {' or '.join(suffixes)}, got '{value}'")
        check_writable(path, f"--{option}")
        resolved = path.resolve()
        if resolved in seen:
            raise InvalidArgument(f"--{option} and --{seen[resolved]} name the same file '{value}'")
        seen[resolved] = option
    # Optional dependencies are checked before a long run, not after it.
    for needed, module, extra in (
        (getattr(args, "plot", None), "matplotlib", "plot"),
        (getattr(args, "html", None) or getattr(args, "view", False), "meshcat", "viz"),
    ):
        if needed:
            try:
                __import__(module)
            except ImportError:
                raise MissingDependency(f"{module} is not installed; pip install 'scara_pin[{extra}]'") from None


def _write_outputs(args: argparse.Namespace, result, robot=None) -> None:
    """Every file output the options ask for, all or none (see :class:`scara_pin.files.StagedOutputs`)."""
    from ..files import StagedOutputs
    from ..results import save_csv, save_npz

    wanted = [(option, getattr(args, option, None)) for option, _ in _OUTPUTS]
    if not any(path for _, path in wanted):
        return
    with StagedOutputs() as outputs:
        for option, path in wanted:
            if not path:
                continue
            if option == "out":
                outputs.stage(path, lambda tmp: save_npz(result, tmp))
            elif option == "csv":
                outputs.stage(path, lambda tmp: save_csv(result, tmp))
            elif option == "plot":
                from ..viz import plot_result

                outputs.stage(path, lambda tmp: plot_result(result, tmp, robot=robot))
            else:
                from ..viz import export_html, robot_for_result

                drawn = robot if robot is not None else robot_for_result(result)

                def page(tmp: str, drawn=drawn) -> None:
                    export_html(result, drawn, tmp)

                outputs.stage(path, page)
    for option, path in wanted:
        if path:
            _wrote(path, _OUTPUT_NAMES[option])


_OUTPUT_NAMES = {"out": "result", "csv": "time series", "plot": "figure", "html": "playback page"}


def _wrote(path, what: str) -> None:
    """One line on stderr saying where an output went (stdout stays the summary or the JSON)."""
    from pathlib import Path

    print(f"scara-pin: wrote {what} {Path(path).resolve()}", file=sys.stderr)


def _live_view(args: argparse.Namespace, result, robot=None) -> None:
    """Serve the run in a live meshcat viewer until Ctrl-C, SIGTERM, SIGHUP or --view-seconds."""
    if not getattr(args, "view", False):
        return
    import time

    from ..viz import TrackingScene, robot_for_result

    scene = TrackingScene(robot if robot is not None else robot_for_result(result))
    try:
        scene.show_result(result)
        print(f"meshcat: {scene.url} (localhost only; Ctrl-C to stop)", file=sys.stderr, flush=True)
        print(
            "meshcat: the arm follows the run, the teal ghost the reference; tool path: orange line actual, "
            "blue dots desired",
            file=sys.stderr,
            flush=True,
        )
        deadline = None if args.view_seconds is None else time.monotonic() + args.view_seconds
        while deadline is None or time.monotonic() < deadline:
            time.sleep(0.1)
    except (KeyboardInterrupt, Stopped):  # the way a live viewer is meant to end
        print("meshcat: viewer stopped", file=sys.stderr)
    finally:
        scene.close()


def _cmd_view(args: argparse.Namespace) -> int:
    from ..results import load_result

    args.out = args.csv = args.plot = None
    _check_outputs(args)
    result = load_result(args.result)
    args.view = not args.html or args.view
    _write_outputs(args, result)
    _live_view(args, result)
    return 0


def _names(text: str) -> list[str]:
    return [part.strip() for part in text.split(",") if part.strip()]


def _scales(text: str) -> list[float]:
    values = _numbers(text)
    return values if isinstance(values, list) else [values]


def _speed_scales(text: str) -> list[float]:
    """``--speed-scale``: finite numbers > 0, comma-separated."""
    from ..trajectories.scaled import MAX_SPEED_SCALE

    values = _scales(text)
    bad = [v for v in values if not (0 < v <= MAX_SPEED_SCALE)]
    if bad:
        raise argparse.ArgumentTypeError(
            f"speed scales must be finite numbers > 0 and <= {MAX_SPEED_SCALE:g} (1 = the move as planned), "
            f"got '{text}'"
        )
    return values


def _add_study_scenario_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", metavar="SCENARIO.toml", help="a TOML scenario; options given here override it")
    parser.add_argument("--robot", help="catalog name or URDF path [default: scara]")
    parser.add_argument("--lock", action="append", metavar="JOINT[=VALUE]", help="lock a joint (repeatable)")
    parser.add_argument("--unlock", action="append", metavar="JOINT", help="free a joint the default locks")
    parser.add_argument("--control-period", type=float, metavar="S", help="controller period [s] [default: 0.001]")
    parser.add_argument("--duration", type=float, metavar="S", help="simulated time [s]")
    parser.add_argument("--hold", type=float, metavar="S", help="time the goal is held after the motion [s]")
    parser.add_argument(
        "--controllers", type=_names, default=None, metavar="A,B,...", help="controllers [default: all registered]"
    )
    parser.add_argument(
        "--tool-frame", metavar="FRAME", help="frame whose task-space error is reported [default: the robot's tool]"
    )
    _add_plant_options(parser)
    _add_reference_options(parser, speed=False)


def _cmd_compare(args: argparse.Namespace) -> int:
    import json

    from ..controllers import CONTROLLERS
    from ..studies import compare

    if args.plot:
        _check_outputs(argparse.Namespace(plot=args.plot))
    base = _scenario_from_args(args)
    controllers = list(CONTROLLERS) if args.controllers is None else args.controllers
    if args.speed_scales is not None:
        return _speed_study(args, base, controllers)
    rows = compare(base, controllers, args.mass_scales, batch=args.batch)
    if args.plot:
        from ..viz import plot_comparison

        plot_comparison(rows, args.plot)
        _wrote(args.plot, "figure")
    if args.json:
        print(json.dumps(rows))
        return 0
    print(f"robot {rows[0]['robot']}, plant {rows[0]['plant']}, control period {rows[0]['control_period'] * 1e3:g} ms")
    nv = len(rows[0]["joint_names"])
    error_width, variation_width = max(40, 9 * nv + 2), max(36, 8 * nv + 2)  # columns widen with the joints
    header = (
        f"{'controller':<12}{'mass':>6}  {'max|e| per joint [rad or m]':<{error_width}}"
        f"{'TV(u) per joint':<{variation_width}}{'sat':>5}{'tool max|e| [mm]':>18}{'[mrad]':>8}"
    )
    print(header)
    for row in rows:
        errors = " ".join(f"{x:.2e}" for x in row["max_abs_position_error"])
        variation = " ".join(f"{x:.0f}" for x in row["torque_total_variation"])
        saturated = max(row["saturated_fraction"])
        print(
            f"{row['controller']:<12}{row['mass_scale']:>6g}  {errors:<{error_width}}{variation:<{variation_width}}"
            f"{saturated:>5.0%}{row['tool_max_position_error_mm']:>18.3g}{row['tool_max_orientation_error_mrad']:>8.3g}"
        )
    return 0


def _speed_study(args: argparse.Namespace, base, controllers: list[str]) -> int:
    """``compare --speed-scale``: the grid over speeds, its table, the fastest speed within the tolerance."""
    import json

    from ..studies import compare
    from ..studies.speed import fastest_within, motor_speed_limits

    if not (args.tolerance > 0 and args.tolerance < float("inf")):
        from ..errors import InvalidArgument

        raise InvalidArgument(f"--tolerance must be a finite number > 0 [mm], got {args.tolerance}")
    robot = base.load_robot()
    limits = motor_speed_limits(base, robot)
    rows = compare(base, controllers, args.mass_scales, batch=args.batch, speed_scales=args.speed_scales)
    fastest = fastest_within(rows, args.tolerance)
    if args.plot:
        from ..viz.speed import plot_speed_study

        plot_speed_study(rows, args.plot, tolerance_mm=args.tolerance, motor_limits=limits)
        _wrote(args.plot, "figure")
    if args.json:
        print(json.dumps(rows))
        return 0
    first = rows[0]
    print(
        f"robot {first['robot']}, plant {first['plant']}, control period {first['control_period'] * 1e3:g} ms; "
        f"the move ({base.reference.kind}) takes {limits.duration:.3g} s at speed x1"
    )
    print(
        f"the motors allow it up to speed x{limits.at_share:.3g} within {limits.share:.0%} of each joint's effort "
        f"and 90 % of its velocity limit (the rest left to the controller; bound by the {limits.binding}), "
        f"x{limits.at_limit:.3g} at 100 %"
    )
    print(
        f"{'controller':<12}{'speed':>6}{'mass':>6}{'move [s]':>10}{'tool max|e| [mm]':>18}{'[mrad]':>9}"
        f"{'worst joint max|e|':>20}{'worst TV(u)':>13}{'sat':>6}"
    )
    for row in rows:
        print(
            f"{row['controller']:<12}{row['speed_scale']:>6g}{row['mass_scale']:>6g}{row['reference_duration']:>10.3g}"
            f"{row['tool_max_position_error_mm']:>18.3g}{row['tool_max_orientation_error_mrad']:>9.3g}"
            f"{max(row['max_abs_position_error']):>20.3e}{max(row['torque_total_variation']):>13.0f}"
            f"{max(row['saturated_fraction']):>6.0%}"
        )
    print(f"fastest tested speed keeping the tool within {args.tolerance:g} mm (every slower one too):")
    for entry in fastest:
        speed = "none of the tested speeds" if entry["fastest_speed"] is None else f"x{entry['fastest_speed']:g}"
        print(f"  {entry['controller']:<12} mass x{entry['mass_scale']:g}: {speed}")
    return 0


def _cmd_montecarlo(args: argparse.Namespace) -> int:
    import json

    from ..controllers import CONTROLLERS
    from ..studies import close_executor
    from ..studies.montecarlo import check_rows_output, montecarlo, summarise, write_rows

    if args.out:  # its format, its writer and its folder, before the study
        check_rows_output(args.out, "--out")
    if args.plot:
        _check_outputs(argparse.Namespace(plot=args.plot))
    base = _scenario_from_args(args)
    controllers = list(CONTROLLERS) if args.controllers is None else args.controllers
    executor = _study_executor(args)
    bar = None
    if not args.json and sys.stderr.isatty():
        try:
            from tqdm import tqdm
        except ImportError:  # the bar is a nicety: pip install 'scara_pin[study]' brings it
            tqdm = None
        if tqdm is not None:
            bar = tqdm(total=args.runs, unit="plant", file=sys.stderr)
    try:
        rows = montecarlo(
            base,
            controllers,
            args.runs,
            args.seed,
            executor=executor,
            batch=args.batch,
            progress=None if bar is None else bar.update,
        )
    except BaseException:
        if executor is not None:  # cancel what waits and stop what runs: one Ctrl-C is enough
            close_executor(executor, cancel=True)
            executor = None
        raise
    finally:
        if bar is not None:
            bar.close()
        if executor is not None:
            close_executor(executor)
    summary = summarise(rows)
    settings = {
        "runs": args.runs,
        "seed": args.seed,
        "controllers": controllers,
        "scenario": base.as_dict(),
        "workers": args.workers,
        "scheduler": args.scheduler,
        "batch": args.batch,
    }
    if args.out:
        write_rows(rows, args.out, settings)
        _wrote(args.out, "rows")
    if args.plot:
        from ..viz import plot_distributions

        plot_distributions(rows, args.plot)
        _wrote(args.plot, "figure")
    if args.json:
        print(json.dumps({"runs": args.runs, "seed": args.seed, "rows": rows, "summary": summary}))
        return 0
    print(f"{args.runs} random plants around robot {rows[0]['robot']}, seed {args.seed}")
    print(
        f"{'controller':<12}{'max|e| median':>16}{'p95':>12}{'max':>12}{'TV(u) p95':>14}   (worst joint)"
        f"{'tool max|e| p95 [mm]':>24}"
    )
    for controller, metrics in summary.items():
        error, variation = metrics["max_abs_position_error"], metrics["torque_total_variation"]
        print(
            f"{controller:<12}{max(error['median']):>16.3e}{max(error['p95']):>12.3e}{max(error['max']):>12.3e}"
            f"{max(variation['p95']):>14.0f}{'':>16}{metrics['tool_max_position_error_mm']['p95']:>21.3g}"
        )
    return 0


def _study_executor(args: argparse.Namespace):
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


def _cmd_tune(args: argparse.Namespace) -> int:
    import json

    from ..studies import close_executor
    from ..studies.tune import scenario_toml, tune, write_scenario

    if args.out:
        from ..files import check_writable

        if not args.out.lower().endswith(".toml"):
            from ..errors import InvalidArgument

            raise InvalidArgument(f"--out must end in .toml, got '{args.out}'")
        check_writable(args.out, "--out")
    base = _scenario_from_args(args)
    executor = _study_executor(args)

    def report(iteration: int, cost: float) -> None:
        if not args.json:
            print(f"iteration {iteration + 1}/{args.iterations}: best cost {cost:.4f}", file=sys.stderr, flush=True)

    try:
        result = tune(
            base,
            seed=args.seed,
            train_plants=args.train_plants,
            test_plants=args.test_plants,
            iterations=args.iterations,
            population=args.population,
            executor=executor,
            progress=report,
            batch=args.batch,
        )
    except BaseException:
        if executor is not None:
            close_executor(executor, cancel=True)
            executor = None
        raise
    finally:
        if executor is not None:
            close_executor(executor)
    if args.out:
        comment = (
            f"Tuned by `scara-pin tune` (seed {args.seed}, {args.train_plants} training plants, CMA-ES, "
            f"{result.evaluations} evaluations); held-out p95 max |e|: "
            f"{result.held_out['tuned']['p95_max_abs_position_error']}"
        )
        write_scenario(args.out, scenario_toml(base, result.tuned, comment))
    if args.json:
        print(json.dumps(result._asdict()))
        return 0
    print(
        f"tuning {base.controller} on {base.robot}: cost {result.start_cost:.4f} -> {result.tuned_cost:.4f} "
        f"on {args.train_plants} training plants ({result.evaluations} evaluations)"
    )
    print(f"held-out plants ({args.test_plants}):")
    for label in ("start", "tuned"):
        held = result.held_out[label]
        errors = " / ".join(f"{x:.2e}" for x in held["p95_max_abs_position_error"])
        variation = " / ".join(f"{x:.0f}" for x in held["median_torque_total_variation"])
        print(f"  {label:<6} p95 max|e| {errors}   median TV(u) {variation}")
    for name in result.tuned:
        if isinstance(result.tuned[name], list):
            start = ", ".join(f"{x:.4g}" for x in result.start[name])
            tuned = ", ".join(f"{x:.4g}" for x in result.tuned[name])
            print(f"  {name:<16} [{start}] -> [{tuned}]")
    if args.out:
        print(f"scenario: {args.out} (run it with `scara-pin simulate --config {args.out}`)")
    return 0


def _add_visual_options(parser: argparse.ArgumentParser, *, live_flag: bool) -> None:
    group = parser.add_argument_group("seeing the run")
    if live_flag:
        group.add_argument("--view", action="store_true", help="show the run in a live meshcat viewer")
    group.add_argument("--html", metavar="PAGE.html", help="write a self-contained playback page")
    group.add_argument("--view-seconds", type=float, metavar="S", help="close the live viewer after S seconds")


def _add_simulate_options(parser: argparse.ArgumentParser) -> None:
    from ..controllers import CONTROLLERS

    parser.add_argument("--config", metavar="SCENARIO.toml", help="a TOML scenario; options given here override it")
    parser.add_argument("--robot", help="catalog name (see `scara-pin robots`) or URDF path [default: scara]")
    parser.add_argument(
        "--lock", action="append", metavar="JOINT[=VALUE]", help="lock a joint (repeatable; replaces the default lock)"
    )
    parser.add_argument(
        "--unlock", action="append", metavar="JOINT", help="free a joint the default locks (a gripper; repeatable)"
    )
    parser.add_argument("--controller", choices=list(CONTROLLERS), help="controller [default: vs]")
    parser.add_argument("--control-period", type=float, metavar="S", help="controller period [s] [default: 0.001]")
    parser.add_argument("--duration", type=float, metavar="S", help="simulated time [s] [default: reference + hold]")
    parser.add_argument("--hold", type=float, metavar="S", help="time the goal is held after the motion [default: 0.5]")
    parser.add_argument(
        "--mass-scale", type=float, metavar="S", help="plant masses/inertias times S; model stays nominal"
    )
    parser.add_argument("--plant-substeps", type=int, metavar="N", help="plant steps per control period [default: 1]")
    parser.add_argument("--integrator", choices=["rk4", "euler"], help="plant integrator [default: rk4]")
    parser.add_argument(
        "--tool-frame", metavar="FRAME", help="frame whose task-space error is reported [default: the robot's tool]"
    )
    _add_plant_options(parser)
    _add_reference_options(parser, speed=True)
    gains = parser.add_argument_group("gains (a number, or one per joint comma-separated)")
    _add_gain_options(gains, lambda text, owners, flag: f"{'/'.join(owners)}: {text}")
    out = parser.add_argument_group("outputs")
    out.add_argument("--out", metavar="FILE.npz", help="save the full result with its metadata")
    out.add_argument("--csv", metavar="FILE.csv", help="save the time series as CSV")
    out.add_argument("--json", action="store_true", help="print one JSON object instead of the summary")
    out.add_argument("--plot", metavar="FIG.png", help="paper-style figures (PNG, SVG or PDF by extension)")
    _add_visual_options(parser, live_flag=True)


def _cmd_ros_controller(args: argparse.Namespace) -> int:
    from ..ros.dds import import_rclpy

    _check_ros_outputs(args)
    import_rclpy()  # one line naming the extra, before any work
    from ..ros.controller import ControllerOptions, run_controller

    scenario = _scenario_from_args(args)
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


def _cmd_ros_sim(args: argparse.Namespace) -> int:
    from ..ros.dds import import_rclpy

    _check_ros_outputs(args)
    import_rclpy()
    from ..ros.sim import SimOptions, run_sim

    scenario = _scenario_from_args(args)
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


def _check_ros_outputs(args: argparse.Namespace) -> None:
    from ..errors import InvalidArgument
    from ..files import check_writable

    for option in ("out", "timing"):
        value = getattr(args, option)
        if value is None:
            continue
        if not value.lower().endswith(".npz"):
            raise InvalidArgument(f"--{option} must end in .npz, got '{value}'")
        check_writable(value, f"--{option}")
    if args.out and args.timing and os.path.realpath(args.out) == os.path.realpath(args.timing):
        raise InvalidArgument(f"--out and --timing name the same file '{args.out}'")


def _add_ros_options(parser: argparse.ArgumentParser, *, controller: bool) -> None:
    from ..ros.driver import EXECUTORS

    group = parser.add_argument_group("ROS 2")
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
        type=_names,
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
        group.add_argument(
            "--stale-periods",
            type=int,
            default=3,
            metavar="N",
            help="the watchdog trips after N periods without a state [default: %(default)s]",
        )
        group.add_argument("--estimator", metavar="NAME", help="estimate velocities from positions (drives without)")
        group.add_argument(
            "--start-tolerance",
            type=float,
            default=0.01,
            metavar="X",
            help="largest gap between the arm and the move's start [rad or m] [default: %(default)s]",
        )
        group.add_argument(
            "--diagnostics-rate", type=float, default=10.0, metavar="HZ", help="~/diagnostics rate [default: 10]"
        )
        group.add_argument(
            "--wait-for-states", type=float, metavar="S", help="give up after S s without a joint state [default: wait]"
        )
        group.add_argument(
            "--delay-ticks", type=int, default=0, metavar="N", help="the delay vs-implicit predicts over [default: 0]"
        )
    else:
        group.add_argument("--rate", type=float, metavar="HZ", help="states per second [default: 1 / control period]")
        group.add_argument("--lockstep", action="store_true", help="wait for each tick's command (reproducible)")
        group.add_argument(
            "--duration", type=float, metavar="S", help="end after S s of plant time [default: until SIGINT/SIGTERM]"
        )


def _add_ros_scenario_options(parser: argparse.ArgumentParser, *, plant: bool) -> None:
    from ..controllers import CONTROLLERS

    parser.add_argument(
        "--config", metavar="SCENARIO.toml", help="a TOML scenario (as simulate's); options override it"
    )
    parser.add_argument("--robot", help="catalog name or URDF path [default: scara]")
    parser.add_argument("--lock", action="append", metavar="JOINT[=VALUE]", help="lock a joint (repeatable)")
    parser.add_argument("--unlock", action="append", metavar="JOINT", help="free a joint the default locks")
    parser.add_argument("--control-period", type=float, metavar="S", help="controller period [s] [default: 0.001]")
    parser.add_argument("--hold", type=float, metavar="S", help="time the goal is held after the motion [s]")
    if plant:
        parser.add_argument("--mass-scale", type=float, metavar="S", help="plant masses/inertias times S")
        parser.add_argument("--plant-substeps", type=int, metavar="N", help="plant steps per period [default: 1]")
        parser.add_argument("--integrator", choices=["rk4", "euler"], help="plant integrator [default: rk4]")
        _add_plant_options(parser)
    else:
        parser.add_argument("--controller", choices=list(CONTROLLERS), help="controller [default: vs]")
        gains = parser.add_argument_group("gains (a number, or one per joint comma-separated)")
        _add_gain_options(gains, lambda text, owners, flag: f"{'/'.join(owners)}: {text}")


def _add_cluster_timeout(parser: argparse.ArgumentParser) -> None:
    from ..studies.runner import CLUSTER_TIMEOUT

    parser.add_argument(
        "--cluster-timeout",
        type=float,
        default=CLUSTER_TIMEOUT,
        metavar="S",
        help=f"give up reaching the scheduler, or waiting with no worker, after S s [default: {CLUSTER_TIMEOUT:g}]",
    )


class _OneLineParser(argparse.ArgumentParser):
    """Usage errors as one line on stderr and exit code 2."""

    def error(self, message: str):  # type: ignore[override]
        """Print ``message`` on one line and exit 2."""
        self.exit(2, f"scara-pin: error: {message} (see `{self.prog} --help`)\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``scara-pin`` (all subcommands)."""
    from ..studies.runner import DEFAULT_BATCH

    parser = _OneLineParser(
        prog="scara-pin", description="Sliding-mode control of robot arms on Pinocchio (Mendes et al. 2002)."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    robots = sub.add_parser("robots", help="list the arms that load, with their DOF")
    robots.set_defaults(func=_cmd_robots)
    simulate = sub.add_parser("simulate", help="run a closed-loop simulation (default: the paper's case)")
    _add_simulate_options(simulate)
    simulate.set_defaults(func=_cmd_simulate)
    compare = sub.add_parser("compare", help="controllers x plant mass scales on one scenario, side by side")
    _add_study_scenario_options(compare)
    compare.add_argument(
        "--mass-scale",
        dest="mass_scales",
        type=_scales,
        default=[1.0],
        metavar="S,S,...",
        help="plant mass scales [default: 1.0]",
    )
    compare.add_argument(
        "--batch",
        type=int,
        default=DEFAULT_BATCH,
        metavar="B",
        help=f"cells per lockstep batch [default: {DEFAULT_BATCH}]",
    )
    compare.add_argument(
        "--speed-scale",
        dest="speed_scales",
        type=_speed_scales,
        default=None,
        metavar="S,S,...",
        help="the speed study: run the move at these scales of its time law (1 = as planned)",
    )
    compare.add_argument(
        "--tolerance",
        type=float,
        default=1.0,
        metavar="MM",
        help="the speed study's tolerance of the tool's position error [mm] [default: 1]",
    )
    compare.add_argument("--json", action="store_true", help="print a JSON list of rows")
    compare.add_argument("--plot", metavar="FIG.png", help="the controllers side by side (PNG, SVG or PDF)")
    compare.set_defaults(func=_cmd_compare)
    study = sub.add_parser("montecarlo", help="every controller on N seeded random plants (local cores or Dask)")
    _add_study_scenario_options(study)
    study.add_argument("--runs", type=int, default=32, metavar="N", help="random plants [default: 32]")
    study.add_argument("--seed", type=int, default=0, metavar="S", help="the study's seed [default: 0]")
    study.add_argument("--workers", type=int, default=None, metavar="K", help="local processes [default: all cores]")
    study.add_argument("--scheduler", metavar="ADDRESS", help="run on this Dask scheduler (tcp://host:8786)")
    _add_cluster_timeout(study)
    study.add_argument(
        "--batch",
        type=int,
        default=DEFAULT_BATCH,
        metavar="B",
        help=f"runs per lockstep batch [default: {DEFAULT_BATCH}]",
    )
    study.add_argument("--json", action="store_true", help="print runs, seed, rows and summary as JSON")
    study.add_argument("--out", metavar="ROWS.csv", help="write the rows (.csv or .parquet) with the settings")
    study.add_argument("--plot", metavar="FIG.png", help="the distributions per controller")
    study.set_defaults(func=_cmd_montecarlo)
    tuner = sub.add_parser("tune", help="tune a controller's gains by CMA-ES on random plants (held-out report)")
    _add_study_scenario_options(tuner)
    tuner.add_argument("--controller", help="the controller to tune [default: vs]")
    tuner.add_argument("--seed", type=int, default=0, metavar="S", help="seeds the plants and CMA-ES [default: 0]")
    tuner.add_argument("--train-plants", type=int, default=8, metavar="N", help="training plants [default: 8]")
    tuner.add_argument("--test-plants", type=int, default=16, metavar="N", help="held-out plants [default: 16]")
    tuner.add_argument("--iterations", type=int, default=12, metavar="N", help="CMA-ES generations [default: 12]")
    tuner.add_argument("--population", type=int, default=8, metavar="N", help="candidates per generation [default: 8]")
    tuner.add_argument("--workers", type=int, default=None, metavar="K", help="local processes [default: all cores]")
    tuner.add_argument("--scheduler", metavar="ADDRESS", help="run on this Dask scheduler")
    _add_cluster_timeout(tuner)
    tuner.add_argument(
        "--batch",
        type=int,
        default=DEFAULT_BATCH,
        metavar="B",
        help=f"plants per lockstep batch [default: {DEFAULT_BATCH}]",
    )
    tuner.add_argument("--json", action="store_true", help="print the result as JSON")
    tuner.add_argument("--out", metavar="TUNED.toml", help="write the tuned gains as a scenario")
    _add_gain_options(
        tuner, lambda text, owners, flag: argparse.SUPPRESS if flag else f"starting {'/'.join(owners)} gain"
    )
    tuner.set_defaults(func=_cmd_tune)
    ros_controller = sub.add_parser(
        "ros-controller", help="a controller as a ROS 2 node on ros2_control's effort interface (extra: ros)"
    )
    _add_ros_scenario_options(ros_controller, plant=False)
    _add_ros_options(ros_controller, controller=True)
    ros_controller.set_defaults(func=_cmd_ros_controller)
    ros_sim = sub.add_parser("ros-sim", help="the project's plant as a ROS 2 arm to test a controller against")
    _add_ros_scenario_options(ros_sim, plant=True)
    _add_ros_options(ros_sim, controller=False)
    ros_sim.set_defaults(func=_cmd_ros_sim)
    view = sub.add_parser("view", help="replay a saved run in meshcat (live, or as a playback page)")
    view.add_argument("result", metavar="RUN.npz", help="a result saved by `simulate --out`")
    _add_visual_options(view, live_flag=True)
    view.set_defaults(func=_cmd_view)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (2 for bad input)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, or a usage error already printed on one line
        return int(exc.code or 0)
    try:
        with _stop_on_signals():
            return int(args.func(args))
    except (ScaraPinError, argparse.ArgumentTypeError) as exc:
        print(f"scara-pin: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("scara-pin: interrupted; nothing was written", file=sys.stderr)
        return 130
    except Stopped as stop:
        print(f"scara-pin: stopped by {signal.Signals(stop.signum).name}; nothing was written", file=sys.stderr)
        return 128 + stop.signum
    except BrokenPipeError:  # `scara-pin ... | head`: the reader left; not an error of ours
        sys.stdout = open(os.devnull, "w")
        return 0


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


if __name__ == "__main__":
    sys.exit(main())
