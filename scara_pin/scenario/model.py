"""A scenario: everything that defines a run (robot, reference, controller, plant, periods).

:class:`Scenario` is what the CLI's options and the TOML scenario files fill in;
:meth:`Scenario.build` turns it into a :class:`~scara_pin.simulation.Simulation` that can be
inspected before it runs. Whatever a scenario leaves out takes a documented default:

* robot ``scara``: the paper's case (reference (24), gains (23), 0.5 s hold);
* any other arm: :func:`default_reference` and the rules of :mod:`scara_pin.tuning`.
"""

from __future__ import annotations

import dataclasses
import inspect
import itertools
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from .. import paper
from ..controllers import CONTROLLERS, Controller
from ..errors import InvalidArgument, InvalidScenario
from ..feasibility import EFFORT_SHARE, effort_demand, time_scale_to_fit
from ..loop import ControlLoop, SimulatedDriver, switching_gain_findings
from ..planning import TIME_LAWS, TOOL_LIMIT_RANGE, jerk_limited_reference, time_optimal_reference, tool_path_reference
from ..plant import PLANT_PRESETS, PRESET_FIELDS, Integrator, PlantSpec, check_plant_field, plant_preset
from ..robot import JointKind, Requirement, Robot, is_real_number, load_robot
from ..simulation import BatchSimulation, Simulation
from ..trajectories import LSPB, Piecewise, Quintic, Trajectory
from ..trajectories.path import JointPath
from ..trajectories.scaled import TimeScaled, check_speed_scale
from ..trajectories.tool_path import ToolWaypoint
from ..tuning import (
    MODEL_ERROR,
    TOLERANCE_SHARE,
    default_gains,
    is_paper_scara,
    switching_coverage,
    tracking_tolerance,
)

__all__ = [
    "ReferencePlan",
    "ReferenceSpec",
    "Scenario",
    "build_batch",
    "default_reference",
    "load_scenario",
    "scenario_from_dict",
    "shipped_scenarios",
]

TRAJECTORY_KINDS = {"lspb": LSPB, "quintic": Quintic}

GAIN_NAMES = {name: cls.gain_names() for name, cls in CONTROLLERS.items()}
"""Each controller's gain names, from the registry's declarations."""

DEFAULT_SPEED_FRACTION = 0.25
"""Default cruise velocity as a fraction of each joint's URDF velocity limit."""

DEFAULT_ACCELERATION_RATE = 0.5
"""Default acceleration as velocity limit times this rate [1/s]: the cruise speed in half a second."""

DEFAULT_TRAVEL_FRACTION = 0.25
"""Default travel of each joint as a fraction of its range (at most 2 pi)."""

DEFAULT_JERK_RATE = 10.0
"""Default jerk of a jerk-limited move as acceleration times this rate [1/s]: full acceleration in 0.1 s."""

_TOOL_POSE_KEYS = ("position", "orientation", "via")


@dataclasses.dataclass(frozen=True)
class ReferenceSpec:
    """The desired motion; ``None`` fields take the robot's defaults.

    Attributes:
        kind: the time law: ``"lspb"``, ``"quintic"``, ``"jerk-limited"`` (Ruckig; joint moves) or
            ``"time-optimal"`` (TOPP-RA within half the effort limits; see :mod:`scara_pin.planning`).
        start: start joint coordinates [rad or m].
        goal: goal joint coordinates; or give ``waypoints`` or ``tool_path`` instead.
        waypoints: points visited in turn after ``start``, each a full joint vector.
        max_velocity: scalar or per joint [rad/s or m/s].
        acceleration: scalar or per joint [rad/s^2 or m/s^2].
        jerk: scalar or per joint [rad/s^3 or m/s^3] (``jerk-limited``).
        tool_path: tool poses visited in turn after the start's, each
            :class:`~scara_pin.trajectories.tool_path.ToolWaypoint` (``position``, ``orientation``, ``via``).
        tool_speed: the tool's cruise speed along a tool path [m/s].
        tool_acceleration: the tool's acceleration along a tool path [m/s^2].
        tool_angular_speed: the tool's angular speed along a tool path [rad/s].
        speed_scale: the move as planned run this many times as fast (the speed study's scale).
    """

    kind: str = "lspb"
    start: tuple[float, ...] | None = None
    goal: tuple[float, ...] | None = None
    waypoints: tuple[tuple[float, ...], ...] | None = None
    max_velocity: Any = None
    acceleration: Any = None
    jerk: Any = None
    tool_path: tuple[ToolWaypoint, ...] | None = None
    tool_speed: float | None = None
    tool_acceleration: float | None = None
    tool_angular_speed: float | None = None
    speed_scale: float = 1.0


