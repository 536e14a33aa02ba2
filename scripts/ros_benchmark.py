"""ROS 2 pair in real time: ``scara-pin ros-sim`` and ``scara-pin ros-controller`` as two processes over DDS.

For each rate and executor, the paper's move (``vs``) is run by the controller node against the
simulated arm publishing states on the wall clock, and measured from both nodes' per-tick
monotonic times (one clock for both processes on one host):

* state-to-command latency: from the arm publishing state k to the arm receiving the command
  that answers it (two DDS hops, the law and the publish); median, p99, max;
* the controller's own share: from the state's arrival in its callback to its publish;
* states lost (never reached the law: skipped stamps), commands lost (never reached the arm) and
  deadline misses (a state whose answer came after the arm's next tick, or never: that tick ran on
  the older command, one more tick of delay);
* tracking: max |e| per joint against ``simulate --delay 1`` at the same period (the real-time
  protocol's one tick of delay with every command on time) run through the same control loop and
  guards in lockstep, as a ratio, with both runs' trips (a trip's safe state does not track);
* each node's CPU while the move runs, as a share of one core.

    python scripts/ros_benchmark.py [--rates 500,1000] [--executors events,single-threaded] [--json]

Needs rclpy (``pip install "scara_pin[ros]"``); ``scripts/benchmark.py`` adds these rows when it imports.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _start(args, folder: Path, name: str, domain: str, priority: int | None = None) -> subprocess.Popen:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("ROS_", "FASTDDS_", "FASTRTPS_"))}
    env.update(ROS_DOMAIN_ID=domain, PYTHONWARNINGS="ignore", PYTHONPATH=str(ROOT))
    prefix = [] if priority is None else ["chrt", "--fifo", str(priority)]
    return subprocess.Popen(
        [*prefix, sys.executable, "-m", "scara_pin.cli", *args],
        cwd=folder,
        env=env,
        stdout=open(folder / f"{name}.log", "w"),
        stderr=subprocess.STDOUT,
    )


def _cpu(process) -> float:
    times = process.cpu_times()
    return times.user + times.system


def _receipts(written: np.ndarray, times: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, int]:
    """When the arm received each written command (NaN: never), matched in order by value; and how many were lost.

    A command is matched by its exact values (doubles through DDS arrive unchanged): reliable
    delivery keeps the order, but a writer's history of 10 can drop a command the arm did not
    take in time.
    """
    out = np.full(len(written), np.nan)
    j = 0
    for i, command in enumerate(written):
        k = j
        while k < len(values) and not np.array_equal(values[k], command):
            k += 1
        if k < len(values):
            out[i], j = times[k], k + 1
    return out, int(np.isnan(out).sum())


def _delay_1(period: float):
    """``simulate --delay 1`` through the control loop (the same guards as the node), in lockstep."""
    import warnings

    from scara_pin.loop import ControlLoop, SimulatedDriver
    from scara_pin.scenario import Scenario

    simulation = Scenario(control_period=period, plant={"delay_ticks": 1}).build()
    driver = SimulatedDriver(simulation.effects, control_period=period, initial_position=simulation.reference.start)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        loop = ControlLoop(simulation.controller, simulation.reference, driver, control_period=period)
    return loop.run(simulation.duration)


def ros_pair(rate: float, executor: str, priority: int | None = None, timeout: float = 60.0) -> dict:
    """One real-time run of the pair on the paper's move at ``rate`` Hz; the figures above.

    ``priority``: run both nodes under ``chrt --fifo priority`` (SCHED_FIFO; needs the right to).
    """
    import psutil

    from scara_pin.metrics import tracking_metrics
    from scara_pin.results import load_result

    period = 1.0 / rate
    domain = str(random.randrange(100, 230))
    with tempfile.TemporaryDirectory() as name:
        folder = Path(name)
        common = ["--control-period", repr(period), "--executor", executor]
        sim = _start(["ros-sim", *common, "--out", "sim.npz", "--timing", "sim_t.npz"], folder, "sim", domain, priority)
        controller = _start(
            ["ros-controller", *common, "--out", "ctl.npz", "--timing", "ctl_t.npz"], folder, "ctl", domain, priority
        )
        try:
            end = time.monotonic() + timeout
            while "running" not in (folder / "ctl.log").read_text():
                if time.monotonic() > end or controller.poll() is not None:
                    raise RuntimeError((folder / "ctl.log").read_text())
                time.sleep(0.01)
            nodes = {"controller": psutil.Process(controller.pid), "sim": psutil.Process(sim.pid)}
            start_cpu = {k: _cpu(p) for k, p in nodes.items()}
            start_wall = time.monotonic()
            last_cpu = dict(start_cpu)
            while controller.poll() is None:  # the controller ends after the move and its hold
                try:
                    last_cpu = {k: _cpu(p) for k, p in nodes.items()}
                    last_wall = time.monotonic()
                except psutil.NoSuchProcess:
                    break
                time.sleep(0.05)
            controller.wait(timeout)
            sim.send_signal(signal.SIGINT)
            sim.wait(timeout)
        finally:
            for process in (sim, controller):
                if process.poll() is None:
                    process.kill()
                    process.wait()
        if controller.returncode != 0 or sim.returncode != 0:
            raise RuntimeError((folder / "ctl.log").read_text() + (folder / "sim.log").read_text())
        log = load_result(folder / "ctl.npz")
        ctl_t, sim_t = np.load(folder / "ctl_t.npz"), np.load(folder / "sim_t.npz")
    publish = dict(zip(sim_t["stamp"].tolist(), sim_t["publish"].tolist(), strict=True))
    stamps, arrival = ctl_t["stamp"], ctl_t["arrival"]
    receipts, lost_commands = _receipts(ctl_t["written_values"], sim_t["command"], sim_t["command_values"])
    answered = ctl_t["answered"]  # per write, the state read it answers (-1: a safe or final command)
    law = answered >= 0
    answers = np.full(stamps.size, np.nan)
    answers[answered[law]] = receipts[law]
    written = np.full(stamps.size, np.nan)
    written[answered[law]] = ctl_t["written"][law]
    published = np.array([publish[s] for s in stamps.tolist()])
    received = np.isfinite(answers)
    latency = (answers - published)[received]
    period_ns = round(period * 1e9)
    next_tick = published + period
    misses = int(np.sum(~received | (answers > next_tick)))
    ticks_spanned = int((stamps[-1] - stamps[0]) // period_ns) + 1
    baseline = _delay_1(period)
    ours, theirs = tracking_metrics(log), tracking_metrics(baseline.result)
    wall = max(last_wall - start_wall, 1e-9)
    return {
        "rate_hz": rate,
        "executor": executor,
        "priority": priority,
        "ticks": int(stamps.size),
        "latency_ms": {
            "median": float(np.median(latency) * 1e3),
            "p99": float(np.percentile(latency, 99) * 1e3),
            "max": float(latency.max() * 1e3),
        },
        "controller_share_ms": float(np.nanmedian(written - arrival) * 1e3),
        "states_lost": ticks_spanned - int(stamps.size),
        "commands_lost": lost_commands,
        "deadline_misses": misses,
        "deadline_miss_fraction": misses / stamps.size,
        "trips": [trip["guard"] for trip in log.metadata["loop"]["trips"]],
        "trips_of_delay_1": [trip.guard for trip in baseline.trips],
        "tracking_ratio_vs_delay_1": (ours.max_abs_position_error / theirs.max_abs_position_error).tolist(),
        "cpu_share": {k: (last_cpu[k] - start_cpu[k]) / wall for k in start_cpu},
    }


def ros_rows(
    rates=(500.0, 1000.0), executors=("events", "single-threaded"), priority: int | None = None
) -> list[dict] | None:
    """Every rate x executor, or None when rclpy cannot be imported."""
    try:
        import rclpy  # noqa: F401
    except ImportError:
        return None
    return [ros_pair(rate, executor, priority) for rate in rates for executor in executors]


def describe(row: dict) -> str:
    lat = row["latency_ms"]
    ratio = "/".join(f"{x:.2f}" for x in row["tracking_ratio_vs_delay_1"])
    cpu = row["cpu_share"]
    return (
        f"  {row['rate_hz']:>6g} Hz {row['executor']:<16}"
        + (f" SCHED_FIFO {row['priority']}" if row.get("priority") else "")
        + f" state-to-command {lat['median']:.2f} / {lat['p99']:.2f} / "
        f"{lat['max']:.2f} ms (median/p99/max; controller's share {row['controller_share_ms']:.2f}), "
        f"lost {row['states_lost']} states {row['commands_lost']} commands, "
        f"misses {row['deadline_misses']}/{row['ticks']} "
        f"({row['deadline_miss_fraction']:.1%}), max|e| x{ratio} of simulate --delay 1, "
        f"CPU controller {cpu['controller']:.2f} sim {cpu['sim']:.2f} core"
        + (f", tripped {row['trips']}" if row["trips"] else "")
        + (f" (simulate --delay 1 tripped {row['trips_of_delay_1']})" if row["trips_of_delay_1"] else "")
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rates", default="500,1000", help="comma-separated rates [Hz]")
    parser.add_argument("--executors", default="events,single-threaded", help="comma-separated executors")
    parser.add_argument("--priority", type=int, help="run both nodes under chrt --fifo PRIORITY (SCHED_FIFO)")
    parser.add_argument("--json", action="store_true", help="print JSON rows")
    args = parser.parse_args()
    rows = ros_rows(tuple(float(r) for r in args.rates.split(",")), tuple(args.executors.split(",")), args.priority)
    if rows is None:
        print('ROS 2: rclpy cannot be imported (pip install "scara_pin[ros]"); rows skipped')
        return
    if args.json:
        print(json.dumps(rows, indent=2))
        return
    print("ROS 2 pair in real time over DDS (paper's move, vs; one run each):")
    for row in rows:
        print(describe(row))


if __name__ == "__main__":
    main()
