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
from .effects import ActuatorLag, ComputationDelay, Encoder, JointFriction
from .rigid_body import Integrator, RigidBodyPlant

__all__ = ["PLANT_PRESETS", "REALISTIC_SCARA", "Plant", "PlantSpec", "plant_preset", "realistic_rule"]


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
        if not (is_real_number(self.mass_scale) and math.isfinite(self.mass_scale) and self.mass_scale > 0):
            raise InvalidArgument(f"plant mass_scale must be a finite number > 0, got {self.mass_scale!r}")
        if isinstance(self.delay_ticks, bool) or not isinstance(self.delay_ticks, int) or self.delay_ticks < 0:
            raise InvalidArgument(f"plant delay_ticks must be a whole number >= 0, got {self.delay_ticks!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int):
            raise InvalidArgument(f"plant seed must be an integer, got {self.seed!r}")
        if isinstance(self.friction, str) and self.friction != "urdf":
            raise InvalidArgument(f'plant friction must be a table or "urdf", got {self.friction!r}')
        if self.payload is not None and (not isinstance(self.payload, Mapping) or "mass" not in self.payload):
            raise InvalidArgument(f"plant payload must be a table with a mass, got {self.payload!r}")
        if self.sensor_noise is not None and self.encoder_counts is None:
            raise InvalidArgument("plant sensor_noise needs encoder_counts (the encoder that is noisy)")
        if self.velocity_estimator is not None:
            _estimator_choice(self.velocity_estimator)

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
            body = body.with_armature(self.armature)
        return body

    def build(self, robot: Robot, *, integrator: Integrator | str = Integrator.RK4) -> Plant:
        """The plant for ``robot`` (the controller's nominal model)."""
        body = self.rigid_body(robot)
        friction = None
        if self.friction == "urdf":
            friction = JointFriction.from_urdf(body)
        elif isinstance(self.friction, Mapping):
            allowed = {"viscous", "coulomb", "static", "stribeck_velocity", "coupled"}
            unknown = sorted(set(self.friction) - allowed)
            if unknown:
                raise InvalidArgument(f"unknown plant friction keys {unknown}; allowed: {sorted(allowed)}")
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


class Plant:
    """The rigid body and its effects, stepped one control period at a time.

    Args:
        robot: the plant's rigid body.
        integrator: the rigid-body integrator.
        friction, actuator, encoder, delay: the effects; ``None`` is off.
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
        return out

    def _effects_on(self) -> tuple:
        return (
            self.friction is not None and (self.friction.coupled,),
            self.actuator is not None,
            self.encoder is not None,
            None if self.delay_line is None else self.delay_line.ticks,
        )

    def reset(self, q: np.ndarray) -> None:
        """Forget the effects' state (lagged torque, velocity estimate, noise, delay line)."""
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
        for _ in range(substeps):
            applied = torque if self.actuator is None else self.actuator.step(torque, decay, mean)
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
            f"plant velocity_estimator must be one of {', '.join(ESTIMATORS)} or a table with such a name, "
            f"got {choice!r}"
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
    """
    return _realistic_spec(robot.effort_limit, 1e-3)


PLANT_PRESETS = {"ideal": _ideal, "realistic": _realistic}
"""Plant presets by name: ``ideal`` (the controller's rigid body, measured exactly) and
``realistic`` (:data:`REALISTIC_SCARA` for the paper's arm, :func:`realistic_rule` for others)."""
