"""What a model variant changes: scaled URDF bodies, and edits of the reduced model (payload, armature, inertials ...).

A :class:`Robot` is its URDF's bodies (Pinocchio's full model), the joints locked, then a list of
edits applied in order to the reduced model the dynamics see. A mass or link scale scales the
URDF's bodies and keeps the edits, so variants compose in any order: a payload is a load, not a
link, and keeps its mass under a mass scale; armature is a rotor, not a link, and stays; a body
set with :meth:`Robot.with_inertials` is scaled as the URDF body its joint moves; the model's
friction (:meth:`Robot.with_friction`) is a joint's, not a link's, and stays.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np
import pinocchio as pin

from ..errors import InvalidArgument, UnknownJoint
from .friction import Friction
from .values import is_real_number

__all__ = ["BodyInertial"]


class BodyInertial(NamedTuple):
    """One body as the dynamics see it: what :meth:`Robot.inertials` reads and :meth:`Robot.with_inertials` sets.

    Attributes:
        mass: [kg], >= 0.
        center: centre of mass in the frame of the joint that moves the body [m], shape (3,).
        inertia: rotational inertia about the centre of mass, along that frame's axes [kg m^2], 3 x 3.
    """

    mass: float
    center: np.ndarray
    inertia: np.ndarray


class Edit(Protocol):
    """A change made on the reduced model, kept through later rebuilds from the URDF."""

    def apply(self, model: pin.Model) -> None:
        """Change ``model`` (the reduced model) in place."""

    def scaled(self, mass_factors: Mapping[str, float], inertia_factors: Mapping[str, float]) -> Edit:
        """This edit after the URDF body of each joint (by name) was scaled by these factors."""


@dataclass(frozen=True)
class Payload:
    """A load at the tool frame (:func:`tool_frame_index`): mass [kg], centre [m], inertia about it [kg m^2].

    ``moments``: principal moments along the tool frame's axes (3,), or the full 3 x 3 inertia.
    """

    mass: float
    center: np.ndarray
    moments: np.ndarray

    def apply(self, model: pin.Model) -> None:
        """Add the load to the body of the tool frame's joint."""
        frame = model.frames[tool_frame_index(model)]
        inertia = np.diag(self.moments) if self.moments.ndim == 1 else self.moments
        load = frame.placement.act(pin.Inertia(self.mass, self.center, inertia))
        model.inertias[frame.parentJoint] = model.inertias[frame.parentJoint] + load

    def scaled(self, mass_factors: Mapping[str, float], inertia_factors: Mapping[str, float]) -> Payload:
        """The same load: a payload is not a link of the URDF."""
        return self


@dataclass(frozen=True)
class Armature:
    """Rotor inertia per joint [kg m^2 or kg], added to ``H``'s diagonal."""

    values: np.ndarray

    def apply(self, model: pin.Model) -> None:
        """Set the model's armature."""
        model.armature[:] = self.values

    def scaled(self, mass_factors: Mapping[str, float], inertia_factors: Mapping[str, float]) -> Armature:
        """The same armature: a rotor is not a link of the URDF."""
        return self


@dataclass(frozen=True)
class FrictionEdit:
    """The friction the model believes in (:class:`~scara_pin.robot.friction.Friction`); no Pinocchio field changes."""

    friction: Friction

    def apply(self, model: pin.Model) -> None:
        """Nothing on the Pinocchio model: the friction is read from the edit (:attr:`Robot.friction`)."""

    def scaled(self, mass_factors: Mapping[str, float], inertia_factors: Mapping[str, float]) -> FrictionEdit:
        """The same friction: it is a joint's, not a link's."""
        return self


@dataclass(frozen=True)
class Inertials:
    """Bodies replaced, by the name of the joint that moves each."""

    bodies: Mapping[str, BodyInertial]

    def apply(self, model: pin.Model) -> None:
        """Replace each named joint's body."""
        for joint, body in self.bodies.items():
            model.inertias[model.getJointId(joint)] = pin.Inertia(body.mass, body.center, body.inertia)

    def scaled(self, mass_factors: Mapping[str, float], inertia_factors: Mapping[str, float]) -> Inertials:
        """Each body scaled as the URDF body its joint moves (the centre of mass stays)."""
        return Inertials(
            {
                joint: BodyInertial(body.mass * mass_factors[joint], body.center, body.inertia * inertia_factors[joint])
                for joint, body in self.bodies.items()
            }
        )