class ReferencePlan(NamedTuple):
    """The reference of a scenario and what checking it against the effort limits found.

    Attributes:
        trajectory: the reference to follow.
        time_scale: how much a default move was slowed (1: not at all).
        findings: what to tell the user before the run.
        planned: the move before the speed scale (the controller's gains are derived from it);
            ``None``: the same as ``trajectory``.
    """

    trajectory: Trajectory
    time_scale: float
    findings: tuple[str, ...]
    planned: Trajectory | None = None


@dataclasses.dataclass(frozen=True)
class Scenario:
    """Everything that defines one closed-loop run.

    Attributes:
        robot: catalog name or URDF path.
        locked_joints: ``{name: value}`` to lock, or names (held at zero, clipped into the
            limits); ``None`` for the catalog's default.
        reference: the desired motion.
        hold: time the goal is held after the reference ends [s].
        duration: simulated time [s]; ``None`` for the reference's duration plus ``hold``.
        controller: a name of :data:`scara_pin.controllers.CONTROLLERS`.
        gains: overrides of the default gains (partial is fine).
        control_period: controller sampling period [s].
        plant_substeps: plant integration steps per control period.
        integrator: ``"rk4"`` or ``"euler"``.
        mass_scale: plant masses and inertias times this; the controller keeps the nominal model.
        model_error: relative error of masses and inertias the sliding-mode gains cover (0.3).
        unlocked_joints: joints taken out of the default lock (a gripper to be moved).
        plant: the ``[plant]`` table: ``preset`` (``ideal`` or ``realistic``) and any field of
            :class:`~scara_pin.plant.PlantSpec` to change in it; ``mass_scale`` above multiplies
            the plant's.
        tool_frame: the frame whose task-space error is reported (a frame of the robot model);
            ``None``: the robot's tool (:meth:`~scara_pin.robot.Robot.tool_frame`).
    """

    robot: str = "scara"
    locked_joints: Mapping[str, float] | tuple[str, ...] | None = None
    reference: ReferenceSpec = ReferenceSpec()
    hold: float = paper.HOLD_TIME
    duration: float | None = None
    controller: str = "vs"
    gains: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    control_period: float = 1e-3
    plant_substeps: int = 1
    integrator: str = "rk4"
    mass_scale: float = 1.0
    model_error: float = MODEL_ERROR
    unlocked_joints: tuple[str, ...] = ()
    plant: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    tool_frame: str | None = None

    def __post_init__(self) -> None:
        """Check every value's type and range, in one place; normalise sequences to tuples."""
        _check_string("robot", self.robot)
        if self.controller not in CONTROLLERS or not isinstance(self.controller, str):
            raise InvalidScenario(f"unknown controller {self.controller!r}; known: {', '.join(CONTROLLERS)}")
        if self.integrator not in [i.value for i in Integrator] or not isinstance(self.integrator, str):
            raise InvalidScenario(f"unknown integrator {self.integrator!r}; known: {[i.value for i in Integrator]}")
        _check_number("hold", self.hold, minimum=0.0, inclusive=True, unit="s")
        _check_number("control_period", self.control_period, minimum=0.0, unit="s")
        _check_number("mass_scale", self.mass_scale, minimum=0.0)
        _check_number("model_error", self.model_error, minimum=0.0, inclusive=True)
        if isinstance(self.unlocked_joints, str) or not all(isinstance(n, str) for n in self.unlocked_joints):
            raise InvalidScenario(f"unlocked_joints must be a list of joint names, got {self.unlocked_joints!r}")
        object.__setattr__(self, "unlocked_joints", tuple(self.unlocked_joints))
        if self.tool_frame is not None:
            _check_string("tool_frame", self.tool_frame)
        if self.duration is not None:
            _check_number("duration", self.duration, minimum=0.0, unit="s")
        if isinstance(self.plant_substeps, bool) or not isinstance(self.plant_substeps, int) or self.plant_substeps < 1:
            raise InvalidScenario(f"plant_substeps must be an integer >= 1, got {self.plant_substeps!r}")
        object.__setattr__(self, "locked_joints", _check_locked(self.locked_joints))
        if not isinstance(self.reference, ReferenceSpec):
            raise InvalidScenario(f"reference must be a ReferenceSpec, got {type(self.reference).__name__}")
        object.__setattr__(self, "reference", _check_reference(self.reference))
        object.__setattr__(self, "gains", _check_gains(self.controller, self.gains))
        if not isinstance(self.plant, Mapping):
            raise InvalidScenario(f"plant must be a table, got {self.plant!r}")
        fields = {f.name for f in dataclasses.fields(PlantSpec)} | {"preset"}
        unknown = sorted(set(self.plant) - fields)
        if unknown:
            raise InvalidScenario(f"unknown keys {unknown} in [plant]; allowed: {sorted(fields)}")
        preset = self.plant.get("preset", "ideal")
        if not isinstance(preset, str) or preset not in PLANT_PRESETS:
            raise InvalidScenario(f"[plant] preset must be one of {', '.join(PLANT_PRESETS)}; got {preset!r}")
        for key, value in self.plant.items():  # each value's type and range now, rather than at build
            if key != "preset":
                try:
                    check_plant_field(key, _plain(value))
                except InvalidArgument as exc:
                    raise InvalidScenario(f"[plant] {exc}") from None
        has_encoder = self.plant.get("encoder_counts") is not None or "encoder_counts" in PRESET_FIELDS[preset]
        for needs_encoder in ("sensor_noise", "velocity_cutoff"):
            if self.plant.get(needs_encoder) is not None and not has_encoder:
                raise InvalidScenario(
                    f"[plant] {needs_encoder} needs encoder_counts (the {preset} preset has no encoder)"
                )

    def with_controller(self, controller: str, **changes) -> Scenario:
        """This scenario with another controller: its gains stay only if the controller does."""
        gains = dict(self.gains) if controller == self.controller else {}
        return dataclasses.replace(self, controller=controller, gains=gains, **changes)

    def requirements(self) -> tuple[Requirement, ...]:
        """What this scenario needs of the URDF: defaults derived from limits need them all."""
        needs = [Requirement.DYNAMICS, Requirement.EFFORT]
        spec = self.reference
        if (
            spec.max_velocity is None
            or spec.acceleration is None
            or spec.tool_path is not None
            or spec.kind == "time-optimal"
        ):
            needs.append(Requirement.VELOCITY)
        if spec.start is None or (spec.goal is None and spec.waypoints is None and spec.tool_path is None):
            needs.append(Requirement.POSITION)
        return tuple(needs)

    def plant_spec(self, robot: Robot) -> PlantSpec:
        """The plant for ``robot``: the preset, changed by the ``[plant]`` table and ``mass_scale``.

        Every field of the table replaces the preset's, but for the ``friction`` and ``payload``
        tables, whose keys change the preset's table key by key (``friction = {coulomb = 5}`` on
        the realistic preset keeps its breakaway, viscous and Stribeck values).
        """
        changes = {k: _plain(v) for k, v in self.plant.items() if k != "preset"}
        spec = plant_preset(self.plant.get("preset", "ideal"), robot)
        for key in ("friction", "payload"):
            preset_table = getattr(spec, key)
            if isinstance(changes.get(key), Mapping) and isinstance(preset_table, Mapping):
                changes[key] = {**preset_table, **changes[key]}
        try:
            spec = spec.with_changes(**changes)
            if self.mass_scale != 1.0:
                spec = spec.with_changes(mass_scale=spec.mass_scale * self.mass_scale)
        except InvalidArgument as exc:
            raise InvalidScenario(f"[plant]: {exc}") from None
        return spec

    def load_robot(self) -> Robot:
        """The controller's (nominal) robot model."""
        return load_robot(self.robot, locked_joints=self.locked_joints, unlocked_joints=self.unlocked_joints)

    def trajectory(self, robot: Robot) -> Trajectory:
        """The reference trajectory, with defaults filled in for ``robot`` (see :meth:`plan_reference`)."""
        return self.plan_reference(robot).trajectory

    def plan_reference(self, robot: Robot) -> ReferencePlan:
        """The reference, checked against the effort limits by inverse dynamics along it.

        A move whose speed comes from the defaults (no ``max_velocity`` or ``acceleration`` given;
        on a tool path no ``tool_speed`` or ``tool_acceleration``) is slowed until no joint needs
        more than :data:`scara_pin.feasibility.EFFORT_SHARE` of its effort; a move given in full is
        kept and each joint above that share is reported. A time-optimal move is planned within
        that share. ``reference.speed_scale`` then runs the move that many times as fast; the
        joints it pushes past the share are reported.
        """
        plan = self._plan_at_speed_one(robot)
        speed = self.reference.speed_scale
        if speed == 1.0:
            return plan
        scaled = TimeScaled(plan.trajectory, speed)
        findings = effort_demand(robot, scaled, self.control_period).findings(robot.joint_names)
        return ReferencePlan(
            scaled,
            plan.time_scale,
            (*plan.findings, *(f"the reference at speed x{speed:g}: {line}" for line in findings)),
            plan.trajectory,
        )

    def _plan_at_speed_one(self, robot: Robot) -> ReferencePlan:
        trajectory = self._trajectory(robot, 1.0)
        spec = self.reference
        if spec.kind == "time-optimal":
            return ReferencePlan(trajectory, 1.0, ())
        if spec.tool_path is not None:
            defaulted_speed = spec.tool_speed is None or spec.tool_acceleration is None
        else:
            defaulted_speed = spec.max_velocity is None or spec.acceleration is None
        if defaulted_speed and not is_paper_scara(robot):
            scale = time_scale_to_fit(robot, trajectory)
            if not math.isfinite(scale):
                demand = effort_demand(robot, trajectory)
                weak = [robot.joint_names[i] for i in np.flatnonzero(demand.gravity >= EFFORT_SHARE * demand.limit)]
                return ReferencePlan(
                    trajectory,
                    1.0,
                    (f"gravity alone needs more than {EFFORT_SHARE:.0%} of the effort of {weak}: move not slowed",),
                )
            if scale > 1.0:
                trajectory = self._trajectory(robot, scale)
                return ReferencePlan(
                    trajectory,
                    scale,
                    (f"default move slowed x{scale:.2f} to need at most {EFFORT_SHARE:.0%} of each joint's effort",),
                )
            return ReferencePlan(trajectory, 1.0, ())
        findings = effort_demand(robot, trajectory).findings(robot.joint_names)
        return ReferencePlan(trajectory, 1.0, tuple(f"the reference: {line}" for line in findings))

    def _trajectory(self, robot: Robot, time_scale: float) -> Trajectory:
        """The reference with defaulted velocity and acceleration slowed by ``time_scale``."""
        spec = self.reference
        paper_move = spec.start is None and spec.goal is None and spec.waypoints is None and spec.tool_path is None
        if is_paper_scara(robot) and paper_move:
            defaults = paper.PAPER_REFERENCE
        else:
            defaults = default_reference(robot)
        start = spec.start if spec.start is not None else defaults["start"]
        if spec.tool_path is not None:
            if spec.goal is not None or spec.waypoints is not None:
                raise InvalidScenario("give one of reference.goal, reference.waypoints, reference.tool_path")
            speeds = {
                name: getattr(spec, name) / scale
                for name, scale in (
                    ("tool_speed", time_scale),
                    ("tool_acceleration", time_scale**2),
                    ("tool_angular_speed", time_scale),
                )
                if getattr(spec, name) is not None
            }
            return tool_path_reference(
                robot,
                start,
                spec.tool_path,
                spec.kind,
                sample_period=self.control_period,
                frame=robot.frame_id(self.tool_frame),  # the path is the reported frame's
                **speeds,
            )
        if spec.waypoints is not None:
            if spec.goal is not None:
                raise InvalidScenario("give either reference.goal or reference.waypoints, not both")
            points = [start, *spec.waypoints]
        else:
            points = [start, spec.goal if spec.goal is not None else defaults["goal"]]
        max_velocity = spec.max_velocity if spec.max_velocity is not None else defaults["max_velocity"]
        acceleration = spec.acceleration if spec.acceleration is not None else defaults["acceleration"]
        jerk = spec.jerk if spec.jerk is not None else DEFAULT_JERK_RATE * np.asarray(acceleration, dtype=float)
        if time_scale != 1.0:
            max_velocity = np.asarray(max_velocity, dtype=float) / time_scale
            acceleration = np.asarray(acceleration, dtype=float) / time_scale**2
        if spec.kind == "time-optimal":
            for index, (a, b) in enumerate(itertools.pairwise(points), start=1):
                LSPB(a, b, 1.0, 1.0, robot=robot)  # the same checks of the points as every kind
                if np.array_equal(np.asarray(a, dtype=float), np.asarray(b, dtype=float)):
                    raise InvalidScenario(f"reference segment {index} has zero length: it ends where it starts")
            paths = [JointPath([0.0, 1.0], [a, b]) for a, b in itertools.pairwise(points)]
            return time_optimal_reference(robot, paths, sample_period=self.control_period)
        if spec.kind == "jerk-limited":
            return jerk_limited_reference(points, max_velocity, acceleration, np.asarray(jerk) / time_scale**3, robot)
        kind = TRAJECTORY_KINDS[spec.kind]
        segments = [kind(a, b, max_velocity, acceleration, robot=robot) for a, b in itertools.pairwise(points)]
        if len(segments) == 1:
            return segments[0]
        return Piecewise(segments)

    def build_controller(self, robot: Robot, reference: Trajectory, delay_ticks: int = 0) -> Controller:
        """The controller with default gains, overridden by :attr:`gains`.

        A law that predicts over its own tick (``vs-implicit``) is also told the control period and
        the computation delay of its own loop (``delay_ticks``): facts of the controller's
        hardware, not of the plant it does not know.
        """
        gains = default_gains(self.controller, robot, reference, self.control_period, self.model_error)
        gains.update(self.gains)
        cls = CONTROLLERS[self.controller]
        parameters = inspect.signature(cls).parameters
        if "control_period" in parameters:  # a law that predicts over one tick
            gains["control_period"] = self.control_period
        if "delay_ticks" in parameters:
            gains["delay_ticks"] = delay_ticks
        return cls(robot, **gains)

    def coverage_findings(self, controller: Controller, reference: Trajectory, friction=None) -> list[str]:
        """What the gains or the motors cannot cover, before the run, for every law.

        Args:
            controller: the built law.
            reference: the move.
            friction: the plant's :class:`~scara_pin.plant.JointFriction`, or None.

        Sliding mode with a switching gain: joints whose ``u0`` is below what the law cannot predict
        (the model error and the plant's friction, :func:`scara_pin.tuning.switching_coverage`).
        Every law, where the plant has friction: joints whose effort cannot give the reference's
        torque plus the friction's breakaway and viscous drag at the peak speed within 90 %.
        """
        robot = controller.robot
        speed = _peak_speed(reference)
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
        if self.controller not in ("vs", "vs-eq", "vs-implicit"):
            return findings
        u0 = controller.parameters()["switching_gain"]
        coverage = switching_coverage(self.controller, robot, reference, u0, self.model_error, drag)
        return findings + [
            f"joint {robot.joint_names[i]}: switching gain {coverage.switching_gain[i]:.4g} is below the "
            f"{coverage.unpredicted[i]:.4g} the law cannot predict under a {self.model_error:.0%} model error"
            + ("" if drag is None else " and the plant's friction")
            for i in np.flatnonzero(~coverage.covered)
        ]

    def tolerance(self, controller: Controller, reference: Trajectory) -> tuple[np.ndarray | None, list[str]]:
        """The tracking tolerance the gains promise per joint, and the joints where it is a large part of the move.

        See :func:`scara_pin.tuning.tracking_tolerance`; a joint whose tolerance exceeds
        :data:`scara_pin.tuning.TOLERANCE_SHARE` of its move is reported.
        """
        robot = controller.robot
        tolerance = tracking_tolerance(
            self.controller, robot, reference, controller.parameters(), self.control_period, self.model_error
        )
        if tolerance is None:
            return None, []
        samples = reference.sample_many(np.linspace(0.0, reference.duration, 201)).q
        move = np.abs(samples - samples[0]).max(axis=0)
        return tolerance, [
            f"joint {robot.joint_names[i]}: the gains promise |e| <= {tolerance[i]:.3g} only, "
            f"{tolerance[i] / move[i]:.0%} of its {move[i]:.3g} move (its effort limit and friction are large "
            f"against its inertia at a {self.control_period * 1e3:g} ms period)"
            for i in np.flatnonzero(tolerance > TOLERANCE_SHARE * move)
            if move[i] > 0
        ]

    def build(self, robot: Robot | None = None) -> Simulation:
        """The configured simulation (nothing has run yet).

        Args:
            robot: the model :meth:`load_robot` gives, loaded already (a study reuses one across
                the runs of a task instead of parsing the URDF again); by default it is loaded.
        """
        robot = self.load_robot() if robot is None else robot
        robot.check_complete(self.requirements())  # reported before any default is derived
        robot.frame_id(self.tool_frame)  # an unknown tool frame is reported before the run
        plan = self.plan_reference(robot)
        reference = plan.trajectory
        spec = self.plant_spec(robot)
        # Gains are derived from the move as planned: a faster run of it meets the same controller.
        controller = self.build_controller(robot, plan.planned or reference, spec.delay_ticks)
        plant = spec.build(robot, integrator=self.integrator)
        tolerance, loose = self.tolerance(controller, reference)
        coverage = self.coverage_findings(controller, reference, plant.friction)
        warnings = [*robot.warnings(), *plan.findings, *coverage, *loose, *switching_gain_findings(controller)]
        options = self._simulation_options(reference)
        if spec.delay_ticks * self.control_period >= options["duration"]:
            warnings.append(
                f"the plant's delay of {spec.delay_ticks} ticks is as long as the run or longer: no torque will act"
            )
        return Simulation(
            plant,
            controller,
            reference,
            metadata={
                "scenario": self.as_dict(),
                "reference_time_scale": plan.time_scale,
                "reference_duration": reference.duration,
                "plant": spec.as_dict(),
                "tracking_tolerance": None if tolerance is None else tolerance.tolist(),
            },
            warnings=warnings,
            **options,
        )

    def build_loop(self, driver=None, robot: Robot | None = None, **options) -> ControlLoop:
        """The scenario's controller and reference in a :class:`~scara_pin.loop.ControlLoop` (not run yet).

        Args:
            driver: the arm; default: the scenario's plant behind a
                :class:`~scara_pin.loop.SimulatedDriver` in lockstep (``realtime=True`` among
                ``options`` steps it by the wall clock and paces the loop by the clock).
            robot: the model, loaded already (default: loaded).
            options: for :class:`~scara_pin.loop.ControlLoop` (guards, safe_state, estimator ...).
        """
        simulation = self.build(robot)
        realtime = options.pop("realtime", False)
        if driver is None:
            driver = SimulatedDriver(
                simulation.effects,
                control_period=self.control_period,
                plant_substeps=self.plant_substeps,
                initial_position=simulation.plant.coordinates(simulation.initial_q),
                initial_velocity=simulation.initial_v,
                realtime=realtime,
            )
            if realtime:
                options.setdefault("pacing", "clock")
        options.setdefault("control_period", self.control_period)
        options.setdefault("duration", simulation.duration)
        options.setdefault("tool_frame", self.tool_frame)
        return ControlLoop(simulation.controller, simulation.reference, driver, metadata=simulation.metadata, **options)

    def _simulation_options(self, reference: Trajectory) -> dict[str, Any]:
        return {
            "duration": reference.duration + self.hold if self.duration is None else self.duration,
            "control_period": self.control_period,
            "plant_substeps": self.plant_substeps,
            "integrator": self.integrator,
        }

    def as_dict(self) -> dict[str, Any]:
        """Plain data (lists, numbers, strings) that :func:`scenario_from_dict` reads back."""
        out = dataclasses.asdict(self)
        locked = self.locked_joints
        out["locked_joints"] = None if locked is None else dict(locked) if isinstance(locked, Mapping) else list(locked)
        out["unlocked_joints"] = list(self.unlocked_joints)
        out["plant"] = _listed(dict(self.plant))
        out["gains"] = {k: (np.asarray(v).tolist() if not isinstance(v, bool) else v) for k, v in self.gains.items()}
        tool_path = out["reference"].pop("tool_path")
        out["reference"] = {k: (np.asarray(v).tolist() if v is not None else None) for k, v in out["reference"].items()}
        out["reference"]["kind"] = self.reference.kind
        out["reference"]["tool_path"] = (
            None
            if tool_path is None
            else [
                {key: _listed(value) for key, value in zip(_TOOL_POSE_KEYS, pose, strict=True) if value is not None}
                for pose in self.reference.tool_path or ()
            ]
        )
        return out


