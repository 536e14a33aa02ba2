"""What a scenario builds: its controller, the findings before the run, the simulation, the loop and a batch."""

from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ..controllers import CONTROLLERS, Controller
from ..errors import InvalidArgument
from ..feasibility import effort_demand
from ..loop import ControlLoop, SimulatedDriver, switching_gain_findings
from ..plant import PlantSpec
from ..robot import Robot
from ..simulation import BatchSimulation, Simulation
from ..trajectories import Trajectory
from ..tuning import TOLERANCE_SHARE, default_gains, friction_findings, switching_coverage, tracking_tolerance

if TYPE_CHECKING:
    from .model import Scenario

__all__ = ["build_batch"]


def build_controller(
    scenario: Scenario, robot: Robot, reference: Trajectory, delay_ticks: int = 0, plant: PlantSpec | None = None
) -> Controller:
    """See :meth:`Scenario.build_controller`; ``plant``: the simulated plant whose loop the gains are sized for.

    Without ``plant`` (a real arm: ``ros-controller``, a loop on another driver) the rules assume the
    realistic preset's loop (:data:`scara_pin.tuning.ASSUMED_DELAY_TICKS` and the rest): sized for an
    ideal loop, ``vs-implicit`` sweeps 140-360 effort ranges a second on a plant with a 1 ms torque lag.
    """
    loop: dict[str, Any] = {}
    if plant is not None:  # the loop the plant is: its delay, its largest torque lag, its velocity filter
        lag = 0.0 if plant.actuator_lag is None else float(np.max(plant.actuator_lag))
        loop = {"delay_ticks": delay_ticks, "actuator_lag": lag, "velocity_cutoff": plant.velocity_cutoff}
    gains = default_gains(scenario.controller, robot, reference, scenario.control_period, scenario.model_error, **loop)
    gains.update(scenario.gains)
    cls = CONTROLLERS[scenario.controller]
    parameters = inspect.signature(cls).parameters
    if "control_period" in parameters:  # a law that predicts over one tick
        gains["control_period"] = scenario.control_period
    if "delay_ticks" in parameters:
        gains["delay_ticks"] = delay_ticks
    return cls(robot, **gains)


def coverage_findings(scenario: Scenario, controller: Controller, reference: Trajectory, friction=None) -> list[str]:
    """See :meth:`Scenario.coverage_findings`."""
    robot = controller.robot
    speed = peak_speed(reference)
    drag = None
    if friction is not None:
        drag = np.asarray(friction.static + friction.viscous * speed, dtype=float) * np.ones(robot.nv)
    findings = []
    if drag is not None:
        demand = effort_demand(robot, reference)
        short = drag + demand.torque - 0.9 * demand.limit
        findings += [
            f"joint {robot.joint_names[i]}: the motor cannot give the {demand.torque[i]:.4g} the reference needs "
            f"plus the {drag[i]:.4g} of friction within 90% of its effort limit {demand.limit[i]:.4g}"
            for i in np.flatnonzero(short > 0)
        ]
    if scenario.controller not in ("vs", "vs-eq", "vs-implicit"):
        return findings
    u0 = controller.parameters()["switching_gain"]
    coverage = switching_coverage(scenario.controller, robot, reference, u0, scenario.model_error, drag)
    return findings + [
        f"joint {robot.joint_names[i]}: switching gain {coverage.switching_gain[i]:.4g} is below the "
        f"{coverage.unpredicted[i]:.4g} the law cannot predict under a {scenario.model_error:.0%} model error"
        + ("" if drag is None else " and the plant's friction")
        for i in np.flatnonzero(~coverage.covered)
    ]


def tolerance(scenario: Scenario, controller: Controller, reference: Trajectory) -> tuple[np.ndarray | None, list[str]]:
    """See :meth:`Scenario.tolerance`."""
    robot = controller.robot
    tolerance = tracking_tolerance(
        scenario.controller, robot, reference, controller.parameters(), scenario.control_period, scenario.model_error
    )
    if tolerance is None:
        return None, []
    samples = reference.sample_many(np.linspace(0.0, reference.duration, 201)).q
    move = np.abs(samples - samples[0]).max(axis=0)
    return tolerance, [
        f"joint {robot.joint_names[i]}: the gains promise |e| <= {tolerance[i]:.3g} only, "
        f"{tolerance[i] / move[i]:.0%} of its {move[i]:.3g} move (its effort limit and friction are large "
        f"against its inertia at a {scenario.control_period * 1e3:g} ms period)"
        for i in np.flatnonzero(tolerance > TOLERANCE_SHARE * move)
        if move[i] > 0
    ]