def tool_frame_index(model: pin.Model) -> int:
    """The frame taken as the tool: the last frame attached to the last joint."""
    last_joint = model.njoints - 1
    return [i for i, frame in enumerate(model.frames) if frame.parentJoint == last_joint][-1]


def scaled_bodies(full_model: pin.Model, mass_scales: np.ndarray, inertia_scales: np.ndarray) -> pin.Model:
    """A copy of ``full_model`` whose body ``i`` (joint ``i + 1``) has its mass and rotational inertia scaled.

    Centres of mass stay where they are.
    """
    full = full_model.copy()
    for i in range(1, full.njoints):
        inertia = full.inertias[i]
        full.inertias[i] = pin.Inertia(
            inertia.mass * mass_scales[i - 1], inertia.lever, inertia.inertia * inertia_scales[i - 1]
        )
    return full


MASS_SCALE_RANGE = (1e-6, 1e6)
"""Scales of a body's mass and inertia a variant takes. A plant a million times lighter or heavier
than its model is no model error a law is sized for, and past it the physics leaves what a double
carries: at 1e300 the mass matrix overflows, at 1e-300 it is below the singularity test, and both
were reported as "nothing of mass moves with" the joint."""


def checked_mass_scale(scale) -> float:
    """``scale`` as a float, or InvalidArgument unless it is a finite number in :data:`MASS_SCALE_RANGE`."""
    low, high = MASS_SCALE_RANGE
    if not (is_real_number(scale) and math.isfinite(scale) and scale > 0):
        raise InvalidArgument(f"mass scale must be a finite number > 0, got {scale!r}")
    if not low <= scale <= high:
        raise InvalidArgument(
            f"mass scale {scale:g} is {'too large' if scale > high else 'too small'} for a physical mass: "
            f"it must be in [{low:g}, {high:g}] (times the URDF's masses and inertias)"
        )
    return float(scale)


def checked_link_scales(count: int, mass_scales, inertia_scales) -> tuple[np.ndarray, np.ndarray]:
    """Per-body mass and inertia factors (``count`` each, in :data:`MASS_SCALE_RANGE`); inertia defaults to mass."""
    low, high = MASS_SCALE_RANGE
    masses = np.asarray(mass_scales, dtype=float)
    inertias = masses if inertia_scales is None else np.asarray(inertia_scales, dtype=float)
    for label, values in (("mass_scales", masses), ("inertia_scales", inertias)):
        if values.shape != (count,) or not np.all(np.isfinite(values)) or np.any(values <= 0):
            raise InvalidArgument(f"{label} must be {count} finite numbers > 0 (one per body), got {values.tolist()}")
        if np.any((values < low) | (values > high)):
            raise InvalidArgument(
                f"{label} {values.tolist()} leave what a physical mass can be scaled by: each must be in "
                f"[{low:g}, {high:g}]"
            )
    return masses, inertias


def checked_payload(mass, center, inertia) -> Payload:
    """A :class:`Payload` (``inertia``: 3 principal moments or a 3 x 3 matrix), or InvalidArgument naming the fault."""
    center, moments = np.array(center, dtype=float), np.array(inertia, dtype=float)
    if not (is_real_number(mass) and math.isfinite(mass) and mass >= 0):
        raise InvalidArgument(f"payload mass must be a finite number >= 0 [kg], got {mass!r}")
    if moments.shape == (3, 3):
        if not (np.all(np.isfinite(moments)) and np.allclose(moments, moments.T, rtol=0, atol=1e-12)):
            raise InvalidArgument(f"payload inertia must be a finite symmetric 3 x 3 matrix, got {moments.tolist()}")
        if np.linalg.eigvalsh(moments).min() < -1e-12 * max(float(np.abs(moments).max()), 1e-300):
            raise InvalidArgument(f"payload inertia must be positive semi-definite, got {moments.tolist()}")
        if center.shape != (3,) or not np.all(np.isfinite(center)):
            raise InvalidArgument("payload center must be 3 finite numbers")
        return Payload(float(mass), center, moments)
    if center.shape != (3,) or moments.shape != (3,) or not np.all(np.isfinite(np.r_[center, moments])):
        raise InvalidArgument("payload center and inertia must be 3 finite numbers each")
    if np.any(moments < 0):
        raise InvalidArgument(f"payload inertia must be >= 0, got {moments.tolist()}")
    return Payload(float(mass), center, moments)


