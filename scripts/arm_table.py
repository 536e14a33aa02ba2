"""The arms guide's table (docs/guides/arms.md): each catalog arm and tests/urdf's URDFs, by default scenario.

For each arm: DOF, joints locked by default (grippers), how much the default move was slowed to
fit half the effort, the move's duration, and the maximum position error of ``vs`` and ``vs-eq``
at nominal and 1.2x plant mass (with ``vs``'s peak torque over its limit), and ``vs`` on the
realistic plant (``--plant realistic``) against the tolerance its gains state (largest ratio).

    python scripts/arm_table.py [--arms ur5,panda,...]

``--light URDF_OR_NAME,...`` prints instead, per arm, ``vs-implicit`` on the realistic plant at
nominal and 1.2x mass: the worst joint's max |e|, what :func:`scara_pin.tuning.friction_limit`
predicts there (friction against the stiffness the loop allows, or the friction integral's lag),
TV(u), and the largest torque sweep on the law's own model (full effort ranges a second,
:func:`scara_pin.loop.preflight.chatter_rate`: above 2 the loop's HardwareWarning names it).
``--layer-only`` runs the same without the friction integral (``integral_rate = 0``).

``--tolerance`` prints instead, per arm, each sliding-mode law's largest ratio of the realistic
run's max |e| to the tolerance its gains state, and the largest over all of them.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from scara_pin import known_robot_names
from scara_pin.loop.preflight import chatter_rate
from scara_pin.metrics import tracking_metrics
from scara_pin.scenario import Scenario
from scara_pin.tuning import friction_limit

EXTERNAL = Path(__file__).resolve().parents[1] / "tests" / "urdf"


def row(spec: str, label: str) -> str:
    cells = {}
    first = None
    for controller in ("vs", "vs-eq"):
        for mass in (1.0, 1.2):
            simulation = Scenario(robot=spec, controller=controller, mass_scale=mass).build()
            result = simulation.run()
            metrics = tracking_metrics(result)
            cells[controller, mass] = metrics.max_abs_position_error.max()
            if first is None:
                first = simulation, result, float(np.max(metrics.max_abs_torque / result.effort_limit))
    realistic = Scenario(robot=spec, controller="vs", plant={"preset": "realistic"}).build()
    realistic_error = tracking_metrics(realistic.run()).max_abs_position_error
    tolerance = np.array(realistic.metadata["tracking_tolerance"])
    simulation, result, effort = first
    locked = ", ".join(simulation.plant.locked_joints) or "-"
    scale = simulation.metadata["reference_time_scale"]
    slowed = f"x{scale:.2f}" if scale != 1.0 else "-"
    return (
        f"| {label} | {simulation.plant.nv} | {locked} | {slowed} | "
        f"{simulation.reference.duration:.2f} | {cells['vs', 1.0]:.1e} | {effort:.2f} | {cells['vs', 1.2]:.1e} | "
        f"{cells['vs-eq', 1.0]:.1e} | {cells['vs-eq', 1.2]:.1e} | {realistic_error.max():.1e} | "
        f"{np.max(realistic_error / tolerance):.2f} |"
    )


def light_row(spec: str, controller: str = "vs-implicit", gains: dict | None = None) -> str:
    cells = []
    for mass in (1.0, 1.2):
        realistic = {"preset": "realistic"}
        scenario = Scenario(robot=spec, controller=controller, mass_scale=mass, plant=realistic, gains=gains or {})
        simulation = scenario.build()
        result = simulation.run()
        metrics = tracking_metrics(result)
        error = metrics.max_abs_position_error
        worst = int(np.argmax(error))
        model = simulation.controller.robot
        limit = friction_limit(controller, model, simulation.reference, simulation.controller.parameters(), 1e-3)
        predicted = float("nan") if limit is None else limit.error[worst]
        variation = metrics.torque_total_variation.sum()
        sweep = chatter_rate(simulation.controller, simulation.reference, simulation.control_period).max()
        cells.append(
            f"{model.joint_names[worst]} | {error[worst]:.3g} | {predicted:.3g} | {variation:.3g} | {sweep:.2g}"
        )
    return f"| {Path(spec).stem} | " + " | ".join(cells) + " |"


LAWS = ("vs", "vs-implicit", "vs-eq", "sta")


def tolerance_row(spec: str, label: str) -> tuple[str, float, str]:
    ratios = {}
    for controller in LAWS:
        simulation = Scenario(robot=spec, controller=controller, plant={"preset": "realistic"}).build()
        error = tracking_metrics(simulation.run()).max_abs_position_error
        ratios[controller] = float(np.max(error / np.array(simulation.metadata["tracking_tolerance"])))
    worst = max(ratios, key=ratios.__getitem__)
    return f"| {label} | " + " | ".join(f"{ratios[c]:.2f}" for c in LAWS) + " |", ratios[worst], worst


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arms", help="comma-separated catalog names or tests/urdf file stems (default: all)")
    parser.add_argument("--light", help="comma-separated URDF paths or names: vs-implicit, realistic plant (see above)")
    parser.add_argument("--layer-only", action="store_true", help="--light without the friction integral")
    parser.add_argument("--tolerance", action="store_true", help="realistic error / stated tolerance, four laws")
    args = parser.parse_args()
    if args.light:
        print(
            "| arm | worst joint | max abs e [rad] | friction limit [rad] | TV(u) [N m] | sweep [1/s] "
            "| x1.2: worst joint | max abs e | friction limit | TV(u) | sweep |"
        )
        print("|---|---|---|---|---|---|---|---|---|---|---|")
        gains = {"integral_rate": 0.0} if args.layer_only else None
        for spec in args.light.split(","):
            print(light_row(spec, gains=gains), flush=True)
        return
    arms = [(name, name) for name in known_robot_names() if name != "scara"]
    arms += [(str(path), f"{path.stem} (tests/urdf)") for path in sorted(EXTERNAL.glob("*.urdf"))]
    if args.arms:
        wanted = set(args.arms.split(","))
        arms = [(spec, label) for spec, label in arms if spec in wanted or Path(spec).stem in wanted]
    if args.tolerance:
        print("| arm | " + " | ".join(LAWS) + " |")
        print("|---|" + "---|" * len(LAWS))
        worst = (0.0, "", "")
        for spec, label in arms:
            line, ratio, law = tolerance_row(spec, label)
            print(line, flush=True)
            worst = max(worst, (ratio, law, label))
        print(f"{len(arms) * len(LAWS)} runs; largest ratio {worst[0]:.2f} ({worst[1]} on {worst[2]})")
        return
    print(
        "| arm | DOF | locked by default | move slowed | move [s] | vs: max abs e [rad] | vs: max abs u / limit "
        "| vs, plant mass x1.2 | vs-eq | vs-eq, plant mass x1.2 | vs, realistic plant | realistic e / tolerance |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for spec, label in arms:
        print(row(spec, label), flush=True)


if __name__ == "__main__":
    main()
