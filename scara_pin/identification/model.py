"""An arm's identified model as data: per-body inertials, per-joint friction and armature, the tool load.

:class:`ArmModel` is what identification produces and what a controller's model can be built
from (:func:`apply_model`), the same kind of object as a mass-scaled or payload variant of the
URDF's model. :func:`save_model` writes it as TOML (to a temporary file renamed into place:
the file is complete or absent); :func:`load_model` reads one and refuses, in one line, a file
that does not parse, is for another arm, or holds non-physical values.

Units: masses [kg]; centres of mass [m] and rotational inertias about the centre of mass
[kg m^2], each in its body's joint frame (the load's in the tool frame,
:meth:`scara_pin.Robot.tool_frame`); viscous friction [N m s/rad or N s/m], Coulomb and offset
[N m or N]; armature [kg m^2 or kg].
"""

from __future__ import annotations

import dataclasses
import json
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import InvalidModelFile
from ..robot import Friction, Robot
from .estimate import pseudo_inertia

try:
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

__all__ = ["FORMAT", "ArmModel", "BodyInertial", "apply_model", "load_model", "save_model"]

FORMAT = "scara_pin.arm_model"
"""The ``format`` key every model file starts with."""

VERSION = 1

_PSD_TOLERANCE = 1e-9


@dataclasses.dataclass(frozen=True)
class BodyInertial:
    """One rigid body's inertial: mass [kg], centre of mass [m] and inertia about it [kg m^2] in its frame."""

    mass: float
    center: np.ndarray
    inertia: np.ndarray

    @classmethod
    def from_parameters(cls, parameters) -> BodyInertial:
        """From ten dynamic parameters (Pinocchio's order, about the frame's origin)."""
        parameters = np.asarray(parameters, dtype=float)
        mass = float(parameters[0])
        center = parameters[1:4] / mass if mass > 0 else np.zeros(3)
        i = parameters[4:]
        about_origin = np.array([[i[0], i[1], i[3]], [i[1], i[2], i[4]], [i[3], i[4], i[5]]])
        skew = pin.skew(center)
        return cls(mass, center, about_origin + mass * skew @ skew)

    @classmethod
    def of(cls, inertia: pin.Inertia) -> BodyInertial:
        """From a Pinocchio inertia."""
        return cls(float(inertia.mass), np.array(inertia.lever), np.array(inertia.inertia))

    def parameters(self) -> np.ndarray:
        """The ten dynamic parameters (about the frame's origin)."""
        skew = pin.skew(self.center)
        about_origin = self.inertia - self.mass * skew @ skew
        return np.r_[self.mass, self.mass * self.center, about_origin[[0, 0, 1, 0, 1, 2], [0, 1, 1, 2, 2, 2]]]

    def pinocchio(self) -> pin.Inertia:
        """As a Pinocchio inertia."""
        return pin.Inertia(self.mass, np.asarray(self.center, dtype=float), np.asarray(self.inertia, dtype=float))

    def problems(self, label: str) -> list[str]:
        """What is non-physical about it (empty if nothing)."""
        values = np.r_[self.mass, np.ravel(self.center), np.ravel(self.inertia)]
        if not np.all(np.isfinite(values)):
            return [f"{label}: values must be finite"]
        if np.asarray(self.center).shape != (3,) or np.asarray(self.inertia).shape != (3, 3):
            return [f"{label}: center must be 3 numbers and inertia 3 x 3"]
        out = []
        if self.mass < 0:
            out.append(f"{label}: mass {self.mass:g} kg is negative")
        if not np.allclose(self.inertia, np.transpose(self.inertia), rtol=0, atol=1e-12):
            out.append(f"{label}: inertia is not symmetric")
        elif not out:
            smallest = float(np.linalg.eigvalsh(pseudo_inertia(self.parameters())).min())
            scale = max(float(np.abs(self.inertia).max()), self.mass, 1e-300)
            if smallest < -_PSD_TOLERANCE * scale:
                out.append(
                    f"{label}: no mass distribution has these values (pseudo-inertia eigenvalue {smallest:.3g}; "
                    "principal moments must be >= 0 and obey I1 + I2 >= I3)"
                )
        return out


