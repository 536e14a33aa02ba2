"""A scenario: everything that defines a run (robot, reference, controller, plant, periods).

:class:`Scenario` is what the CLI's options and the TOML scenario files fill in;
:meth:`Scenario.build` turns it into a :class:`~scara_pin.simulation.Simulation` that can be
inspected before it runs. Whatever a scenario leaves out takes a documented default:

* robot ``scara``: the paper's case (reference (24), gains (23), 0.5 s hold);
* any other arm: :func:`default_reference` and the rules of :mod:`scara_pin.tuning`.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from . import paper
from .controllers import CONTROLLERS, Controller
from .errors import InvalidScenario, ScaraPinError
from .robot import JointKind, Robot, load_robot
from .simulation import Integrator, Simulation
from .trajectories import LSPB, Piecewise, Quintic, Trajectory
from .tuning import default_gains, is_paper_scara

__all__ = [
    "ReferenceSpec",
    "Scenario",
    "default_reference",
    "load_scenario",
    "scenario_from_dict",
    "shipped_scenarios",
]

TRAJECTORY_KINDS = {"lspb": LSPB, "quintic": Quintic}

GAIN_NAMES = {
    "vs": ("k1", "k2", "switching_gain", "boundary_layer", "gravity_compensation"),
    "vs-eq": ("k1", "k2", "switching_gain", "boundary_layer"),
    "pd": ("kp", "kd"),
    "pdg": ("kp", "kd"),
    "pid": ("kp", "ki", "kd"),
    "ct": ("kp", "kd"),
}

DEFAULT_SPEED_FRACTION = 0.25
"""Default cruise velocity as a fraction of each joint's URDF velocity limit."""

DEFAULT_ACCELERATION_RATE = 0.5
"""Default acceleration as velocity limit times this rate [1/s]: the cruise speed in half a second."""

DEFAULT_TRAVEL_FRACTION = 0.25
"""Default travel of each joint as a fraction of its range (at most 2 pi)."""