def _listed(value):
    """Tuples back to lists, for plain data."""
    if isinstance(value, tuple):
        return [_listed(v) for v in value]
    if isinstance(value, Mapping):
        return {k: _listed(v) for k, v in value.items()}
    return value


def _plain(value):
    """TOML lists as tuples (PlantSpec's fields are compared and hashed)."""
    if isinstance(value, list):
        return tuple(_plain(v) for v in value)
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    return value


def _check_string(key: str, value) -> None:
    if not isinstance(value, str) or not value:
        raise InvalidScenario(f"{key} must be a non-empty string, got {value!r}")


def _check_number(key: str, value, *, minimum: float, inclusive: bool = False, unit: str = "") -> None:
    ok = is_real_number(value) and math.isfinite(value) and (value >= minimum if inclusive else value > minimum)
    if not ok:
        relation = ">=" if inclusive else ">"
        units = f" [{unit}]" if unit else ""
        raise InvalidScenario(f"{key} must be a finite number {relation} {minimum:g}{units}, got {value!r}")


def _numbers(key: str, value, *, scalar_ok: bool) -> float | tuple[float, ...]:
    """A number or a list of numbers (never a string, a boolean or a table)."""
    if scalar_ok and is_real_number(value):
        return float(value)
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, (list, tuple, np.ndarray)):
        expected = "a number or a list of numbers" if scalar_ok else "a list of numbers"
        raise InvalidScenario(f"{key} must be {expected}, got {value!r}")
    if not all(is_real_number(x) for x in value):
        raise InvalidScenario(f"{key} must hold numbers only, got {list(value)!r}")
    return tuple(float(x) for x in value)


