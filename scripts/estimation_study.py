"""Velocity from positions: each estimator's lag, noise and effect on tracking, on the realistic plant.

A drive that reports positions only (here: the realistic SCARA's encoder, 400 000 counts per
revolution, read every 1 ms) leaves the velocity to the loop. For each estimator of
scara_pin.estimation this measures, against the true velocity:

1. the estimator alone on the paper's move (the reference's positions through the encoder);
2. in closed loop, per controller: the estimate's lag and noise against that run's true
   velocity, and what it does to tracking (max |e|, TV(u)).

The estimate a controller saw is replayed from the logged true positions through the same
encoder (quantisation, noise stream and estimator are deterministic), so nothing is estimated twice
differently.

    python scripts/estimation_study.py [--quick] [--noise RAD]
"""

from __future__ import annotations

import argparse

import numpy as np

from scara_pin.estimation import acceleration_bound, estimate_quality
from scara_pin.metrics import tracking_metrics
from scara_pin.plant import REALISTIC_SCARA
from scara_pin.robot import load_robot
from scara_pin.scenario import Scenario

# The estimators compared, as changes of the realistic preset's [plant] table.
ESTIMATORS = {
    "exact velocity (no encoder)": {"encoder_counts": None, "velocity_cutoff": None},
    "difference, raw": {"velocity_estimator": {"name": "difference", "cutoff": None}},
    "difference, 100 Hz (the preset)": {},
    "levant 1, L = arm's bound": {"velocity_estimator": "levant"},
    "levant 1, L = 40 rad/s^2": {"velocity_estimator": {"name": "levant", "lipschitz": 40.0}},
    "levant 2, L = 4000 rad/s^3": {"velocity_estimator": {"name": "levant", "order": 2, "lipschitz": 4000.0}},
}
CONTROLLERS = ("vs", "vs-implicit", "vs-eq", "sta", "pd", "ct")


def replayed_estimate(scenario: Scenario, result) -> np.ndarray:
    """The velocity the controller saw: the logged true positions through a fresh copy of the run's encoder."""
    robot = load_robot(scenario.robot)
    plant = scenario.plant_spec(robot).build(robot)
    if plant.encoder is None:
        return result.v
    encoder = plant.encoder
    position = robot.coordinates(result.q)
    encoder.reset(position[0])
    return np.array([encoder.measure(row, result.control_period)[1] for row in position])


def fmt(values, spec=".2g") -> str:
    return " / ".join(format(x, spec) for x in values)


def open_loop(noise: float) -> None:
    """The estimators on the paper's move itself (no loop): positions of the reference, quantised."""
    base = Scenario(plant={"preset": "realistic", "sensor_noise": noise or None, "encoder_counts": 400000})
    robot = load_robot(base.robot)
    period = base.control_period
    reference = Scenario().build(robot).run().reference  # the move at the run's ticks
    print(
        "| estimator (the move's positions, 400 000 counts/rev, 1 ms) | lag [ms] | rms(v_est - v) [rad/s] "
        "| noise (high-passed) [rad/s] |"
    )
    print("|---|---|---|---|")
    for label, changes in ESTIMATORS.items():
        if changes.get("encoder_counts", 0) is None:
            continue
        plant = base.with_controller(base.controller, plant={**base.plant, **changes}).plant_spec(robot).build(robot)
        encoder = plant.encoder
        assert encoder is not None
        encoder.reset(reference.q[0])
        estimate = np.array([encoder.measure(row, period)[1] for row in reference.q])
        quality = estimate_quality(estimate, reference.v, period)
        print(f"| {label} | {fmt(quality.lag * 1e3, '.2f')} | {fmt(quality.rms_error)} | {fmt(quality.noise)} |")


def closed_loop(controllers, noise: float) -> None:
    print("| controller | estimator | lag [ms] | noise [rad/s] | max abs e [rad] | TV(u) [N m] |")
    print("|---|---|---|---|---|---|")
    for controller in controllers:
        for label, changes in ESTIMATORS.items():
            plant = {"preset": "realistic", **changes}
            if noise and plant.get("encoder_counts", 1) is not None:
                plant.update(sensor_noise=noise, encoder_counts=400000)
            scenario = Scenario(plant=plant).with_controller(controller)
            result = scenario.build().run()
            metrics = tracking_metrics(result)
            if "encoder_counts" in changes:
                lag = noise_text = "-"
            else:
                quality = estimate_quality(replayed_estimate(scenario, result), result.v, result.control_period)
                lag, noise_text = fmt(quality.lag * 1e3, ".2f"), fmt(quality.noise)
            print(
                f"| {controller} | {label} | {lag} | {noise_text} | {fmt(metrics.max_abs_position_error)} "
                f"| {fmt(metrics.torque_total_variation, '.0f')} |"
            )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one controller (CI)")
    parser.add_argument("--noise", type=float, default=0.0, help="encoder position noise [rad] (default none)")
    args = parser.parse_args()
    robot = REALISTIC_SCARA.rigid_body(load_robot("scara"))
    print(
        f"the realistic SCARA's acceleration bound (Levant's L, order 1): {fmt(acceleration_bound(robot), '.0f')} "
        "rad/s^2"
    )
    open_loop(args.noise)
    print()
    closed_loop(CONTROLLERS[:1] if args.quick else CONTROLLERS, args.noise)


if __name__ == "__main__":
    main()
