"""Reproduce the paper's simulation (section 5) and set our figures beside its own.

Runs the paper's case, parameters (23) and reference (24), with the paper's 1 ms zero-order
hold and with a ten times finer controller period; the experiment's boundary layers (25); and,
beyond the paper, the other controllers with the nominal and a 30 % heavier plant.

    python scripts/reproduce_paper.py            # full report
    python scripts/reproduce_paper.py --quick    # the 1 ms case and the analysis only (CI)
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from scara_pin import paper
from scara_pin.metrics import tracking_metrics
from scara_pin.scenario import Scenario
from scara_pin.tuning import boundary_layer_contraction, rule_gains


def row(label, result):
    m = tracking_metrics(result)
    early = tracking_metrics(result, stop=0.5).torque_total_variation
    late = tracking_metrics(result, start=0.8).torque_total_variation
    print(
        f"| {label:<34} | {fmt(m.max_abs_position_error)} | {fmt(m.max_abs_velocity_error)} "
        f"| {fmt(m.max_abs_torque, '.1f')} | {fmt(early, '.0f')} | {fmt(late, '.1f')} |"
    )


def fmt(values, spec=".1e"):
    return " / ".join(format(x, spec) for x in values)


def chattering_analysis(scenario: Scenario) -> None:
    simulation = scenario.build()
    robot, controller = simulation.plant, simulation.controller
    gain = controller.switching_gain * controller.k2 / controller.boundary_layer
    print("\nBoundary-layer stability under a held torque (radius of I - T H^-1 u0 k2/eps; > 1 chatters):")
    grid = np.arange(0.0, 1.501, 0.01)
    radius = np.array(
        [boundary_layer_contraction(robot, np.array([0.0, q2]), gain, scenario.control_period) for q2 in grid]
    )
    for q2, value in zip(grid[::10], radius[::10], strict=True):
        print(f"  q2 = {q2:4.2f} rad: {value:5.3f}")
    crossing = grid[np.argmax(radius < 1.0)]
    result = simulation.run()
    du = np.diff(result.tau, axis=0)
    # A chattering tick reverses a large torque step of the tick before.
    flips = np.flatnonzero(np.any((du[1:] * du[:-1] < 0) & (np.abs(du[1:]) > 10.0) & (np.abs(du[:-1]) > 10.0), axis=1))
    last = result.t[flips[-1] + 1] if flips.size else float("nan")
    q2_then = np.interp(last, result.t, result.position[:, 1])
    print(f"  predicted: chattering stops once q2 passes {crossing:.2f} rad")
    print(
        f"  simulated: {flips.size} ticks reverse a torque step > 10 N m; the last at t = {last:.3f} s, "
        f"where q2 = {q2_then:.2f} rad"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="only the 1 ms case and the analysis")
    args = parser.parse_args()

    base = Scenario()
    reference = base.trajectory(base.load_robot())
    print(
        f"Reference (24): duration {reference.duration:.4f} s (triangular for joint 1, cruise "
        f"{reference.cruise_velocity[0]:.3f} rad/s < 3.0; joint 2 cruises at "
        f"{reference.cruise_velocity[1]:.3f} rad/s); "
        f"deceleration starts at {reference.blend_time[0]:.3f} s (the paper: 'near 0.75 s')."
    )
    print("\nPaper (simulation): max |e| ~2.0e-3 rad, max |de| ~2.0e-2 rad/s, chattering only at the beginning.")
    print("Paper (experiment): max |e| ~2.0e-2 rad, max |de| ~1.0e-1 rad/s.\n")
    print(
        "| run (joint 1 / joint 2)            | max abs e [rad] | max abs de [rad/s] | max abs u [N m] "
        "| TV(u), t < 0.5 s | TV(u), t > 0.8 s |"
    )
    print("|---|---|---|---|---|---|")
    row("paper (23), T = 1 ms (paper's ZOH)", base.build().run())
    if not args.quick:
        row("paper (23), T = 0.1 ms", dataclasses.replace(base, control_period=1e-4).build().run())
        experiment = dict(paper.PAPER_GAINS, boundary_layer=paper.EXPERIMENT_BOUNDARY_LAYER)
        row("experiment eps (25), T = 1 ms", dataclasses.replace(base, gains=experiment).build().run())
        robot = base.load_robot()
        tuned = rule_gains("vs", robot, base.trajectory(robot), base.control_period)
        row("vs, gains by scara_pin.tuning, 1 ms", dataclasses.replace(base, gains=tuned).build().run())
        implicit = dataclasses.replace(base, controller="vs-implicit")
        row("vs-implicit, paper (23), 1 ms", implicit.build().run())
        relay = dict(paper.PAPER_GAINS, boundary_layer=[0.0, 0.0])
        row("vs-implicit, ideal relay (eps 0), 1 ms", dataclasses.replace(implicit, gains=relay).build().run())
        row(
            "vs-implicit per joint (diag H^-1), 1 ms",
            dataclasses.replace(implicit, gains={"coupled": False}).build().run(),
        )
        for plant in ({}, {"preset": "realistic"}):
            label = "realistic plant" if plant else "ideal plant"
            for name in ("vs", "vs-implicit", "vs-eq", "sta"):
                scenario = dataclasses.replace(base, controller=name, plant=plant)
                row(f"{name}, {label}, 1 ms", scenario.build().run())
        for scale in (1.0, 1.3):
            for name in ("vs", "vs-implicit", "vs-eq", "sta", "ct", "pdg", "pid"):
                scenario = dataclasses.replace(base, controller=name, mass_scale=scale)
                row(f"{name}, plant mass x{scale}, T = 1 ms", scenario.build().run())
    chattering_analysis(base)


if __name__ == "__main__":
    main()