def _check_locked(locked) -> Mapping[str, float] | tuple[str, ...] | None:
    if locked is None:
        return None
    if isinstance(locked, Mapping):
        out = {}
        for name, value in locked.items():
            if not is_real_number(value) or not math.isfinite(value):
                raise InvalidScenario(f"locked_joints.{name} must be a finite number [rad or m], got {value!r}")
            out[str(name)] = float(value)
        return out
    if isinstance(locked, (list, tuple)) and all(isinstance(name, str) for name in locked):
        return tuple(locked)
    raise InvalidScenario(f"locked_joints must be a table {{joint = value}} or a list of joint names, got {locked!r}")


def _check_reference(spec: ReferenceSpec) -> ReferenceSpec:
    if not isinstance(spec.kind, str) or spec.kind not in TIME_LAWS:
        raise InvalidScenario(f"unknown reference.kind {spec.kind!r}; known: {', '.join(TIME_LAWS)}")
    changes: dict[str, Any] = {}
    for key in ("start", "goal"):
        value = getattr(spec, key)
        changes[key] = None if value is None else _numbers(f"reference.{key}", value, scalar_ok=False)
    if spec.waypoints is not None:
        if isinstance(spec.waypoints, (str, Mapping)) or not isinstance(spec.waypoints, (list, tuple)):
            raise InvalidScenario(f"reference.waypoints must be a list of joint vectors, got {spec.waypoints!r}")
        changes["waypoints"] = tuple(
            _numbers(f"reference.waypoints[{i}]", point, scalar_ok=False) for i, point in enumerate(spec.waypoints)
        )
        if spec.goal is not None:
            raise InvalidScenario("give either reference.goal or reference.waypoints, not both")
    for key in ("max_velocity", "acceleration", "jerk"):
        value = getattr(spec, key)
        changes[key] = None if value is None else _numbers(f"reference.{key}", value, scalar_ok=True)
    for key in ("tool_speed", "tool_acceleration", "tool_angular_speed"):
        value = getattr(spec, key)
        if value is not None:
            low, high = TOOL_LIMIT_RANGE
            if not (is_real_number(value) and math.isfinite(value) and low <= value <= high):
                raise InvalidScenario(f"reference.{key} must be a number in [{low:g}, {high:g}], got {value!r}")
            changes[key] = float(value)
    try:
        changes["speed_scale"] = check_speed_scale(spec.speed_scale, "reference.speed_scale")
    except InvalidArgument as exc:
        raise InvalidScenario(str(exc)) from None
    if spec.tool_path is not None:
        changes["tool_path"] = _check_tool_path(spec.tool_path)
        if spec.goal is not None or spec.waypoints is not None:
            raise InvalidScenario("give one of reference.goal, reference.waypoints, reference.tool_path")
        if spec.kind == "jerk-limited":
            raise InvalidScenario("a tool path's time law is lspb, quintic or time-optimal, not jerk-limited")
    if spec.kind == "time-optimal":
        given = [k for k in ("max_velocity", "acceleration", "jerk") if getattr(spec, k) is not None]
        if given:
            raise InvalidScenario(f"reference.{given[0]} does not apply to a time-optimal move (the URDF's limits do)")
    if spec.jerk is not None and spec.kind != "jerk-limited":
        raise InvalidScenario(f"reference.jerk applies to kind 'jerk-limited' only, not {spec.kind!r}")
    return dataclasses.replace(spec, **changes) if any(changes[k] is not getattr(spec, k) for k in changes) else spec


