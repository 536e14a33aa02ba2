"""The library in your own fixed-rate control loop: state in, torque out, no simulator.

Replace ``StandInDriver`` with your robot's driver (its ``read_state`` and ``send_torque``).
The loop keeps its rate against the monotonic clock, counts overruns (ticks whose work ended
after the next tick was due) and reports the controller's compute time.

    python scripts/control_loop.py [--robot scara] [--controller vs] [--rate 1000] [--duration 2]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from scara_pin import load_robot
from scara_pin.scenario import Scenario


class StandInDriver:
    """What a driver hands the loop, without a robot: the reference as seen by encoders.

    It reports the desired motion delayed by ``lag`` and quantised to ``counts`` per turn, so the
    controller sees a realistic, slightly lagging state. It does not simulate the arm.
    """

    def __init__(self, robot, reference, lag: float = 2e-3, counts: int = 2**17) -> None:
        self.robot, self.reference, self.lag = robot, reference, lag
        self.resolution = 2 * np.pi / counts
        self.last_torque = np.zeros(robot.nv)

    def read_state(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Measured configuration (size nq) and velocity at time ``t``."""
        measured = self.reference.sample(max(t - self.lag, 0.0))
        position = np.round(measured.q / self.resolution) * self.resolution
        return self.robot.configuration(position), measured.v.copy()

    def send_torque(self, tau: np.ndarray) -> None:
        """Hand the torques to the motors (here: keep the last ones)."""
        self.last_torque = tau


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="scara")
    parser.add_argument("--controller", default="vs")
    parser.add_argument("--rate", type=float, default=1000.0, help="loop rate [Hz]")
    parser.add_argument("--duration", type=float, default=2.0, help="how long to run [s]")
    args = parser.parse_args()

    robot = load_robot(args.robot)
    scenario = Scenario(robot=args.robot, controller=args.controller, control_period=1.0 / args.rate)
    reference = scenario.trajectory(robot)
    controller = scenario.build_controller(robot, reference)
    driver = StandInDriver(robot, reference)

    period = 1.0 / args.rate
    ticks = round(args.duration * args.rate)
    compute = np.empty(ticks)
    overruns = 0
    start = time.perf_counter()
    deadline = start
    for k in range(ticks):
        t = k * period
        began = time.perf_counter()
        q, v = driver.read_state(t)
        tau = controller.compute(t, q, v, reference.sample(t))
        driver.send_torque(tau)
        compute[k] = time.perf_counter() - began
        deadline += period
        now = time.perf_counter()
        if now > deadline:
            overruns += 1
            deadline = now  # do not try to catch up: the next tick starts a full period later
            continue
        if deadline - now > 3e-4:
            time.sleep(deadline - now - 2e-4)  # sleep most of the wait, spin the rest
        while time.perf_counter() < deadline:
            pass
    elapsed = time.perf_counter() - start
    print(
        f"{ticks} ticks of {args.controller} on {robot.name} at {args.rate:g} Hz in {elapsed:.3f} s "
        f"(achieved {ticks / elapsed:.1f} Hz); overruns: {overruns}"
    )
    print(
        f"compute per tick (read state, sample reference, controller): median {np.median(compute) * 1e6:.1f} us, "
        f"99th percentile {np.percentile(compute, 99) * 1e6:.1f} us, max {compute.max() * 1e6:.1f} us "
        f"of a {period * 1e6:.0f} us period"
    )
    print(f"last torque [N m]: {np.array2string(driver.last_torque, precision=3)}")


if __name__ == "__main__":
    main()
