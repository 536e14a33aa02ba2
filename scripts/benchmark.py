"""Speed of the controllers and of the closed-loop simulation, each beside a same-run baseline.

These machines are shared and noisy: compare ratios, not absolute times.

* Controller tick: ``compute(t, q, v, ref)`` per controller on the 2-DOF SCARA and on Panda,
  beside one bare ``pinocchio.rnea`` call on the same arm.
* Real-time factor of the paper's case (1.914 s simulated, 1 ms hold, RK4 at 1 ms), beside a
  plain Python RK4 loop over ``pinocchio.aba`` at the same 1 ms step with the same controller:
  what the code costs, step for step.
* MuJoCo on the same closed-loop job, where the optional ``bench`` extra installs it: the paper's
  SCARA from our URDF (joints 3-4 fixed), MuJoCo's RK4 at 1 ms, the same ``vs`` controller in
  Python, the reference sampled every tick or before the loop; the ratio of our run's time to
  MuJoCo's, and how far the two final states are apart.
* Lockstep batches: the paper's case for a batch of drawn plants (ideal and realistic), per
  member, beside the same plant's single run; and ``scara-pin montecarlo --runs N --workers 1``
  (batched, every controller) beside the N x controllers single runs it stands for.
* Monte Carlo throughput (runs per second, warm workers): in-process, 1 and 2 local processes,
  and a Dask cluster of two local workers on the same study.
* The control loop's own cost (:class:`scara_pin.loop.ControlLoop` in lockstep with the simulated
  driver, the paper's case): per tick beside :class:`~scara_pin.simulation.Simulation` on the same
  job, with the default guards and with none, and that overhead beside the bare ``vs`` call.
* ROS 2 (when rclpy imports; ``scripts/ros_benchmark.py``): ``ros-sim`` and ``ros-controller`` as
  two processes over DDS in real time at 500 Hz and 1 kHz with each executor: state-to-command
  latency, states lost, deadline misses, tracking against ``simulate --delay 1``, CPU per node.
* What the 1 ms step buys, separately: the same plain loop at 0.1 ms (ten times the work), and
  the paper's case at 1 ms against a 10x finer plant step (max state difference).

    python scripts/benchmark.py [--repeat N] [--json]
"""

from __future__ import annotations

import argparse
import json
import time
import timeit

import numpy as np
import pinocchio as pin

from scara_pin import load_robot
from scara_pin.controllers import CONTROLLERS
from scara_pin.metrics import tool_path
from scara_pin.scenario import Scenario
from scara_pin.trajectories import Reference


def best_of(function, number: int, repeat: int) -> float:
    """Fastest mean time of one call over ``repeat`` batches of ``number`` calls [s]."""
    return min(timeit.repeat(function, number=number, repeat=repeat)) / number


def controller_ticks(robot_name: str, repeat: int) -> dict:
    robot = load_robot(robot_name)
    scenario = Scenario(robot=robot_name)
    reference = scenario.trajectory(robot)
    samples = reference.sample_many(np.linspace(0.0, reference.duration, 64))
    rng = np.random.default_rng(0)
    states = [
        (robot.configuration(q + rng.normal(0, 1e-3, robot.nv)), v + rng.normal(0, 1e-2, robot.nv), Reference(q, v, a))
        for q, v, a in zip(samples.q, samples.v, samples.a, strict=True)
    ]
    model, data = robot.model, robot.data
    zero = np.zeros(robot.nv)

    def baseline():
        for q, v, _ in states:
            pin.rnea(model, data, q, v, zero)

    out = {"rnea_us": best_of(baseline, 20, repeat) / len(states) * 1e6}
    for name in CONTROLLERS:
        controller = Scenario(robot=robot_name, controller=name).build_controller(robot, reference)
        clock = [0.0]

        def tick(controller=controller, clock=clock):
            for q, v, ref in states:
                clock[0] += 1e-3
                controller.compute(clock[0], q, v, ref)

        out[f"{name}_us"] = best_of(tick, 20, repeat) / len(states) * 1e6
    return out