def _check_tool_path(poses) -> tuple[ToolWaypoint, ...]:
    """The ``tool_path`` list of pose tables as waypoints (values checked by kind and size here)."""
    if isinstance(poses, (str, Mapping)) or not isinstance(poses, (list, tuple)):
        raise InvalidScenario(f"reference.tool_path must be a list of pose tables, got {poses!r}")
    if not poses:
        raise InvalidScenario("reference.tool_path is empty: give at least one pose { position = [x, y, z] }")
    out = []
    for i, pose in enumerate(poses):
        where = f"reference.tool_path[{i}]"
        if isinstance(pose, ToolWaypoint):
            pose = {k: v for k, v in zip(_TOOL_POSE_KEYS, pose, strict=True) if v is not None}
        if not isinstance(pose, Mapping):
            raise InvalidScenario(f"{where} must be a table {{ position = [x, y, z] }}, got {pose!r}")
        unknown = sorted(set(pose) - set(_TOOL_POSE_KEYS))
        if unknown or "position" not in pose:
            raise InvalidScenario(f"{where} needs a position and may have {list(_TOOL_POSE_KEYS)}; got {sorted(pose)}")
        position = _numbers(f"{where}.position", pose["position"], scalar_ok=False)
        via = None if pose.get("via") is None else _numbers(f"{where}.via", pose["via"], scalar_ok=False)
        for key, point in (("position", position), ("via", via)):
            if isinstance(point, tuple) and (len(point) not in (2, 3) or not all(map(math.isfinite, point))):
                raise InvalidScenario(f"{where}.{key} must be 2 or 3 finite numbers [m], got {list(point)}")
        orientation = pose.get("orientation")
        if orientation is not None:
            orientation = _numbers(f"{where}.orientation", orientation, scalar_ok=True)
            values = [orientation] if isinstance(orientation, float) else list(orientation)
            if len(values) not in (1, 3) or not all(map(math.isfinite, values)):
                raise InvalidScenario(
                    f"{where}.orientation must be a yaw or [roll, pitch, yaw], finite [rad], got {orientation!r}"
                )
        out.append(ToolWaypoint(position, orientation, via))  # type: ignore[arg-type]
    return tuple(out)