def checked_friction(friction, nv: int) -> FrictionEdit:
    """A :class:`FrictionEdit` of ``nv`` joints from a :class:`Friction` or any (viscous, coulomb, offset).

    Each term is a number (every joint) or ``nv`` numbers; viscous and Coulomb >= 0.
    """
    try:
        viscous, coulomb, offset = friction
    except (TypeError, ValueError):
        raise InvalidArgument(f"friction must be (viscous, coulomb, offset), got {friction!r}") from None
    values = []
    for label, value in (("viscous", viscous), ("coulomb", coulomb), ("offset", offset)):
        try:
            array = np.array(value, dtype=float) * np.ones(nv)
        except (TypeError, ValueError):
            raise InvalidArgument(f"friction {label} must be numbers, got {value!r}") from None
        if array.shape != (nv,) or not np.all(np.isfinite(array)):
            raise InvalidArgument(f"friction {label} must be {nv} finite numbers, got {np.asarray(value).tolist()}")
        if label != "offset" and np.any(array < 0):
            raise InvalidArgument(f"friction {label} must be >= 0 on every joint, got {array.tolist()}")
        array.flags.writeable = False
        values.append(array)
    return FrictionEdit(Friction(*values))


def checked_armature(armature, nv: int) -> Armature:
    """An :class:`Armature` of ``nv`` values (a number is taken for every joint), or InvalidArgument."""
    values = np.asarray(armature, dtype=float) * np.ones(nv)
    if values.shape != (nv,) or not np.all(np.isfinite(values)) or np.any(values < 0):
        raise InvalidArgument(f"armature must be {nv} finite numbers >= 0, got {np.asarray(armature).tolist()}")
    return Armature(values)


def checked_inertials(bodies: Mapping, joint_names: tuple[str, ...]) -> Inertials:
    """An :class:`Inertials` edit from ``{joint: (mass, center, inertia)}``, or an error naming the bad entry.

    Raises:
        UnknownJoint: a key is not a movable joint (the message lists them).
        InvalidArgument: a mass that is not a finite number >= 0, a centre that is not 3 finite
            numbers, an inertia that is not a finite symmetric positive semi-definite 3 x 3 matrix.
    """
    if not isinstance(bodies, Mapping):
        raise InvalidArgument(f"inertials must be a mapping {{joint: (mass, center, inertia)}}, got {bodies!r}")
    checked = {}
    for joint, body in bodies.items():
        if joint not in joint_names:
            raise UnknownJoint(f"unknown joint {joint!r} in inertials; joints are {list(joint_names)}")
        try:
            mass, center, inertia = body
        except (TypeError, ValueError):
            raise InvalidArgument(f"inertial of {joint!r} must be (mass, center, inertia), got {body!r}") from None
        if not (is_real_number(mass) and math.isfinite(mass) and mass >= 0):
            raise InvalidArgument(f"mass of {joint!r} must be a finite number >= 0 [kg], got {mass!r}")
        center = np.array(center, dtype=float)
        if center.shape != (3,) or not np.all(np.isfinite(center)):
            raise InvalidArgument(f"center of {joint!r} must be 3 finite numbers [m], got {center.tolist()}")
        inertia = np.array(inertia, dtype=float)
        if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
            raise InvalidArgument(
                f"inertia of {joint!r} must be a finite 3 x 3 matrix [kg m^2], got {inertia.tolist()}"
            )
        scale = max(float(np.abs(inertia).max()), 1e-300)
        if np.abs(inertia - inertia.T).max() > 1e-12 * scale:
            raise InvalidArgument(f"inertia of {joint!r} must be symmetric, got {inertia.tolist()}")
        moments = np.linalg.eigvalsh(inertia)
        if moments.min() < -1e-12 * scale:
            raise InvalidArgument(
                f"inertia of {joint!r} must be positive semi-definite, principal moments {moments.tolist()} kg m^2"
            )
        checked[joint] = BodyInertial(float(mass), center, inertia)
    return Inertials(checked)