def build_simulation(scenario: Scenario, robot: Robot | None = None) -> Simulation:
    """See :meth:`Scenario.build`."""
    arm = scenario.load_robot() if robot is None else robot  # the URDF's robot: the plant's body
    arm.check_complete(scenario.requirements())  # reported before any default is derived
    arm.frame_id(scenario.tool_frame)  # an unknown tool frame is reported before the run
    # The controller's model (an identified one, with --model) plans, tunes and controls; the plant
    # is the URDF's robot with the [plant] effects, whatever the controller believes.
    robot = scenario.controller_robot(arm)
    plan = scenario.plan_reference(robot)
    reference = plan.trajectory
    spec = scenario.plant_spec(arm)
    # Gains are derived from the move as planned: a faster run of it meets the same controller.
    controller = build_controller(scenario, robot, plan.planned or reference, spec.delay_ticks, spec)
    plant = spec.build(arm, integrator=scenario.integrator)
    tolerance, loose = scenario.tolerance(controller, reference)
    coverage = scenario.coverage_findings(controller, reference, plant.friction)
    warnings = [*arm.warnings(), *plan.findings, *coverage, *loose, *switching_gain_findings(controller)]
    if plant.friction is not None:  # the friction a light joint's layer cannot beat, and the error it expects
        drag = plant.friction.static + plant.friction.viscous * peak_speed(reference)
        warnings += friction_findings(
            scenario.controller, robot, reference, controller.parameters(), scenario.control_period, friction=drag
        )
    options = simulation_options(scenario, reference)
    if spec.delay_ticks * scenario.control_period >= options["duration"]:
        warnings.append(
            f"the plant's delay of {spec.delay_ticks} ticks is as long as the run or longer: no torque will act"
        )
    return Simulation(
        plant,
        controller,
        reference,
        metadata={
            "scenario": scenario.as_dict(),
            "reference_time_scale": plan.time_scale,
            "reference_duration": reference.duration,
            "plant": spec.as_dict(),
            "tracking_tolerance": None if tolerance is None else tolerance.tolist(),
        },
        warnings=warnings,
        **options,
    )


def build_loop(scenario: Scenario, driver=None, robot: Robot | None = None, **options) -> ControlLoop:
    """See :meth:`Scenario.build_loop`."""
    simulation = scenario.build(robot)
    realtime = options.pop("realtime", False)
    controller = simulation.controller
    if driver is not None:  # another arm than the scenario's plant: gains for the loop the rules assume
        model = controller.robot
        planned = scenario.plan_reference(model)
        controller = build_controller(
            scenario, model, planned.planned or planned.trajectory, int(getattr(controller, "delay_ticks", 0))
        )
    if driver is None:
        driver = SimulatedDriver(
            simulation.effects,
            control_period=scenario.control_period,
            plant_substeps=scenario.plant_substeps,
            initial_position=simulation.plant.coordinates(simulation.initial_q),
            initial_velocity=simulation.initial_v,
            realtime=realtime,
        )
        if realtime:
            options.setdefault("pacing", "clock")
    options.setdefault("control_period", scenario.control_period)
    options.setdefault("duration", simulation.duration)
    options.setdefault("tool_frame", scenario.tool_frame)
    return ControlLoop(controller, simulation.reference, driver, metadata=simulation.metadata, **options)


def simulation_options(scenario: Scenario, reference: Trajectory) -> dict[str, Any]:
    """The simulation's duration, control period, substeps and integrator."""
    return {
        "duration": reference.duration + scenario.hold if scenario.duration is None else scenario.duration,
        "control_period": scenario.control_period,
        "plant_substeps": scenario.plant_substeps,
        "integrator": scenario.integrator,
    }


def build_batch(cells: Sequence[Scenario], robot: Robot | None = None) -> BatchSimulation:
    """One lockstep batch of scenarios that differ only in their plant (``plant``, ``mass_scale``).

    Each member's result is the one ``cell.build(robot).run()`` gives, bit for bit: the controller,
    the reference and the options are the first cell's, which are every cell's.

    Raises:
        InvalidArgument: no cells, or cells that differ in more than the plant.
    """
    cells = list(cells)
    if not cells:
        raise InvalidArgument("a batch needs at least one scenario")
    first = cells[0]
    for index, cell in enumerate(cells):
        if dataclasses.replace(cell, plant=first.plant, mass_scale=first.mass_scale) != first:
            raise InvalidArgument(f"batch scenario {index} differs from scenario 0 in more than its plant")
    robot = first.load_robot() if robot is None else robot
    simulation = first.build(robot)  # checks, the reference, the controller and the findings, once
    members, metadata = [simulation.effects], [simulation.metadata]
    for cell in cells[1:]:
        spec = cell.plant_spec(robot)
        members.append(spec.build(robot, integrator=cell.integrator))
        metadata.append({**simulation.metadata, "scenario": cell.as_dict(), "plant": spec.as_dict()})
    return BatchSimulation(
        members,
        simulation.controller,
        simulation.reference,
        metadata=metadata,
        warnings=simulation.warnings,
        **simulation_options(first, simulation.reference),
    )


def peak_speed(reference: Trajectory) -> np.ndarray:
    """Largest ``|v_d|`` per joint along ``reference`` (201 samples)."""
    return np.abs(reference.sample_many(np.linspace(0.0, reference.duration, 201)).v).max(axis=0)