def _check_gains(controller: str, gains) -> dict[str, Any]:
    if not isinstance(gains, Mapping):
        raise InvalidScenario(f"gains must be a table, got {gains!r}")
    declared = {gain.name: gain for gain in CONTROLLERS[controller].gains}
    unknown = sorted(set(gains) - set(declared))
    if unknown:
        raise InvalidScenario(
            f"gains {unknown} do not apply to controller '{controller}'; its gains are {list(declared)}"
        )
    out: dict[str, Any] = {}
    for name, value in gains.items():
        if declared[name].flag:
            if not isinstance(value, (bool, np.bool_)):
                raise InvalidScenario(f"gains.{name} must be true or false, got {value!r}")
            out[name] = bool(value)
        else:
            out[name] = _numbers(f"gains.{name}", value, scalar_ok=True)
    return out


def _peak_speed(reference: Trajectory) -> np.ndarray:
    """Largest ``|v_d|`` per joint along ``reference`` (201 samples)."""
    return np.abs(reference.sample_many(np.linspace(0.0, reference.duration, 201)).v).max(axis=0)


def default_reference(robot: Robot) -> dict[str, Any]:
    """A safe point-to-point move derived from the URDF's limits.

    Start at the middle of each joint's range (zero for continuous joints); move each joint by
    :data:`DEFAULT_TRAVEL_FRACTION` of its range (at most 2 pi), alternating direction from
    joint to joint; cruise at :data:`DEFAULT_SPEED_FRACTION` of the velocity limit and
    accelerate at :data:`DEFAULT_ACCELERATION_RATE` times it. The velocity limits are the working
    ones (:meth:`scara_pin.Robot.working_limits`: a placeholder such as 50000 rad/s is replaced).
    """
    lower, upper = np.asarray(robot.position_lower), np.asarray(robot.position_upper)
    continuous = np.array([k is JointKind.CONTINUOUS for k in robot.joint_kinds])
    start = np.where(continuous, 0.0, 0.5 * (np.where(continuous, 0.0, lower) + np.where(continuous, 0.0, upper)))
    span = np.where(continuous, 2 * np.pi, np.minimum(upper - lower, 2 * np.pi))
    direction = np.where(np.arange(robot.nv) % 2 == 0, 1.0, -1.0)
    goal = start + direction * DEFAULT_TRAVEL_FRACTION * span
    velocity = robot.working_limits().velocity
    return {
        "start": start.tolist(),
        "goal": goal.tolist(),
        "max_velocity": (DEFAULT_SPEED_FRACTION * velocity).tolist(),
        "acceleration": (DEFAULT_ACCELERATION_RATE * velocity).tolist(),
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
        **first._simulation_options(simulation.reference),
    )