@dataclasses.dataclass(frozen=True)
class ArmModel:
    """An arm's dynamic model as data.

    Attributes:
        robot: the robot's name (:attr:`scara_pin.Robot.name`).
        joint_names: its movable joints, in order.
        bodies: one inertial per movable joint's body (the controller's reduced model).
        friction: per joint.
        armature: per joint [kg m^2 or kg].
        load: the tool's load (in the tool frame), or None.
        validation: held-out prediction figures (:meth:`~scara_pin.identification.validation.Validation.as_dict`).
    """

    robot: str
    joint_names: tuple[str, ...]
    bodies: tuple[BodyInertial, ...]
    friction: Friction
    armature: np.ndarray
    load: BodyInertial | None = None
    validation: Mapping[str, Any] = dataclasses.field(default_factory=dict)

    @classmethod
    def of_robot(cls, robot: Robot, friction: Friction | None = None) -> ArmModel:
        """``robot``'s own model: its reduced model's inertials and armature, its friction by default."""
        model = robot.model
        return cls(
            robot.name,
            robot.joint_names,
            tuple(BodyInertial.of(model.inertias[i]) for i in range(1, model.njoints)),
            robot.friction if friction is None else friction,
            robot.armature,
        )

    @classmethod
    def from_parameters(cls, robot: Robot, theta, **fields) -> ArmModel:
        """From a full parameter vector (:func:`~scara_pin.identification.regressor.parameter_vector`'s layout)."""
        theta = np.asarray(theta, dtype=float)
        nv, bodies = robot.nv, robot.model.njoints - 1
        joint = theta[10 * bodies :].reshape(4, nv)
        return cls(
            robot.name,
            robot.joint_names,
            tuple(BodyInertial.from_parameters(theta[10 * b : 10 * b + 10]) for b in range(bodies)),
            Friction(joint[1], joint[2], joint[3]),
            joint[0],
            **fields,
        )

    def parameters(self) -> np.ndarray:
        """The full parameter vector (the load not included)."""
        friction = self.friction
        return np.concatenate(
            [
                *(body.parameters() for body in self.bodies),
                self.armature,
                friction.viscous,
                friction.coulomb,
                friction.offset,
            ]
        )

    def problems(self) -> list[str]:
        """Everything non-physical or inconsistent in the model (empty if nothing)."""
        nv = len(self.joint_names)
        out = []
        for label, values in (
            ("armature", self.armature),
            ("friction viscous", self.friction.viscous),
            ("friction coulomb", self.friction.coulomb),
            ("friction offset", self.friction.offset),
        ):
            values = np.asarray(values, dtype=float)
            if values.shape != (nv,):
                out.append(f"{label} has {values.size} values for {nv} joints")
            elif not np.all(np.isfinite(values)):
                out.append(f"{label} must be finite")
            elif label != "friction offset" and np.any(values < 0):
                out.append(f"{label} must be >= 0, got {values.tolist()}")
        if len(self.bodies) != nv:
            out.append(f"{len(self.bodies)} bodies for {nv} joints (one body per movable joint)")
        for name, body in zip(self.joint_names, self.bodies, strict=False):
            out.extend(body.problems(f"body of {name}"))
        if self.load is not None:
            out.extend(self.load.problems("load"))
        return out

    def check_for(self, robot: Robot) -> None:
        """Refuse a model for another arm or with non-physical values.

        Raises:
            InvalidModelFile: naming the first thing wrong.
        """
        if tuple(self.joint_names) != robot.joint_names:
            raise InvalidModelFile(
                f"the model is for joints {list(self.joint_names)}; {robot.name} has {list(robot.joint_names)}"
            )
        if self.robot != robot.name:
            raise InvalidModelFile(f"the model is for robot '{self.robot}', not '{robot.name}'")
        if len(self.bodies) != robot.model.njoints - 1:
            raise InvalidModelFile(
                f"the model has {len(self.bodies)} bodies; {robot.name} has {robot.model.njoints - 1}"
            )
        problems = self.problems()
        if problems:
            raise InvalidModelFile("non-physical model: " + "; ".join(problems))


