"""A plant: the rigid body plus the effects the controller does not know of.

:class:`PlantSpec` says what the plant is (plain data, a scenario's ``[plant]`` table);
:meth:`PlantSpec.build` turns it into a :class:`Plant` for one robot. The rigid-body part may
differ from the controller's model (mass scale, per-link scales, payload, armature); the effects
(friction, actuator lag, sensing, delay) live only here. An ideal spec builds a plant whose loop
is the rigid body alone.

Per control tick the simulation calls :meth:`Plant.measure` (what the controller sees),
:meth:`Plant.delay` (the torque that acts now) and :meth:`Plant.advance` (one control period of
``substeps`` plant steps: actuator lag, rigid-body step, friction projection).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..errors import InvalidArgument
from ..estimation import ESTIMATORS, estimator_for
from ..robot import Robot, is_real_number
from ..robot.variants import checked_mass_scale
from .effects import ActuatorLag, ComputationDelay, Encoder, JointFriction, ViscousFlow
from .rigid_body import Integrator, RigidBodyPlant

__all__ = [
    "FRICTION_KEYS",
    "PLANT_PRESETS",
    "PRESET_FIELDS",
    "REALISTIC_SCARA",
    "Plant",
    "PlantSpec",
    "check_plant_field",
    "plant_preset",
    "realistic_rule",
]


@dataclasses.dataclass(frozen=True)
class PlantSpec:
    """What the simulated plant is beyond the controller's model. Every field off by default.

    Attributes:
        mass_scale: all masses and inertias times this.
        link_mass_scales: per body of the URDF (Pinocchio's joint order), on top of ``mass_scale``.
        link_inertia_scales: the same for rotational inertias (default: the mass scales).
        payload: ``{"mass": kg, "center": [m] x3, "inertia": [kg m^2] x3}`` at the tool frame.
        armature: rotor inertia per joint added to H's diagonal [kg m^2 or kg].
        friction: ``{"viscous", "coulomb", "static", "stribeck_velocity"}`` per joint; ``"urdf"``
            takes ``<dynamics damping friction>``; ``None`` for none.
        actuator_lag: first-order torque lag time constant per joint [s].
        encoder_counts: counts per revolution (per metre for prismatic joints); ``None``: exact.
        sensor_noise: position noise standard deviation [rad or m].
        velocity_cutoff: low-pass cutoff of the velocity estimate [Hz]; ``None``: exact velocity
            when the encoder is exact, raw difference otherwise.
        velocity_estimator: how the velocity is estimated from the encoder's positions: a name of
            :data:`~scara_pin.estimation.ESTIMATORS` or a table ``{"name": ..., parameter: value}``;
            ``None``: the difference low-passed at ``velocity_cutoff`` (which only that one reads).
        delay_ticks: whole control ticks between measuring and the torque acting.
        seed: the sensor noise seed.
    """

    mass_scale: float = 1.0
    link_mass_scales: tuple[float, ...] | None = None
    link_inertia_scales: tuple[float, ...] | None = None
    payload: Mapping[str, Any] | None = None
    armature: Any = None
    friction: Mapping[str, Any] | str | None = None
    actuator_lag: Any = None
    encoder_counts: Any = None
    sensor_noise: Any = None
    velocity_cutoff: float | None = None
    velocity_estimator: str | Mapping[str, Any] | None = None
    delay_ticks: int = 0
    seed: int = 0

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            try:
                check_plant_field(field.name, getattr(self, field.name))
            except InvalidArgument as exc:
                raise InvalidArgument(f"plant {exc}") from None
        for needs_encoder in ("sensor_noise", "velocity_cutoff"):
            if getattr(self, needs_encoder) is not None and self.encoder_counts is None:
                raise InvalidArgument(f"plant {needs_encoder} needs encoder_counts (it acts on the encoder's readings)")

    @property
    def ideal(self) -> bool:
        """True when the plant is the controller's rigid body, exactly measured."""
        return self == PlantSpec()

    def with_changes(self, **changes) -> PlantSpec:
        """A copy with ``changes`` (checked)."""
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        """Plain data (for saving with a result and for the scenario reader)."""
        out = dataclasses.asdict(self)
        for key, value in out.items():
            if isinstance(value, np.ndarray):
                out[key] = value.tolist()
            elif isinstance(value, tuple):
                out[key] = list(value)
        return out

    def rigid_body(self, robot: Robot) -> Robot:
        """The plant's rigid body: ``robot`` with masses, payload and armature as specified."""
        body = robot if self.mass_scale == 1.0 else robot.with_mass_scale(self.mass_scale)
        if self.link_mass_scales is not None or self.link_inertia_scales is not None:
            ones = (1.0,) * body.body_count
            masses = self.link_mass_scales if self.link_mass_scales is not None else ones
            body = body.with_link_scales(masses, self.link_inertia_scales)
        if self.payload is not None:
            payload = dict(self.payload)
            body = body.with_payload(
                payload.pop("mass"), payload.pop("center", (0.0, 0.0, 0.0)), payload.pop("inertia", (0.0, 0.0, 0.0))
            )
            if payload:
                raise InvalidArgument(f"unknown plant payload keys {sorted(payload)}; allowed: mass, center, inertia")
        if self.armature is not None:
            if _is_sequence(self.armature) and len(self.armature) != body.nv:
                count = body.nv
                raise InvalidArgument(f"plant armature must be a number or {count} numbers, got {list(self.armature)}")
            body = body.with_armature(self.armature)
        return body

    def build(self, robot: Robot, *, integrator: Integrator | str = Integrator.RK4) -> Plant:
        """The plant for ``robot`` (the controller's nominal model)."""
        body = self.rigid_body(robot)
        friction = None
        if self.friction == "urdf":
            friction = JointFriction.from_urdf(body)
        elif isinstance(self.friction, Mapping):
            friction = JointFriction(body, **self.friction)
        if friction is not None and not friction.active:
            friction = None
        lag = None if self.actuator_lag is None else ActuatorLag(body, self.actuator_lag)
        if self.velocity_estimator is not None and self.encoder_counts is None:
            raise InvalidArgument("plant velocity_estimator needs encoder_counts (the encoder it reads)")
        encoder = None
        if self.encoder_counts is not None:
            noise = 0.0 if self.sensor_noise is None else self.sensor_noise
            if self.velocity_estimator is None:
                cutoff, estimator = self.velocity_cutoff, None
            else:
                name, parameters = _estimator_choice(self.velocity_estimator)
                if name == "difference":
                    parameters.setdefault("cutoff", self.velocity_cutoff)
                cutoff, estimator = None, estimator_for(body, name, **parameters)
            encoder = Encoder(
                body,
                counts=self.encoder_counts,
                noise=noise,
                velocity_cutoff=cutoff,
                seed=self.seed,
                velocity_estimator=estimator,
            )
        delay = ComputationDelay(self.delay_ticks, body.nv) if self.delay_ticks else None
        return Plant(body, integrator=integrator, friction=friction, actuator=lag, encoder=encoder, delay=delay)


def _is_sequence(value) -> bool:
    return isinstance(value, (list, tuple, np.ndarray))


def _check_numbers(key: str, value, *, minimum: float, strict: bool, scalar: bool = True, unit: str = "") -> None:
    """``value`` is a finite number (if ``scalar``) or a non-empty list of them, each >= (``strict``: >) ``minimum``."""
    relation = ">" if strict else ">="
    what = ("a number or a list of numbers" if scalar else "a list of numbers") + f" {relation} {minimum:g}"
    units = f" [{unit}]" if unit else ""
    items = [value] if scalar and is_real_number(value) else list(value) if _is_sequence(value) else None
    if not items or not all(is_real_number(x) for x in items):
        raise InvalidArgument(f"{key} must be {what}{units}, got {value!r}")
    if not all(math.isfinite(x) and (x > minimum if strict else x >= minimum) for x in items):
        raise InvalidArgument(f"{key} must be {what}{units}, each finite, got {value!r}")


def _check_whole(key: str, value) -> None:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < 0:
        raise InvalidArgument(f"{key} must be a whole number >= 0, got {value!r}")


def _check_payload(value) -> None:
    if not isinstance(value, Mapping) or "mass" not in value:
        raise InvalidArgument(f"payload must be a table with a mass [kg] (optionally center, inertia), got {value!r}")
    unknown = sorted(set(value) - {"mass", "center", "inertia"})
    if unknown:
        raise InvalidArgument(f"unknown payload keys {unknown}; allowed: mass, center, inertia")
    mass = value["mass"]
    if not (is_real_number(mass) and math.isfinite(mass) and mass >= 0):
        raise InvalidArgument(f"payload.mass must be a finite number >= 0 [kg], got {mass!r}")
    for key, minimum, unit in (("center", -math.inf, "m"), ("inertia", 0.0, "kg m^2")):
        if key in value:
            item = value[key]
            if not (_is_sequence(item) and len(item) == 3 and all(is_real_number(x) for x in item)):
                raise InvalidArgument(f"payload.{key} must be a list of 3 numbers [{unit}], got {item!r}")
            if not all(math.isfinite(x) and x >= minimum for x in item):
                relation = "finite" if minimum == -math.inf else "finite and >= 0"
                raise InvalidArgument(f"payload.{key} must be 3 {relation} numbers [{unit}], got {item!r}")


FRICTION_KEYS = ("viscous", "coulomb", "static", "stribeck_velocity", "coupled")
"""The keys of a friction table (see :class:`~scara_pin.plant.effects.JointFriction`)."""


def _check_friction(value) -> None:
    if isinstance(value, str):
        if value != "urdf":
            raise InvalidArgument(f'friction must be a table or "urdf", got {value!r}')
        return
    if not isinstance(value, Mapping):
        raise InvalidArgument(f'friction must be a table of {list(FRICTION_KEYS)} or "urdf", got {value!r}')
    unknown = sorted(set(value) - set(FRICTION_KEYS))
    if unknown:
        raise InvalidArgument(f"unknown friction keys {unknown}; allowed: {list(FRICTION_KEYS)}")
    for key, item in value.items():
        if key == "coupled":
            if not isinstance(item, (bool, np.bool_)):
                raise InvalidArgument(f"friction.coupled must be true or false, got {item!r}")
        else:
            strict = key == "stribeck_velocity"
            unit = "rad/s or m/s" if strict else "N m s/rad or N s/m" if key == "viscous" else "N m or N"
            _check_numbers(f"friction.{key}", item, minimum=0.0, strict=strict, unit=unit)


def check_plant_field(name: str, value) -> None:
    """Check one :class:`PlantSpec` field's value alone (cross-field rules are the spec's).

    Raises:
        InvalidArgument: an unknown field, or a value of the wrong type or range; the message
            starts with the field's name (``friction.coupled must be true or false, got 'no'``).
    """
    if name not in _FIELD_CHECKS:
        raise InvalidArgument(f"unknown plant field {name!r}; allowed: {sorted(_FIELD_CHECKS)}")
    if value is None and name not in ("mass_scale", "delay_ticks", "seed"):
        return
    _FIELD_CHECKS[name](value)


def _check_cutoff(value) -> None:
    if not (is_real_number(value) and math.isfinite(value) and value > 0):
        raise InvalidArgument(f"velocity_cutoff must be a finite number > 0 [Hz], got {value!r}")


def _mass_scale(value) -> None:
    if not (is_real_number(value) and math.isfinite(value) and value > 0):
        raise InvalidArgument(f"mass_scale must be a finite number > 0, got {value!r}")
    checked_mass_scale(value)  # and one a physical mass can be scaled by, said before the plant is built


_FIELD_CHECKS = {
    "mass_scale": _mass_scale,
    "link_mass_scales": lambda v: _check_numbers("link_mass_scales", v, minimum=0.0, strict=True, scalar=False),
    "link_inertia_scales": lambda v: _check_numbers("link_inertia_scales", v, minimum=0.0, strict=True, scalar=False),
    "payload": _check_payload,
    "armature": lambda v: _check_numbers("armature", v, minimum=0.0, strict=False, unit="kg m^2 or kg"),
    "friction": _check_friction,
    "actuator_lag": lambda v: _check_numbers("actuator_lag", v, minimum=0.0, strict=False, unit="s"),
    # At least one count per revolution (per metre): fewer measure nothing (1e-320 made the resolution inf, q NaN).
    "encoder_counts": lambda v: _check_numbers("encoder_counts", v, minimum=1.0, strict=False, unit="counts per rev"),
    "sensor_noise": lambda v: _check_numbers("sensor_noise", v, minimum=0.0, strict=False, unit="rad or m"),
    "velocity_cutoff": lambda v: _check_cutoff(v),
    "delay_ticks": lambda v: _check_whole("delay_ticks", v),
    "seed": lambda v: _check_whole("seed", v),
    "velocity_estimator": lambda v: _estimator_choice(v),
}


class Plant:
    """The rigid body and its effects, stepped one control period at a time.

    Args:
        robot: the plant's rigid body.
        integrator: the rigid-body integrator.
        friction: the joint friction; ``None`` is off.
        actuator: the actuator lag; ``None`` is off.
        encoder: the encoder; ``None`` is off.
        delay: the computation delay; ``None`` is off.
    """

    def __init__(
        self,
        robot: Robot,
        *,
        integrator: Integrator | str = Integrator.RK4,
        friction: JointFriction | None = None,
        actuator: ActuatorLag | None = None,
        encoder: Encoder | None = None,
        delay: ComputationDelay | None = None,
    ) -> None:
        self.robot = robot
        self.rigid_body = RigidBodyPlant(robot, integrator)
        self.batch: int | None = None
        self.friction = friction
        self.actuator = actuator
        self.encoder = encoder
        self.delay_line = delay
        self.ideal = friction is None and actuator is None and encoder is None and delay is None
        self._dry_impulse: np.ndarray | None = None  # the last plant step's dry-friction impulse

    @classmethod
    def stack(cls, plants: Sequence[Plant]) -> Plant:
        """One plant for a batch: the members' rigid bodies in lockstep, their effects as rows.

        The members must be one arm (masses, payloads and effect values may differ) with the same
        integrator and the same effects switched on.

        Raises:
            InvalidArgument: no plants, other arms, another integrator or other effects switched on.
        """
        plants = list(plants)
        if not plants:
            raise InvalidArgument("a batch needs at least one plant")
        first = plants[0]
        for index, plant in enumerate(plants):
            if plant.batch is not None:
                raise InvalidArgument(f"batch member {index} is a batch itself")
            if plant.rigid_body.integrator is not first.rigid_body.integrator:
                raise InvalidArgument(f"batch member {index} has another integrator than member 0")
            if plant._effects_on() != first._effects_on():
                raise InvalidArgument(
                    f"batch member {index} has effects {plant._effects_on()}, member 0 {first._effects_on()}: "
                    "a batch's plants must switch on the same effects"
                )
        out = cls.__new__(cls)
        out.robot = first.robot
        out.rigid_body = RigidBodyPlant([plant.robot for plant in plants], first.rigid_body.integrator)
        out.batch = len(plants)
        out.friction = None if first.friction is None else JointFriction.stack([p.friction for p in plants])  # type: ignore[misc]
        out.actuator = None if first.actuator is None else ActuatorLag.stack([p.actuator for p in plants])  # type: ignore[misc]
        out.encoder = None if first.encoder is None else Encoder.stack([p.encoder for p in plants])  # type: ignore[misc]
        out.delay_line = (
            None if first.delay_line is None else ComputationDelay(first.delay_line.ticks, (out.batch, first.robot.nv))
        )
        out.ideal = first.ideal
        out._dry_impulse = None
        return out

    def _effects_on(self) -> tuple:
        return (
            self.friction is not None and (self.friction.coupled,),
            self.actuator is not None,
            self.encoder is not None,
            None if self.delay_line is None else self.delay_line.ticks,
        )

    def reset(self, q: np.ndarray) -> None:
        """Forget the effects' state (lagged torque, velocity estimate, noise, delay line, dry-friction force)."""
        self._dry_impulse = None
        if self.actuator is not None:
            self.actuator.reset()
        if self.encoder is not None:
            self.encoder.reset(self.robot.coordinates(q))
        if self.delay_line is not None:
            self.delay_line.reset()

    def measure(self, q: np.ndarray, v: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
        """What the controller receives for the true state ``(q, v)``."""
        if self.encoder is None:
            return q, v
        position, velocity = self.encoder.measure(self.robot.coordinates(q), period)
        return self.robot.configuration(position), velocity

    def delay(self, torque: np.ndarray) -> np.ndarray:
        """The torque that acts this tick (the one computed ``delay_ticks`` ago)."""
        return torque if self.delay_line is None else self.delay_line.push(torque)

    def advance(self, q: np.ndarray, v: np.ndarray, torque: np.ndarray, period: float, substeps: int):
        """``(q, v)`` one control period on, the command ``torque`` held; plant steps of ``period / substeps``."""
        h = period / substeps
        step = self.rigid_body.step
        if self.actuator is not None:
            decay, mean = self.actuator.coefficients(h)
        friction = self.friction
        staged = friction is not None and self.rigid_body.integrator is Integrator.RK4
        for _ in range(substeps):
            applied = torque if self.actuator is None else self.actuator.step(torque, decay, mean)
            if staged:  # friction inside the RK4 stages: the viscous flow, the last step's dry force
                assert friction is not None
                flow = ViscousFlow(self.rigid_body.dynamics.mass_matrix(q), friction.viscous, h)
                guess = self._dry_impulse if self._dry_impulse is not None else np.zeros_like(v)
                q_next, v_staged = self.rigid_body.step_damped(q, v, applied - guess / h, h, friction.viscous, flow)
                v_next, self._dry_impulse = friction.dry_step(v_staged + flow.push(guess), flow, h, v)
                q, v = self.rigid_body.integrate(q_next, flow.position_share(v_next - v_staged), 1.0), v_next
                continue
            q_next, v_free = step(q, v, applied, h)
            if self.friction is not None:
                v_next = self.friction.project(self.rigid_body.dynamics.mass_matrix(q_next), v_free, h, v)
                # The friction impulse as a constant force over the step: positions move h/2 of it.
                q_next = self.rigid_body.integrate(q_next, v_next - v_free, 0.5 * h)
                v_free = v_next
            q, v = q_next, v_free
        return q, v


def _estimator_choice(choice) -> tuple[str, dict[str, Any]]:
    """``(name, parameters)`` of a plant's ``velocity_estimator`` (a name or a table with one)."""
    if isinstance(choice, Mapping):
        parameters = dict(choice)
        name = parameters.pop("name", None)
    else:
        name, parameters = choice, {}
    if not isinstance(name, str) or name not in ESTIMATORS:
        raise InvalidArgument(
            f"velocity_estimator must be one of {', '.join(ESTIMATORS)} or a table with such a name, got {choice!r}"
        )
    return name, parameters


def plant_preset(name: str, robot: Robot) -> PlantSpec:
    """The plant preset ``name`` (:data:`PLANT_PRESETS`) for ``robot``.

    Raises:
        InvalidArgument: unknown preset (the message lists them).
    """
    try:
        make = PLANT_PRESETS[name]
    except KeyError:
        raise InvalidArgument(f"unknown plant preset {name!r}; known: {', '.join(PLANT_PRESETS)}") from None
    return make(robot)


def _ideal(robot: Robot) -> PlantSpec:
    return PlantSpec()


def _realistic(robot: Robot) -> PlantSpec:
    """The realistic plant: the paper's SCARA with documented numbers, any other arm by a rule.

    See :data:`REALISTIC_SCARA` and :func:`realistic_rule`.
    """
    from ..tuning import is_paper_scara

    if is_paper_scara(robot):
        return REALISTIC_SCARA
    return realistic_rule(robot)


def _realistic_spec(effort, actuator_lag) -> PlantSpec:
    """The realistic rule for joints of these effort limits [N m or N] and this torque lag [s]."""
    effort = np.asarray(effort, dtype=float)
    return PlantSpec(
        actuator_lag=actuator_lag,
        # Assumed (the paper gives none): dry friction 3 % of each joint's effort limit, breakaway
        # 1.5 x that, Stribeck velocity 0.05 rad/s, viscous 2 % of the limit per rad/s.
        friction={
            "coulomb": tuple((0.03 * effort).tolist()),
            "static": tuple((0.045 * effort).tolist()),
            "stribeck_velocity": 0.05,
            "viscous": tuple((0.02 * effort).tolist()),
        },
        # Assumed: a 2000-line encoder read in quadrature (8000 counts) behind a 50:1 reduction.
        encoder_counts=8000 * 50,
        # Assumed: the drive's velocity is the difference of positions, low-passed at 100 Hz.
        velocity_cutoff=100.0,
        # Assumed: one tick between reading the encoders and the torque acting (XOberon's cycle).
        delay_ticks=1,
        # The paper: "the physical parameters are not exact"; assumed 10 % heavier than the tables.
        mass_scale=1.1,
    )


# Table A2's effort limits of joints 1-2, and Table A3's electrical time constants of their motors
# (bls72, bls55); every other number is the rule's, assumed as said in _realistic_spec.
REALISTIC_SCARA = _realistic_spec((333.0, 157.0), (1.1e-3, 1.4e-3))
"""The paper's SCARA as its experiment met it; every number's source is in the comments."""


def realistic_rule(robot: Robot) -> PlantSpec:
    """A realistic plant for any arm, by the same rule as :data:`REALISTIC_SCARA` where it can.

    Dry friction 3 % and breakaway 4.5 % of each effort limit, viscous 2 % of the limit per unit
    velocity, Stribeck velocity 0.05; a 1 ms torque lag; 400 000 counts per revolution (per
    metre); velocity low-passed at 100 Hz; one tick of delay; masses 10 % above the model's.
    The effort limits are the working ones (:meth:`~scara_pin.Robot.working_limits`): a
    placeholder limit of 1e9 N m would otherwise put 4.5e7 N m of friction on the joint. The
    sliding-mode gain rules cover the same friction (:func:`scara_pin.tuning.friction_allowance`).
    """
    return _realistic_spec(robot.working_limits().effort, 1e-3)


PRESET_FIELDS = {
    "ideal": frozenset(),
    "realistic": frozenset(
        {"mass_scale", "friction", "actuator_lag", "encoder_counts", "velocity_cutoff", "delay_ticks"}
    ),
}
"""The fields each preset sets, on any arm: what a ``[plant]`` table is checked against before a
robot is loaded (a test compares it with the presets on several arms)."""

PLANT_PRESETS = {"ideal": _ideal, "realistic": _realistic}
"""Plant presets by name: ``ideal`` (the controller's rigid body, measured exactly) and
``realistic`` (:data:`REALISTIC_SCARA` for the paper's arm, :func:`realistic_rule` for others)."""