def scenario_from_dict(data: Mapping[str, Any], *, origin: str = "scenario") -> Scenario:
    """A :class:`Scenario` from plain data (a parsed TOML file); :class:`Scenario` checks the values.

    Raises:
        InvalidScenario: unknown keys, a value of the wrong type or range; the message names
            ``origin`` and the key.
    """
    if not isinstance(data, Mapping):
        raise InvalidScenario(f"{origin}: a scenario must be a table, got {type(data).__name__}")
    fields = {f.name for f in dataclasses.fields(Scenario)}
    unknown = sorted(set(data) - fields)
    if unknown:
        raise InvalidScenario(f"{origin}: unknown keys {unknown}; allowed: {sorted(fields)}")
    values = dict(data)
    reference = values.pop("reference", {})
    if not isinstance(reference, Mapping):
        raise InvalidScenario(f"{origin}: [reference] must be a table, got {reference!r}")
    ref_fields = {f.name for f in dataclasses.fields(ReferenceSpec)}
    unknown = sorted(set(reference) - ref_fields)
    if unknown:
        raise InvalidScenario(f"{origin}: unknown keys {unknown} in [reference]; allowed: {sorted(ref_fields)}")
    try:
        return Scenario(reference=ReferenceSpec(**reference), **values)
    except InvalidScenario as exc:
        raise InvalidScenario(f"{origin}: {exc}") from None


