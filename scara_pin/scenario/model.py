"""The :class:`Scenario`: everything that defines a run (robot, reference, controller, plant, periods).

:class:`Scenario` is what the CLI's options and the TOML scenario files fill in;
:meth:`Scenario.build` turns it into a :class:`~scara_pin.simulation.Simulation` that can be
inspected before it runs. Whatever a scenario leaves out takes a documented default:

* robot ``scara``: the paper's case (reference (24), gains (23), 0.5 s hold);
* any other arm: :func:`~scara_pin.scenario.default_reference` and the rules of :mod:`scara_pin.tuning`.

Its values are checked in :mod:`.checks`, its reference planned in :mod:`.reference`, and what it
builds is built in :mod:`.building`; the methods here are the documented entry points.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from .. import paper
from ..controllers import CONTROLLERS, Controller
from ..errors import InvalidArgument, InvalidScenario
from ..loop import ControlLoop
from ..plant import PLANT_PRESETS, PRESET_FIELDS, Integrator, PlantSpec, check_plant_field, plant_preset
from ..robot import Requirement, Robot, load_robot
from ..simulation import Simulation
from ..trajectories import Trajectory
from ..tuning import MODEL_ERROR
from .building import build_controller, build_loop, build_simulation, coverage_findings, tolerance
from .checks import (
    TOOL_POSE_KEYS,
    check_gains,
    check_locked,
    check_number,
    check_reference,
    check_string,
    listed,
    plain,
)
from .reference import ReferencePlan, ReferenceSpec, build_trajectory, plan_reference

__all__ = ["GAIN_NAMES", "Scenario"]

GAIN_NAMES = {name: cls.gain_names() for name, cls in CONTROLLERS.items()}
"""Each controller's gain names, from the registry's declarations."""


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
        model: an identified model file (``scara-pin identify --out``) the controller uses
            instead of the URDF's inertials (:meth:`controller_robot`): the law, its default gains,
            the feasibility checks, the time-optimal planner and the braking model believe it,
            friction feed-forward included, while the plant stays the URDF's robot with the
            ``[plant]`` effects. ``None``: the URDF's model.
    """

    robot: str = "scara"
    locked_joints: Mapping[str, float] | tuple[str, ...] | None = None
    reference: ReferenceSpec = dataclasses.field(default_factory=ReferenceSpec)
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
    model: str | None = None

    def __post_init__(self) -> None:
        """Check every value's type and range, in one place; normalise sequences to tuples."""
        check_string("robot", self.robot)
        if self.controller not in CONTROLLERS or not isinstance(self.controller, str):
            raise InvalidScenario(f"unknown controller {self.controller!r}; known: {', '.join(CONTROLLERS)}")
        if self.integrator not in [i.value for i in Integrator] or not isinstance(self.integrator, str):
            raise InvalidScenario(f"unknown integrator {self.integrator!r}; known: {[i.value for i in Integrator]}")
        check_number("hold", self.hold, minimum=0.0, inclusive=True, unit="s")
        check_number("control_period", self.control_period, minimum=0.0, unit="s")
        check_number("mass_scale", self.mass_scale, minimum=0.0)
        check_number("model_error", self.model_error, minimum=0.0, inclusive=True)
        if isinstance(self.unlocked_joints, str) or not all(isinstance(n, str) for n in self.unlocked_joints):
            raise InvalidScenario(f"unlocked_joints must be a list of joint names, got {self.unlocked_joints!r}")
        object.__setattr__(self, "unlocked_joints", tuple(self.unlocked_joints))
        if self.tool_frame is not None:
            check_string("tool_frame", self.tool_frame)
        if self.model is not None:
            check_string("model", self.model)
        if self.duration is not None:
            check_number("duration", self.duration, minimum=0.0, unit="s")
        if isinstance(self.plant_substeps, bool) or not isinstance(self.plant_substeps, int) or self.plant_substeps < 1:
            raise InvalidScenario(f"plant_substeps must be an integer >= 1, got {self.plant_substeps!r}")
        object.__setattr__(self, "locked_joints", check_locked(self.locked_joints))
        if not isinstance(self.reference, ReferenceSpec):
            raise InvalidScenario(f"reference must be a ReferenceSpec, got {type(self.reference).__name__}")
        object.__setattr__(self, "reference", check_reference(self.reference))
        object.__setattr__(self, "gains", check_gains(self.controller, self.gains))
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
                    check_plant_field(key, plain(value))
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
        changes = {k: plain(v) for k, v in self.plant.items() if k != "preset"}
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
        """The URDF's robot: the plant's rigid body before the ``[plant]`` changes, and the nominal model."""
        return load_robot(self.robot, locked_joints=self.locked_joints, unlocked_joints=self.unlocked_joints)

    def controller_robot(self, robot: Robot | None = None) -> Robot:
        """The controller's model: ``robot`` (default :meth:`load_robot`) with :attr:`model` applied, if any.

        Raises:
            InvalidModelFile: the model file does not parse, is for another arm or is non-physical.
        """
        robot = self.load_robot() if robot is None else robot
        if self.model is None:
            return robot
        from ..identification.model import apply_model, load_model

        return apply_model(robot, load_model(self.model, robot))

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
        return plan_reference(self, robot)

    def _trajectory(self, robot: Robot, time_scale: float) -> Trajectory:
        """The reference with defaulted velocity and acceleration slowed by ``time_scale``."""
        return build_trajectory(self, robot, time_scale)

    def build_controller(self, robot: Robot, reference: Trajectory, delay_ticks: int = 0) -> Controller:
        """The controller with default gains, overridden by :attr:`gains`.

        A law that predicts over its own tick (``vs-implicit``) is also told the control period and
        the computation delay of its own loop (``delay_ticks``): facts of the controller's
        hardware, not of the plant it does not know.
        """
        return build_controller(self, robot, reference, delay_ticks)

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
        return coverage_findings(self, controller, reference, friction)

    def tolerance(self, controller: Controller, reference: Trajectory) -> tuple[np.ndarray | None, list[str]]:
        """The tracking tolerance the gains promise per joint, and the joints where it is a large part of the move.

        See :func:`scara_pin.tuning.tracking_tolerance`; a joint whose tolerance exceeds
        :data:`scara_pin.tuning.TOLERANCE_SHARE` of its move is reported.
        """
        return tolerance(self, controller, reference)

    def build(self, robot: Robot | None = None) -> Simulation:
        """The configured simulation (nothing has run yet).

        Args:
            robot: the model :meth:`load_robot` gives, loaded already (a study reuses one across
                the runs of a task instead of parsing the URDF again); by default it is loaded.
        """
        return build_simulation(self, robot)

    def build_loop(self, driver=None, robot: Robot | None = None, **options) -> ControlLoop:
        """The scenario's controller and reference in a :class:`~scara_pin.loop.ControlLoop` (not run yet).

        Args:
            driver: the arm; default: the scenario's plant behind a
                :class:`~scara_pin.loop.SimulatedDriver` in lockstep (``realtime=True`` among
                ``options`` steps it by the wall clock and paces the loop by the clock).
            robot: the model, loaded already (default: loaded).
            options: for :class:`~scara_pin.loop.ControlLoop` (guards, safe_state, estimator ...).
        """
        return build_loop(self, driver, robot, **options)

    def as_dict(self) -> dict[str, Any]:
        """Plain data (lists, numbers, strings) that :func:`scenario_from_dict` reads back."""
        out = dataclasses.asdict(self)
        locked = self.locked_joints
        out["locked_joints"] = None if locked is None else dict(locked) if isinstance(locked, Mapping) else list(locked)
        out["unlocked_joints"] = list(self.unlocked_joints)
        out["plant"] = listed(dict(self.plant))
        out["gains"] = {k: (np.asarray(v).tolist() if not isinstance(v, bool) else v) for k, v in self.gains.items()}
        tool_path = out["reference"].pop("tool_path")
        out["reference"] = {k: (np.asarray(v).tolist() if v is not None else None) for k, v in out["reference"].items()}
        out["reference"]["kind"] = self.reference.kind
        out["reference"]["tool_path"] = (
            None
            if tool_path is None
            else [
                {key: listed(value) for key, value in zip(TOOL_POSE_KEYS, pose, strict=True) if value is not None}
                for pose in self.reference.tool_path or ()
            ]
        )
        return out