def apply_model(robot: Robot, model: ArmModel) -> Robot:
    """A copy of ``robot`` whose dynamics are ``model``'s: inertials, armature, friction, and the load at the tool.

    The variants of :class:`~scara_pin.Robot` do it (:meth:`~scara_pin.Robot.with_inertials`,
    :meth:`~scara_pin.Robot.with_armature`, :meth:`~scara_pin.Robot.with_friction`,
    :meth:`~scara_pin.Robot.with_payload`), so the copy keeps them through a later mass scale like
    any variant. The friction (offset included) becomes :attr:`~scara_pin.Robot.friction`, what the
    laws with a model term feed forward; the URDF's ``<dynamics>`` values stay as they are.

    Raises:
        InvalidModelFile: the model is for another arm or is non-physical.
    """
    model.check_for(robot)
    copy = robot.with_inertials(
        {
            name: (body.mass, body.center, body.inertia)
            for name, body in zip(model.joint_names, model.bodies, strict=True)
        }
    )
    copy = copy.with_armature(np.asarray(model.armature, dtype=float)).with_friction(model.friction)
    if model.load is not None:
        copy = copy.with_payload(model.load.mass, model.load.center, model.load.inertia)
    return copy


# ------------------------------------------------------------------------------------ TOML
def _number(value: float) -> str:
    return repr(float(value))


def _array(values) -> str:
    values = np.asarray(values, dtype=float)
    if values.ndim == 2:
        return "[" + ", ".join(_array(row) for row in values) + "]"
    return "[" + ", ".join(_number(x) for x in values) + "]"


def _string(text: str) -> str:
    return json.dumps(text)  # a JSON string is a TOML basic string for printable text


def _body_lines(body: BodyInertial) -> list[str]:
    return [
        f"mass = {_number(body.mass)}",
        f"center = {_array(body.center)}",
        f"inertia = {_array(body.inertia)}",
    ]


def model_toml(model: ArmModel) -> str:
    """The model as TOML text."""
    lines = [
        f"format = {_string(FORMAT)}",
        f"version = {VERSION}",
        f"robot = {_string(model.robot)}",
        "joints = [" + ", ".join(_string(name) for name in model.joint_names) + "]",
        f"armature = {_array(model.armature)}",
        "",
        "[friction]",
        f"viscous = {_array(model.friction.viscous)}",
        f"coulomb = {_array(model.friction.coulomb)}",
        f"offset = {_array(model.friction.offset)}",
    ]
    for name, body in zip(model.joint_names, model.bodies, strict=True):
        lines += ["", "[[bodies]]", f"joint = {_string(name)}", *_body_lines(body)]
    if model.load is not None:
        lines += ["", "[load]", *_body_lines(model.load)]
    if model.validation:
        lines += ["", "[validation]"]
        for key, value in model.validation.items():
            lines.append(f"{key} = {_array(value)}")
    return "\n".join(lines) + "\n"


def save_model(model: ArmModel, path: str | Path) -> Path:
    """Write ``model`` to ``path`` as TOML, complete or not at all (a temporary file renamed into place).

    Raises:
        InvalidModelFile: the model is non-physical (nothing is written).
    """
    problems = model.problems()
    if problems:
        raise InvalidModelFile("refusing to write a non-physical model: " + "; ".join(problems))
    path = Path(path)
    text = model_toml(model)
    handle, temporary = tempfile.mkstemp(
        dir=path.parent if str(path.parent) else ".", prefix=f".{path.name}.", suffix=".tmp"
    )
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as stream:
            stream.write(text)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return path