SHIPPED_SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
"""Example scenario files shipped with the package (``--config NAME`` finds them)."""


def shipped_scenarios() -> list[str]:
    """Names of the shipped example scenarios."""
    return sorted(p.stem for p in SHIPPED_SCENARIOS.glob("*.toml"))


def load_scenario(path: str | Path) -> Scenario:
    """Read a TOML scenario file (format: ``scara_pin/scenarios/README.md``).

    Args:
        path: a ``.toml`` file, or the name of a shipped scenario (see :func:`shipped_scenarios`).
            A relative URDF path in the file is taken relative to the file's folder.

    Raises:
        InvalidScenario: missing file, TOML syntax error, unknown keys or bad values.
    """
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib  # type: ignore[no-redef]

    path = Path(path)
    if not path.exists() and path.suffix == "" and (SHIPPED_SCENARIOS / f"{path}.toml").is_file():
        path = SHIPPED_SCENARIOS / f"{path}.toml"
    try:
        with path.open("rb") as handle:
            data = tomllib.load(handle)
    except FileNotFoundError:
        raise InvalidScenario(
            f"no scenario file '{path}'; shipped scenarios: {', '.join(shipped_scenarios())}"
        ) from None
    except IsADirectoryError:
        raise InvalidScenario(f"scenario '{path}' is a folder, not a TOML file") from None
    except UnicodeDecodeError as exc:
        raise InvalidScenario(f"{path}: not UTF-8 text (TOML files are UTF-8): byte {exc.start}") from None
    except tomllib.TOMLDecodeError as exc:
        raise InvalidScenario(f"{path}: not valid TOML: {exc}") from None
    except OSError as exc:
        raise InvalidScenario(f"cannot read scenario '{path}': {exc.strerror}") from None
    robot = data.get("robot")
    if isinstance(robot, str) and robot.endswith(".urdf") and not Path(robot).is_absolute():
        data["robot"] = str((path.parent / robot).resolve())
    return scenario_from_dict(data, origin=str(path))
