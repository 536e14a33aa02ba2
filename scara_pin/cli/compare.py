"""``scara-pin compare``: controllers x plant mass scales side by side, or the speed study with ``--speed-scale``."""

from __future__ import annotations

import argparse

from .options import add_study_scenario_options, scenario_from_args
from .outputs import check_outputs, wrote
from .values import parse_scales, parse_speed_scales


def register(sub) -> None:
    """Add the ``compare`` command to the subparsers ``sub``."""
    from ..studies.runner import DEFAULT_BATCH

    compare = sub.add_parser("compare", help="controllers x plant mass scales on one scenario, side by side")
    add_study_scenario_options(compare)
    compare.add_argument(
        "--mass-scale",
        dest="mass_scales",
        type=parse_scales,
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
        type=parse_speed_scales,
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
    compare.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the comparison (or the speed study) and print its table or JSON."""
    import json

    from ..controllers import CONTROLLERS
    from ..studies import compare

    if args.plot:
        check_outputs(argparse.Namespace(plot=args.plot))
    base = scenario_from_args(args)
    controllers = list(CONTROLLERS) if args.controllers is None else args.controllers
    if args.speed_scales is not None:
        return _speed_study(args, base, controllers)
    rows = compare(base, controllers, args.mass_scales, batch=args.batch)
    if args.plot:
        from ..viz import plot_comparison

        plot_comparison(rows, args.plot)
        wrote(args.plot, "figure")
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
        wrote(args.plot, "figure")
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
