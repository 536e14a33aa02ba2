"""The control loop at a real rate against a simulated arm stepped by the wall clock.

The loop (:class:`scara_pin.loop.ControlLoop`) is the one a real arm gets: it reads the state,
samples the reference at the measured time, runs the law, the guards and the write at a fixed
rate on the monotonic clock. Here the driver is the project's plant stepped by the wall clock
(:class:`scara_pin.loop.SimulatedDriver` with ``realtime=True``): replace it with your robot's
driver (``read(timeout)`` and ``write(torque)``). The report gives the achieved rate, the
overruns and the per-tick compute time (read to write), and how the arm tracked.

    python scripts/control_loop.py [--robot scara] [--controller vs] [--plant ideal] [--rate 1000] [--duration 2]
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
import warnings

import numpy as np

from scara_pin.errors import ScaraPinError
from scara_pin.loop import HardwareWarning
from scara_pin.metrics import tracking_metrics
from scara_pin.scenario import Scenario


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="scara")
    parser.add_argument("--controller", default="vs")
    parser.add_argument("--plant", default="ideal", help="plant preset: ideal or realistic")
    parser.add_argument("--rate", type=float, default=1000.0, help="loop rate [Hz]")
    parser.add_argument("--duration", type=float, default=2.0, help="how long to run [s]")
    args = parser.parse_args()
    if not (args.rate > 0 and np.isfinite(args.rate)) or not (args.duration > 0 and np.isfinite(args.duration)):
        print("control_loop: error: --rate and --duration must be finite numbers > 0", file=sys.stderr)
        return 2
    try:
        scenario = Scenario(
            robot=args.robot, controller=args.controller, control_period=1.0 / args.rate, plant={"preset": args.plant}
        )
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", HardwareWarning)
            loop = scenario.build_loop(realtime=True, duration=args.duration)
    except ScaraPinError as exc:
        print(f"control_loop: error: {exc}", file=sys.stderr)
        return 2
    for warning in caught:
        print(f"warning: {warning.message}")
    for signum in (signal.SIGINT, signal.SIGTERM):  # Ctrl-C ends the run cleanly, the log kept
        signal.signal(signum, lambda *_: loop.stop())
    start = time.perf_counter()
    run = loop.run()
    elapsed = time.perf_counter() - start
    ticks = len(run.result.t)
    work = run.compute_time * 1e6
    period_us = 1e6 / args.rate
    print(
        f"{ticks} ticks of {args.controller} on {scenario.robot} at {args.rate:g} Hz in {elapsed:.3f} s "
        f"(achieved {ticks / elapsed:.1f} Hz); overruns: {run.overruns}, late states: {run.late_states}, "
        f"stale ticks: {run.stale_ticks}"
    )
    print(
        f"compute per tick (read, reference, law, guards, write): median {np.median(work):.1f} us, "
        f"99th percentile {np.percentile(work, 99):.1f} us, max {work.max():.1f} us of a {period_us:.0f} us period"
    )
    for trip in run.trips:
        print(f"trip: {trip}")
    metrics = tracking_metrics(run.result)
    print(
        "max |e| per joint [rad or m]: "
        + np.array2string(metrics.max_abs_position_error, precision=3)
        + "; TV(u) [N m or N]: "
        + np.array2string(metrics.torque_total_variation, precision=1)
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