def plain_rk4_loop(scenario: Scenario, plant_step: float) -> tuple[float, float]:
    """The peer baseline: RK4 over pinocchio.aba, controller held for 1 ms; (wall s, sim s)."""
    simulation = scenario.build()
    robot, controller = simulation.plant, simulation.controller
    model, data = robot.model, robot.data
    substeps = round(simulation.control_period / plant_step)
    q, v = simulation.initial_q.copy(), simulation.initial_v.copy()
    controller.reset()
    start = time.perf_counter()

    def f(q, v, tau):
        return v, pin.aba(model, data, q, v, tau)

    for k in range(simulation.n_ticks):
        t = k * simulation.control_period
        tau = controller.compute(t, q, v, simulation.reference.sample(t))
        for _ in range(substeps):
            k1q, k1v = f(q, v, tau)
            k2q, k2v = f(q + 0.5 * plant_step * k1q, v + 0.5 * plant_step * k1v, tau)
            k3q, k3v = f(q + 0.5 * plant_step * k2q, v + 0.5 * plant_step * k2v, tau)
            k4q, k4v = f(q + plant_step * k3q, v + plant_step * k3v, tau)
            q = q + plant_step / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
            v = v + plant_step / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return time.perf_counter() - start, simulation.n_ticks * simulation.control_period


