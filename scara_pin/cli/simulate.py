"""``scara-pin simulate``: one closed-loop run, its summary (or JSON), and the files and views asked for."""

from __future__ import annotations

import argparse
import sys

from .options import (
    add_controller_option,
    add_duration_option,
    add_gains_group,
    add_model_option,
    add_plant_model_options,
    add_plant_options,
    add_reference_options,
    add_scenario_options,
    add_tool_frame_option,
    add_visual_options,
    scenario_from_args,
)
from .outputs import check_outputs, live_view, write_outputs

__all__ = ["summary_json"]


def register(sub) -> None:
    """Add the ``simulate`` command to the subparsers ``sub``."""
    simulate = sub.add_parser("simulate", help="run a closed-loop simulation (default: the paper's case)")
    add_options(simulate)
    simulate.set_defaults(func=run)


def add_options(parser: argparse.ArgumentParser) -> None:
    """The scenario, its plant, move and gains, and what to write or show."""
    add_scenario_options(parser)
    add_controller_option(parser)
    add_model_option(parser)
    add_duration_option(parser)
    add_plant_model_options(parser)
    add_tool_frame_option(parser)
    add_plant_options(parser)
    add_reference_options(parser, speed=True)
    add_gains_group(parser)
    out = parser.add_argument_group("outputs")
    out.add_argument("--out", metavar="FILE.npz", help="save the full result with its metadata")
    out.add_argument("--csv", metavar="FILE.csv", help="save the time series as CSV")
    out.add_argument("--json", action="store_true", help="print one JSON object instead of the summary")
    out.add_argument("--plot", metavar="FIG.png", help="paper-style figures (PNG, SVG or PDF by extension)")
    add_visual_options(parser, live_flag=True)


def run(args: argparse.Namespace) -> int:
    """Run the scenario and print its summary (or JSON); write the files asked for."""
    import json

    from ..loop import chattering_finding, torque_sweep_rate
    from ..metrics import tool_metrics, tracking_metrics, with_tool_path

    scenario = scenario_from_args(args)
    check_outputs(args)
    simulation = scenario.build()
    for warning in simulation.warnings:
        print(f"scara-pin: warning: {warning}", file=sys.stderr)
    result = with_tool_path(simulation.run(), simulation.controller.robot, scenario.tool_frame)
    for violation in result.joint_limit_violations:
        print(f"scara-pin: warning: {violation_line(violation)}", file=sys.stderr)
    if simulation.effects.ideal:  # on its own model: what a hardware user must hear before the first run
        rate = torque_sweep_rate(result.tau, result.effort_limit, result.sim_time_s)
        finding = chattering_finding(
            result.controller, rate, result.joint_names, result.control_period, where="in this run"
        )
        if finding is not None:
            print(f"scara-pin: warning: {finding}", file=sys.stderr)
    metrics, tool = tracking_metrics(result), tool_metrics(result)
    write_outputs(args, result, simulation.controller.robot)
    if args.json:
        print(json.dumps(summary_json(result, metrics, tool)))
    else:
        print(_format_summary(result, metrics, tool))
    live_view(args, result, simulation.controller.robot)
    return 0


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
        lines.append(violation_line(violation))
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


def violation_line(violation) -> str:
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
