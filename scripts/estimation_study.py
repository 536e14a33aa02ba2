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

from scara_pin.errors import DivergenceError
from scara_pin.estimation import acceleration_bound, estimate_quality
from scara_pin.metrics import tracking_metrics
from scara_pin.plant import REALISTIC_SCARA
from scara_pin.robot import load_robot
from scara_pin.scenario import Scenario

SIGMA = 2 * np.pi / REALISTIC_SCARA.encoder_counts / np.sqrt(12)  # [rad] the quantisation's standard deviation
MAX_LAG = 0.02  # [s] the lag search's range; a lag at its edge is printed as ">"

# The estimators compared, as changes of the realistic preset's [plant] table.
ESTIMATORS = {
    "exact velocity (no encoder)": {"encoder_counts": None, "velocity_cutoff": None},
    "difference, raw": {"velocity_estimator": {"name": "difference", "cutoff": None}},
    "difference, 100 Hz (the preset)": {},
    "levant 1, L = arm's bound": {"velocity_estimator": "levant"},
    "levant 1, L = 40 rad/s^2": {"velocity_estimator": {"name": "levant", "lipschitz": 40.0}},
    "levant 2, L = 1e4 rad/s^3": {"velocity_estimator": {"name": "levant", "order": 2, "lipschitz": 1e4}},
    "kalman, S = 1e5 rad^2/s^5": {
        "velocity_estimator": {"name": "kalman", "jerk_density": 1e5, "position_noise": SIGMA}
    },
    "kalman, S = 1e7 rad^2/s^5": {
        "velocity_estimator": {"name": "kalman", "jerk_density": 1e7, "position_noise": SIGMA}
    },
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


def fmt_lag(lag) -> str:
    return " / ".join(f">{MAX_LAG * 1e3:g}" if abs(x) >= MAX_LAG * 0.999 else f"{x * 1e3:.2f}" for x in lag)


def open_loop(noise: float) -> None:
    """The estimators on the paper's move itself (no loop): the reference's positions through the encoder."""
    base = Scenario(plant={"preset": "realistic", "sensor_noise": noise or None, "encoder_counts": 400000})
    robot = load_robot(base.robot)
    period = base.control_period
    reference = Scenario().build(robot).run().reference  # the move at the run's ticks
    print(
        "| estimator (the move's positions through the encoder) | lag [ms] | rms(v_est - v) [rad/s] | noise [rad/s] |"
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
        quality = estimate_quality(estimate, reference.v, period, max_lag=MAX_LAG)
        print(f"| {label} | {fmt_lag(quality.lag)} | {fmt(quality.rms_error)} | {fmt(quality.noise)} |")


def closed_loop(controllers, noise: float) -> dict:
    """Each controller with each estimator on the realistic plant; returns max |e| by (estimator, controller)."""
    print("| controller | estimator | max abs e [mrad] | TV(u), joints summed [kN m] | lag [ms] | noise [rad/s] |")
    print("|---|---|---|---|---|---|")
    worst: dict = {}
    for controller in controllers:
        for label, changes in ESTIMATORS.items():
            plant = {"preset": "realistic", **changes}
            if noise and plant.get("encoder_counts", 1) is not None:
                plant.update(sensor_noise=noise, encoder_counts=400000)
            scenario = Scenario(plant=plant).with_controller(controller)
            try:
                result = scenario.build().run()
            except DivergenceError as exc:
                print(f"| {controller} | {label} | diverged: {exc} | | | |")
                worst[label, controller] = None
                continue
            metrics = tracking_metrics(result)
            if "encoder_counts" in changes:
                lag = noise_text = "(exact)"
            else:
                quality = estimate_quality(
                    replayed_estimate(scenario, result), result.v, result.control_period, max_lag=MAX_LAG
                )
                lag, noise_text = fmt_lag(quality.lag), fmt(quality.noise)
            worst[label, controller] = metrics.max_abs_position_error.max()
            print(
                f"| {controller} | {label} | {fmt(metrics.max_abs_position_error * 1e3, '.3g')} "
                f"| {metrics.torque_total_variation.sum() / 1e3:.1f} | {lag} | {noise_text} |"
            )
    return worst


def summary(worst: dict, controllers) -> None:
    """The worse joint's max |e| [mrad]: estimators by controllers."""
    print("| max abs e [mrad], worse joint | " + " | ".join(controllers) + " |")
    print("|---|" + "---|" * len(controllers))
    for label in ESTIMATORS:
        cells = ["diverged" if worst[label, c] is None else f"{worst[label, c] * 1e3:.3g}" for c in controllers]
        print(f"| {label} | " + " | ".join(cells) + " |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one controller, three estimators (CI)")
    parser.add_argument("--noise", type=float, default=0.0, help="encoder position noise [rad] (default none)")
    args = parser.parse_args()
    if args.quick:
        for label in list(ESTIMATORS)[3:]:
            if not label.startswith("levant 1, L = arm"):
                del ESTIMATORS[label]
    robot = REALISTIC_SCARA.rigid_body(load_robot("scara"))
    print(
        f"the realistic SCARA's acceleration bound (Levant's L, order 1): {fmt(acceleration_bound(robot), '.0f')} "
        "rad/s^2"
    )
    open_loop(args.noise)
    print()
    controllers = CONTROLLERS[:1] if args.quick else CONTROLLERS
    worst = closed_loop(controllers, args.noise)
    print()
    summary(worst, controllers)


if __name__ == "__main__":
    main()