@dataclasses.dataclass(frozen=True)
class ReferenceSpec:
    """The desired motion; ``None`` fields take the robot's defaults.

    Attributes:
        kind: ``"lspb"`` or ``"quintic"``.
        start: start joint coordinates [rad or m].
        goal: goal joint coordinates; or give ``waypoints`` instead.
        waypoints: points visited in turn after ``start``, each a full joint vector.
        max_velocity: scalar or per joint [rad/s or m/s].
        acceleration: scalar or per joint [rad/s^2 or m/s^2].
    """

    kind: str = "lspb"
    start: tuple[float, ...] | None = None
    goal: tuple[float, ...] | None = None
    waypoints: tuple[tuple[float, ...], ...] | None = None
    max_velocity: Any = None
    acceleration: Any = None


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

    def __post_init__(self) -> None:
        if self.controller not in CONTROLLERS:
            raise InvalidScenario(f"unknown controller '{self.controller}'; known: {', '.join(CONTROLLERS)}")
        unknown = sorted(set(self.gains) - set(GAIN_NAMES[self.controller]))
        if unknown:
            raise InvalidScenario(
                f"gains {unknown} do not apply to controller '{self.controller}'; "
                f"its gains are {list(GAIN_NAMES[self.controller])}"
            )
        if self.reference.kind not in TRAJECTORY_KINDS:
            raise InvalidScenario(
                f"unknown reference kind '{self.reference.kind}'; known: {', '.join(TRAJECTORY_KINDS)}"
            )
        for name in ("hold", "control_period", "mass_scale"):
            value = getattr(self, name)
            ok = (
                isinstance(value, (int, float))
                and math.isfinite(value)
                and (value >= 0 if name == "hold" else value > 0)
            )
            if not ok:
                raise InvalidScenario(
                    f"{name} must be a finite number {'>= 0' if name == 'hold' else '> 0'}, got {value!r}"
                )
        if self.duration is not None and not (
            isinstance(self.duration, (int, float)) and math.isfinite(self.duration) and self.duration > 0
        ):
            raise InvalidScenario(f"duration must be a finite number > 0 [s], got {self.duration!r}")
        if not (isinstance(self.plant_substeps, int) and self.plant_substeps >= 1):
            raise InvalidScenario(f"plant_substeps must be an integer >= 1, got {self.plant_substeps!r}")
        if self.integrator not in [i.value for i in Integrator]:
            raise InvalidScenario(f"unknown integrator '{self.integrator}'; known: {[i.value for i in Integrator]}")

    def load_robot(self) -> Robot:
        """The controller's (nominal) robot model."""
        return load_robot(self.robot, locked_joints=self.locked_joints)

    def trajectory(self, robot: Robot) -> Trajectory:
        """The reference trajectory, with defaults filled in for ``robot``."""
        spec = self.reference
        if is_paper_scara(robot) and spec.start is None and spec.goal is None and spec.waypoints is None:
            defaults = paper.PAPER_REFERENCE
        else:
            defaults = default_reference(robot)
        start = spec.start if spec.start is not None else defaults["start"]
        if spec.waypoints is not None:
            if spec.goal is not None:
                raise InvalidScenario("give either reference.goal or reference.waypoints, not both")
            points = [start, *spec.waypoints]
        else:
            points = [start, spec.goal if spec.goal is not None else defaults["goal"]]
        max_velocity = spec.max_velocity if spec.max_velocity is not None else defaults["max_velocity"]
        acceleration = spec.acceleration if spec.acceleration is not None else defaults["acceleration"]
        kind = TRAJECTORY_KINDS[spec.kind]
        segments = [kind(a, b, max_velocity, acceleration, robot=robot) for a, b in itertools.pairwise(points)]
        if len(segments) == 1:
            return segments[0]
        return Piecewise(segments)

    def build_controller(self, robot: Robot, reference: Trajectory) -> Controller:
        """The controller with default gains, overridden by :attr:`gains`."""
        gains = default_gains(self.controller, robot, reference, self.control_period)
        if self.controller == "vs":
            gains["gravity_compensation"] = True
        gains.update(self.gains)
        return CONTROLLERS[self.controller](robot, **gains)

    def build(self) -> Simulation:
        """The configured simulation (nothing has run yet)."""
        robot = self.load_robot()
        robot.check_complete()  # missing limits or masses are reported before any default is derived
        reference = self.trajectory(robot)
        controller = self.build_controller(robot, reference)
        plant = robot if self.mass_scale == 1.0 else robot.with_mass_scale(self.mass_scale)
        return Simulation(
            plant,
            controller,
            reference,
            duration=reference.duration + self.hold if self.duration is None else self.duration,
            control_period=self.control_period,
            plant_substeps=self.plant_substeps,
            integrator=self.integrator,
            metadata={"scenario": self.as_dict()},
        )

    def as_dict(self) -> dict[str, Any]:
        """Plain data (lists, numbers, strings) that :func:`scenario_from_dict` reads back."""
        out = dataclasses.asdict(self)
        locked = self.locked_joints
        out["locked_joints"] = None if locked is None else dict(locked) if isinstance(locked, Mapping) else list(locked)
        out["gains"] = {k: (np.asarray(v).tolist() if not isinstance(v, bool) else v) for k, v in self.gains.items()}
        out["reference"] = {k: (np.asarray(v).tolist() if v is not None else None) for k, v in out["reference"].items()}
        out["reference"]["kind"] = self.reference.kind
        return out


