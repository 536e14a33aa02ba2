"""The paper's experiment on a realistic plant: what each unmodelled effect explains.

The paper ran its law on the real SCARA with the experiment's boundary layers (25), at 1 ms, and
reports errors about ten times the simulation's (about 2e-2 rad and 1e-1 rad/s), a torque that stays
positive through the motion (the arm lags), an effort that drops after t = 0.75 s (braking), and
noisier torques; it blames friction, actuator dynamics, sensor noise and inexact parameters. This
runs the same controller on the ideal plant, on each effect of the realistic preset alone
(scara_pin.plant.REALISTIC_SCARA: every number and its source documented there), on all of them
together, and, as a sensitivity the paper's data cannot settle, with a rotor inertia added.

    python scripts/reproduce_experiment.py [--plot FIG.png] [--quick]
"""

from __future__ import annotations

import argparse

import numpy as np

from scara_pin import paper
from scara_pin.metrics import tracking_metrics
from scara_pin.plant import REALISTIC_SCARA
from scara_pin.scenario import Scenario

EXPERIMENT = {"boundary_layer": paper.EXPERIMENT_BOUNDARY_LAYER}
FULL = REALISTIC_SCARA.as_dict()
ALONE = {
    "masses +10 %": {"mass_scale": FULL["mass_scale"]},
    "friction": {"friction": FULL["friction"]},
    "actuator lag (Table A3)": {"actuator_lag": tuple(FULL["actuator_lag"])},
    "encoder + velocity filter": {"encoder_counts": FULL["encoder_counts"], "velocity_cutoff": FULL["velocity_cutoff"]},
    "one tick of delay": {"delay_ticks": FULL["delay_ticks"]},
}
ROTOR = (0.5, 0.2)  # [kg m^2] reflected rotor inertia, assumed: the paper gives no motor or gear data


def run(plant: dict):
    return Scenario(gains=EXPERIMENT, plant=plant).build().run()


def describe(result) -> dict:
    metrics = tracking_metrics(result)
    moving = (result.t > 0.05) & (result.t < 1.35)
    accelerating = (result.t > 0.05) & (result.t < 0.70)
    braking = (result.t > 0.80) & (result.t < 1.35)
    return {
        "e": metrics.max_abs_position_error,
        "de": metrics.max_abs_velocity_error,
        "tv": metrics.torque_total_variation,
        "positive": (result.tau[moving] > 0).mean(axis=0),
        "accelerating": result.tau[accelerating].mean(axis=0),
        "braking": result.tau[braking].mean(axis=0),
    }


def fmt(values, spec=".1e"):
    return " / ".join(format(x, spec) for x in values)


def table(rows: list[tuple[str, dict]]) -> None:
    print(
        "| plant (experiment's eps (25), 1 ms) | max abs e [rad] | max abs de [rad/s] | TV(u) [N m] "
        "| torque > 0 while moving | mean u, 0.05-0.7 s [N m] | mean u, 0.8-1.35 s [N m] |"
    )
    print("|---|---|---|---|---|---|---|")
    print("| paper's report (experiment) | ~2e-2 | ~1e-1 | noisier | positive (the arm lags) | | drops (braking) |")
    for label, d in rows:
        print(
            f"| {label} | {fmt(d['e'])} | {fmt(d['de'])} | {fmt(d['tv'], '.0f')} | {fmt(d['positive'], '.0%')} "
            f"| {fmt(d['accelerating'], '.1f')} | {fmt(d['braking'], '.1f')} |"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plot", metavar="FIG.png", help="paper-style figures of the realistic run")
    parser.add_argument("--quick", action="store_true", help="ideal and realistic only (CI)")
    args = parser.parse_args()
    rows = [("ideal (the simulation's plant)", describe(run({})))]
    if not args.quick:
        rows += [(f"{label} alone", describe(run(plant))) for label, plant in ALONE.items()]
    realistic = run({"preset": "realistic"})
    rows.append(("all: realistic preset", describe(realistic)))
    if not args.quick:
        rows.append(
            (
                f"all + rotor inertia {ROTOR[0]} / {ROTOR[1]} kg m^2 (assumed)",
                describe(run({"preset": "realistic", "armature": ROTOR})),
            )
        )
    table(rows)
    if args.plot:
        from scara_pin import load_robot
        from scara_pin.viz import plot_result

        plot_result(realistic, args.plot, robot=load_robot("scara"))  # the robot adds the tool's error row
        print(f"figure: {args.plot}")


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    main()