def _floats(path: Path, key: str, value, shape: tuple[int, ...]) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidModelFile(f"{path}: {key} must be numbers, got {value!r}") from None
    if isinstance(value, bool) or array.shape != shape:
        raise InvalidModelFile(f"{path}: {key} must have shape {shape}, got {np.shape(value)}")
    if not np.all(np.isfinite(array)):
        raise InvalidModelFile(f"{path}: {key} must be finite")
    return array


def _body(path: Path, label: str, table) -> BodyInertial:
    if not isinstance(table, Mapping) or set(table) - {"joint", "mass", "center", "inertia"} or "mass" not in table:
        raise InvalidModelFile(f"{path}: {label} must be a table of mass, center, inertia")
    mass = _floats(path, f"{label}.mass", table["mass"], ())
    center = _floats(path, f"{label}.center", table.get("center", [0.0, 0.0, 0.0]), (3,))
    inertia = _floats(path, f"{label}.inertia", table.get("inertia", np.zeros((3, 3)).tolist()), (3, 3))
    return BodyInertial(float(mass), center, inertia)


def load_model(path: str | Path, robot: Robot | None = None) -> ArmModel:
    """Read a model file; with ``robot``, also check it is for that arm.

    Raises:
        InvalidModelFile: in one line, the file does not parse, lacks a key, is for another arm,
            or holds non-physical values.
    """
    path = Path(path)
    try:
        document = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InvalidModelFile(f"{path}: cannot read it: {exc.strerror or exc}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InvalidModelFile(f"{path}: not a TOML file: {str(exc).splitlines()[0]}") from None
    if document.get("format") != FORMAT:
        raise InvalidModelFile(f"{path}: not a scara_pin model file (format must be {FORMAT!r})")
    if document.get("version") != VERSION:
        raise InvalidModelFile(f"{path}: version {document.get('version')!r}; this library reads version {VERSION}")
    known = {"format", "version", "robot", "joints", "armature", "friction", "bodies", "load", "validation"}
    unknown = sorted(set(document) - known)
    if unknown:
        raise InvalidModelFile(f"{path}: unknown keys {unknown}; allowed: {sorted(known)}")
    joints = document.get("joints")
    if not isinstance(joints, list) or not joints or not all(isinstance(j, str) for j in joints):
        raise InvalidModelFile(f"{path}: joints must be a list of joint names")
    name = document.get("robot")
    if not isinstance(name, str):
        raise InvalidModelFile(f"{path}: robot must be the robot's name")
    nv = len(joints)
    friction = document.get("friction")
    if not isinstance(friction, Mapping) or set(friction) != {"viscous", "coulomb", "offset"}:
        raise InvalidModelFile(f"{path}: [friction] must hold viscous, coulomb and offset, one value per joint")
    bodies = document.get("bodies")
    if not isinstance(bodies, list) or not bodies:
        raise InvalidModelFile(f"{path}: [[bodies]] must list one inertial per joint")
    for index, (body, joint) in enumerate(zip(bodies, joints, strict=False)):
        if not isinstance(body, Mapping) or body.get("joint") != joint:
            raise InvalidModelFile(f"{path}: body {index} must be the one of joint '{joint}'")
    validation = document.get("validation", {})
    if not isinstance(validation, Mapping):
        raise InvalidModelFile(f"{path}: [validation] must be a table")
    model = ArmModel(
        name,
        tuple(joints),
        tuple(_body(path, f"bodies[{i}]", body) for i, body in enumerate(bodies)),
        Friction(*(_floats(path, f"friction.{key}", friction[key], (nv,)) for key in ("viscous", "coulomb", "offset"))),
        _floats(path, "armature", document.get("armature"), (nv,)),
        None if "load" not in document else _body(path, "load", document["load"]),
        dict(validation),
    )
    problems = model.problems()
    if problems:
        raise InvalidModelFile(f"{path}: non-physical model: " + "; ".join(problems))
    if robot is not None:
        try:
            model.check_for(robot)
        except InvalidModelFile as exc:
            raise InvalidModelFile(f"{path}: {exc}") from None
    return model