def default_reference(robot: Robot) -> dict[str, Any]:
    """A safe point-to-point move derived from the URDF's limits.

    Start at the middle of each joint's range (zero for continuous joints); move each joint by
    :data:`DEFAULT_TRAVEL_FRACTION` of its range (at most 2 pi), alternating direction from
    joint to joint; cruise at :data:`DEFAULT_SPEED_FRACTION` of the velocity limit and
    accelerate at :data:`DEFAULT_ACCELERATION_RATE` times it.
    """
    lower, upper = np.asarray(robot.position_lower), np.asarray(robot.position_upper)
    continuous = np.array([k is JointKind.CONTINUOUS for k in robot.joint_kinds])
    start = np.where(continuous, 0.0, 0.5 * (np.where(continuous, 0.0, lower) + np.where(continuous, 0.0, upper)))
    span = np.where(continuous, 2 * np.pi, np.minimum(upper - lower, 2 * np.pi))
    direction = np.where(np.arange(robot.nv) % 2 == 0, 1.0, -1.0)
    goal = start + direction * DEFAULT_TRAVEL_FRACTION * span
    velocity = np.asarray(robot.velocity_limit)
    return {
        "start": start.tolist(),
        "goal": goal.tolist(),
        "max_velocity": (DEFAULT_SPEED_FRACTION * velocity).tolist(),
        "acceleration": (DEFAULT_ACCELERATION_RATE * velocity).tolist(),
    }


def scenario_from_dict(data: Mapping[str, Any], *, origin: str = "scenario") -> Scenario:
    """A :class:`Scenario` from plain data (a parsed TOML file), checking every key.

    Raises:
        InvalidScenario: unknown keys, wrong types; the message names ``origin`` and the key.
    """
    fields = {f.name for f in dataclasses.fields(Scenario)}
    unknown = sorted(set(data) - fields)
    if unknown:
        raise InvalidScenario(f"{origin}: unknown keys {unknown}; allowed: {sorted(fields)}")
    values = dict(data)
    for key in ("robot", "controller", "integrator"):
        if key in values and not isinstance(values[key], str):
            raise InvalidScenario(f"{origin}: {key} must be a string, got {values[key]!r}")
    reference = values.pop("reference", {})
    if not isinstance(reference, Mapping):
        raise InvalidScenario(f"{origin}: [reference] must be a table")
    ref_fields = {f.name for f in dataclasses.fields(ReferenceSpec)}
    unknown = sorted(set(reference) - ref_fields)
    if unknown:
        raise InvalidScenario(f"{origin}: unknown keys {unknown} in [reference]; allowed: {sorted(ref_fields)}")

    def vector(value):
        return None if value is None else tuple(float(x) for x in value)

    try:
        spec = ReferenceSpec(
            kind=str(reference.get("kind", "lspb")),
            start=vector(reference.get("start")),
            goal=vector(reference.get("goal")),
            waypoints=None if reference.get("waypoints") is None else tuple(vector(p) for p in reference["waypoints"]),
            max_velocity=reference.get("max_velocity"),
            acceleration=reference.get("acceleration"),
        )
        locked = values.pop("locked_joints", None)
        if locked is not None and not isinstance(locked, Mapping):
            locked = tuple(str(name) for name in locked)
        gains = values.pop("gains", {})
        if not isinstance(gains, Mapping):
            raise InvalidScenario(f"{origin}: [gains] must be a table")
        return Scenario(reference=spec, locked_joints=locked, gains=dict(gains), **values)
    except (TypeError, ValueError) as exc:
        if isinstance(exc, ScaraPinError):
            raise InvalidScenario(f"{origin}: {exc}") from None
        raise InvalidScenario(f"{origin}: {exc}") from None


SHIPPED_SCENARIOS = Path(__file__).resolve().parent / "scenarios"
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
    except tomllib.TOMLDecodeError as exc:
        raise InvalidScenario(f"{path}: not valid TOML: {exc}") from None
    robot = data.get("robot")
    if isinstance(robot, str) and robot.endswith(".urdf") and not Path(robot).is_absolute():
        data["robot"] = str((path.parent / robot).resolve())
    return scenario_from_dict(data, origin=str(path))