def real_time_factor(repeat: int) -> dict:
    scenario = Scenario()
    ours = []
    for _ in range(repeat):
        result = scenario.build().run()
        ours.append(result.sim_time_s / result.wall_time_s)
    same_step, fine_step = [], []
    for _ in range(max(1, repeat // 2)):
        wall, sim = plain_rk4_loop(scenario, 1e-3)
        same_step.append(sim / wall)
        wall, sim = plain_rk4_loop(scenario, 1e-4)
        fine_step.append(sim / wall)
    simulation = scenario.build()
    coarse = simulation.run()
    tool = best_of(lambda: tool_path(coarse, simulation.controller.robot), 1, repeat)
    import dataclasses

    fine = dataclasses.replace(scenario, plant_substeps=10).build().run()
    return {
        "scara_pin_rtf": max(ours),
        "plain_rk4_1ms_rtf": max(same_step),
        "plain_rk4_0p1ms_rtf": max(fine_step),
        "max_q_difference_vs_10x_finer_rad": float(np.abs(coarse.q - fine.q).max()),
        "max_v_difference_vs_10x_finer_rad_s": float(np.abs(coarse.v - fine.v).max()),
        "tool_path_over_run": tool / (coarse.sim_time_s / max(ours)),
    }


def loop_overhead(repeat: int) -> dict:
    """The loop's per-tick cost on the paper's case beside Simulation's and the bare law's."""
    from scara_pin.loop import ControlLoop, SimulatedDriver

    simulation = Scenario().build()
    ticks = simulation.n_ticks + 1

    def lockstep(guards) -> float:
        driver = SimulatedDriver(simulation.effects, initial_position=simulation.reference.start)
        loop = ControlLoop(simulation.controller, simulation.reference, driver, guards=guards, check=False)
        start = time.perf_counter()
        loop.run(simulation.duration)
        return time.perf_counter() - start

    simulation_s = min(_timed(simulation.run) for _ in range(repeat))
    guarded_s = min(lockstep(None) for _ in range(repeat))
    bare_s = min(lockstep([]) for _ in range(repeat))
    controller, reference = simulation.controller, simulation.reference
    times = np.arange(ticks) * simulation.control_period
    sampled = reference.sample_many(times)
    states = [(t, q, v, Reference(q, v, a)) for t, q, v, a in zip(times, sampled.q, sampled.v, sampled.a, strict=True)]

    def law() -> None:
        for t, q, v, ref in states:
            controller.compute(t, q, v, ref)

    controller.reset()
    law_s = best_of(law, 1, repeat)
    return {
        "ticks": ticks,
        "simulation_us": simulation_s / ticks * 1e6,
        "loop_default_guards_us": guarded_s / ticks * 1e6,
        "loop_no_guards_us": bare_s / ticks * 1e6,
        "vs_compute_us": law_s / ticks * 1e6,
    }


def reference_builds(repeat: int) -> dict:
    """Building a reference (IK, time law, the torque check at 1 ms) against the paper run it would feed."""
    import dataclasses

    from scara_pin.scenario import load_scenario

    scenario = Scenario()
    robot = scenario.load_robot()
    out = {"paper_run_s": best_of(lambda: scenario.build(robot).run(), 1, repeat)}
    pick = load_scenario("scara_pick_place")

    def kind(name: str) -> Scenario:
        return dataclasses.replace(scenario, reference=dataclasses.replace(scenario.reference, kind=name))

    cells = {
        "lspb": scenario,
        "jerk_limited": kind("jerk-limited"),
        "time_optimal": kind("time-optimal"),
        "pick_place_tool_path_time_optimal": pick,
    }
    for name, cell in cells.items():
        out[f"{name}_s"] = best_of(lambda cell=cell: cell.trajectory(robot), 1, repeat)
    return out


def mujoco_paper_case(repeat: int) -> dict | None:
    """The paper's case in MuJoCo with our controller; None where MuJoCo is not installed."""
    try:
        import mujoco
    except ImportError:
        return None
    from scara_pin.models import scara

    xml = scara.urdf_string()
    # The paper's 2-DOF case: joints 3 and 4 held (their vertical offset moves no planar dynamics).
    xml = xml.replace('<joint name="joint3" type="prismatic">', '<joint name="joint3" type="fixed">')
    xml = xml.replace('<joint name="joint4" type="revolute">', '<joint name="joint4" type="fixed">')
    xml = xml.replace('<robot name="scara">', '<robot name="scara"><mujoco><compiler discardvisual="true"/></mujoco>')
    model = mujoco.MjModel.from_xml_string(xml)
    model.opt.timestep = 1e-3
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    simulation = Scenario().build()
    controller, reference, ticks, period = (
        simulation.controller,
        simulation.reference,
        simulation.n_ticks,
        simulation.control_period,
    )
    samples = reference.sample_many(np.arange(ticks) * period)
    pre_sampled = [Reference(samples.q[k], samples.v[k], samples.a[k]) for k in range(ticks)]

    def run(per_tick: bool) -> float:
        data = mujoco.MjData(model)
        controller.reset()
        start = time.perf_counter()
        for k in range(ticks):
            t = k * period
            ref = reference.sample(t) if per_tick else pre_sampled[k]
            data.qfrc_applied[:] = controller.compute(t, data.qpos, data.qvel, ref)
            mujoco.mj_step(model, data)
        return time.perf_counter() - start

    per_tick = min(run(True) for _ in range(repeat))
    before = min(run(False) for _ in range(repeat))
    ours = min(_timed(simulation.run) for _ in range(repeat))  # the whole call: loop, logs and result
    result = simulation.run()
    data, trajectory = mujoco.MjData(model), []  # once more, untimed, to compare the states tick by tick
    controller.reset()
    for k in range(ticks):
        trajectory.append(data.qpos.copy())
        data.qfrc_applied[:] = controller.compute(k * period, data.qpos, data.qvel, pre_sampled[k])
        mujoco.mj_step(model, data)
    return {
        "mujoco_version": mujoco.__version__,
        "mujoco_per_tick_reference_s": per_tick,
        "mujoco_sampled_before_s": before,
        "scara_pin_s": ours,
        "max_q_difference_rad": float(np.abs(np.array(trajectory) - result.q[:ticks]).max()),
    }


def _timed(function) -> float:
    start = time.perf_counter()
    function()
    return time.perf_counter() - start


def batch_speed(size: int, repeat: int) -> dict:
    """Per member, a lockstep batch of ``size`` drawn plants against one plant's run alone (paper case)."""
    from scara_pin.scenario import build_batch
    from scara_pin.studies.montecarlo import draw_plant, run_seeds

    out: dict = {"batch_size": size}
    for preset in ("ideal", "realistic"):
        base = Scenario(plant={"preset": preset})
        robot = base.load_robot()
        cells = [base.with_controller("vs", plant=draw_plant(base, seed, robot)) for seed in run_seeds(0, size)]
        single = cells[0].build(robot)
        alone = min(_timed(single.run) for _ in range(repeat))
        batch = build_batch(cells, robot)
        together = min(_timed(batch.run) for _ in range(max(1, repeat // 2)))
        out[preset] = {"single_s": alone, "batch_per_member_s": together / size}
    return out


def montecarlo_cli(runs: int) -> dict:
    """``scara-pin montecarlo --runs N --workers 1`` against the same N x controllers runs one by one."""
    import contextlib
    import io

    from scara_pin.cli import main
    from scara_pin.studies import run_scenario
    from scara_pin.studies.montecarlo import draw_plant, run_seeds

    with contextlib.redirect_stdout(io.StringIO()):
        batched = _timed(lambda: main(["montecarlo", "--runs", str(runs), "--workers", "1", "--json"]))
    base = Scenario()
    controllers = list(CONTROLLERS)

    def one_by_one() -> None:
        robot = base.load_robot()
        for seed in run_seeds(0, runs):
            plant = draw_plant(base, seed, robot)
            for controller in controllers:
                run_scenario(base.with_controller(controller, plant=plant).as_dict(), robot)

    return {"runs": runs, "controllers": len(controllers), "cli_s": batched, "single_runs_s": _timed(one_by_one)}


def _warm(executor, count: int) -> None:
    """Start every worker and import the library there, so that the timing is of the study alone."""
    from scara_pin.studies.runner import map_tasks

    map_tasks(_import_library, list(range(4 * count)), executor)


def _import_library(_: int) -> int:
    from scara_pin import load_robot

    load_robot("scara")  # imports everything a run needs (yourdfpy and trimesh load lazily, ~1 s)
    time.sleep(0.3)  # long enough that every worker of the pool is started and takes a share
    return 0


def study_throughput(runs: int) -> dict:
    from scara_pin.studies import close_executor, executor_for
    from scara_pin.studies.montecarlo import montecarlo

    base = Scenario(hold=0.1)
    controllers = ["vs", "vs-eq"]
    out = {}
    start = time.perf_counter()
    montecarlo(base, controllers, runs, 1, batch=max(1, runs // 2))
    out["in_process_runs_per_s"] = runs / (time.perf_counter() - start)
    for workers in (1, 2):
        executor = executor_for(workers)
        try:
            _warm(executor, workers)
            start = time.perf_counter()
            montecarlo(base, controllers, runs, 1, executor=executor, batch=max(1, runs // (2 * workers)))
            out[f"pool_{workers}_runs_per_s"] = runs / (time.perf_counter() - start)
        finally:
            close_executor(executor)
    try:
        from distributed import LocalCluster
    except ImportError:
        out["dask_2_runs_per_s"] = None
        return out
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, host="127.0.0.1") as c:
        executor = executor_for(scheduler=c.scheduler_address)
        try:
            _warm(executor, 2)
            start = time.perf_counter()
            montecarlo(base, controllers, runs, 1, executor=executor, batch=max(1, runs // 4))
            out["dask_2_runs_per_s"] = runs / (time.perf_counter() - start)
        finally:
            close_executor(executor)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="batches per timing; the best is kept")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--study-runs", type=int, default=128, help="Monte Carlo runs per throughput figure")
    parser.add_argument("--no-study", action="store_true", help="skip the Monte Carlo throughput figures")
    parser.add_argument("--batch-size", type=int, default=64, help="members of the timed lockstep batch")
    parser.add_argument("--cli-runs", type=int, default=256, help="runs of the timed montecarlo command")
    parser.add_argument("--no-ros", action="store_true", help="skip the ROS 2 rows")
    args = parser.parse_args()
    report = {robot: controller_ticks(robot, args.repeat) for robot in ("scara", "panda")}
    report["simulation"] = real_time_factor(args.repeat)
    report["mujoco"] = mujoco_paper_case(args.repeat)
    report["loop"] = loop_overhead(args.repeat)
    report["references"] = reference_builds(max(1, args.repeat // 2))
    report["batch"] = batch_speed(args.batch_size, args.repeat)
    report["montecarlo_cli"] = montecarlo_cli(args.cli_runs)
    if not args.no_study:
        report["study"] = study_throughput(args.study_runs)
    if not args.no_ros:
        from ros_benchmark import ros_rows

        report["ros"] = ros_rows()
    if args.json:
        print(json.dumps(report, indent=2))
        return
    print("Controller tick [us] (ratio to one bare pinocchio.rnea call on the same arm, same run)")
    for robot in ("scara", "panda"):
        base = report[robot]["rnea_us"]
        cells = ", ".join(f"{k[:-3]} {v:.1f} ({v / base:.1f}x)" for k, v in report[robot].items() if k != "rnea_us")
        print(f"  {robot:<6} rnea {base:.2f} | {cells}")
    sim = report["simulation"]
    print(
        f"Paper case real-time factor, RK4 at 1 ms both: scara_pin {sim['scara_pin_rtf']:.1f}x, plain Python loop "
        f"{sim['plain_rk4_1ms_rtf']:.1f}x (scara_pin takes {sim['plain_rk4_1ms_rtf'] / sim['scara_pin_rtf']:.2f}x "
        "the plain loop's time)"
    )
    print(
        f"What the 1 ms step buys: the plain loop at 0.1 ms runs {sim['plain_rk4_0p1ms_rtf']:.1f}x real time; "
        f"at 1 ms the plant stays within max |dq| {sim['max_q_difference_vs_10x_finer_rad']:.1e} rad, "
        f"max |dv| {sim['max_v_difference_vs_10x_finer_rad_s']:.1e} rad/s of a 10x finer step"
    )
    print(
        f"The tool's error (forward kinematics of every logged tick, actual and desired) costs "
        f"{sim['tool_path_over_run']:.3f}x the paper run it measures"
    )
    builds = report["references"]
    run = builds["paper_run_s"]
    print(
        "Building a reference, as a share of the paper run (1.91 s simulated) it feeds: "
        + ", ".join(f"{k[:-2].replace('_', ' ')} {v / run:.2f}x" for k, v in builds.items() if k != "paper_run_s")
    )
    mj = report["mujoco"]
    if mj is None:
        print("MuJoCo: not installed (pip install 'scara_pin[bench]'); its rows are skipped")
    else:
        print(
            f"MuJoCo {mj['mujoco_version']} on the same job (RK4 at 1 ms, our vs in Python): scara_pin takes "
            f"{mj['scara_pin_s'] / mj['mujoco_per_tick_reference_s']:.2f}x MuJoCo's time with the reference sampled "
            f"every tick, {mj['scara_pin_s'] / mj['mujoco_sampled_before_s']:.2f}x with it sampled before the loop "
            f"(the two trajectories at most {mj['max_q_difference_rad']:.1e} rad apart)"
        )
    loop = report["loop"]
    guarded, simulated, law = loop["loop_default_guards_us"], loop["simulation_us"], loop["vs_compute_us"]
    own = guarded - simulated
    guards = guarded - loop["loop_no_guards_us"]
    print(
        f"Control loop, lockstep with the simulated driver (paper case): {guarded:.1f} us a tick against "
        f"Simulation's {simulated:.1f} us ({guarded / simulated:.2f}x); the loop's own work {own:.1f} us a tick = "
        f"{own / law:.1f}x the bare vs call ({law:.1f} us), of which the default guards {guards:.1f} us"
    )
    batch = report["batch"]
    for preset in ("ideal", "realistic"):
        cell = batch[preset]
        print(
            f"Lockstep batch of {batch['batch_size']} drawn {preset} plants (paper case, vs): "
            f"{cell['batch_per_member_s'] * 1e3:.1f} ms per member against {cell['single_s'] * 1e3:.1f} ms alone "
            f"({cell['batch_per_member_s'] / cell['single_s']:.2f}x)"
        )
    cli = report["montecarlo_cli"]
    print(
        f"scara-pin montecarlo --runs {cli['runs']} --workers 1 ({cli['controllers']} controllers): "
        f"{cli['cli_s']:.1f} s against {cli['single_runs_s']:.1f} s for the same runs one by one "
        f"({cli['cli_s'] / cli['single_runs_s']:.2f}x)"
    )
    study = report.get("study")
    if study:
        one, two = study["pool_1_runs_per_s"], study["pool_2_runs_per_s"]
        print(
            f"Monte Carlo (paper case, vs and vs-eq, warm workers): in-process {study['in_process_runs_per_s']:.2f} "
            f"runs/s, 1 process {one:.2f}, 2 processes {two:.2f} ({two / one:.2f}x)"
        )
        dask = study["dask_2_runs_per_s"]
        if dask is None:
            print("  Dask: distributed not installed (pip install 'scara_pin[study]'); row skipped")
        else:
            print(f"  Dask cluster of 2 local workers: {dask:.2f} runs/s ({dask / two:.2f}x the 2-process pool)")
    if "ros" in report:
        from ros_benchmark import describe

        if report["ros"] is None:
            print('ROS 2: rclpy cannot be imported (pip install "scara_pin[ros]"); rows skipped')
        else:
            print("ROS 2 pair in real time over DDS (paper's move, vs; one run each):")
            for row in report["ros"]:
                print(describe(row))


if __name__ == "__main__":
    main()
