"""A fixed-base arm in Pinocchio: loading, joint coordinates, limits and rigid-body dynamics.

:func:`load_robot` takes a catalog name (``"scara"``, ``"ur5"``, ``"panda"`` ...) or a URDF path,
locks any joints with :func:`pinocchio.buildReducedModel` and returns a :class:`Robot`.

Joint coordinates: every movable joint contributes one coordinate (an angle [rad] or a
displacement [m]), so references, errors and limits are arrays of size ``nv``. Pinocchio's
configuration ``q`` has size ``nq``; it differs from ``nv`` for continuous joints, stored as
``(cos, sin)``. :meth:`Robot.configuration` and :meth:`Robot.coordinates` convert, and
:meth:`Robot.position_error` gives ``actual - desired`` with angle wrapping on continuous joints.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import NamedTuple

import lxml.etree as etree
import numpy as np
import pinocchio as pin

from . import catalog
from .errors import (
    IncompleteModel,
    InvalidArgument,
    InvalidState,
    InvalidURDF,
    MissingDependency,
    RobotNotFound,
    UnknownJoint,
)

__all__ = ["JointKind", "ModelProblem", "Robot", "load_robot", "wrap_angle"]


class JointKind(enum.Enum):
    """The kinds of movable joint the library supports."""

    REVOLUTE = "revolute"
    CONTINUOUS = "continuous"
    PRISMATIC = "prismatic"


class ModelProblem(NamedTuple):
    """One finding of :meth:`Robot.completeness`.

    Attributes:
        item: the link or joint concerned.
        message: what is wrong.
        blocking: True if a simulation cannot run with it (missing limits, massless bodies).
    """

    item: str
    message: str
    blocking: bool


_JOINT_KINDS = {
    "JointModelRX": JointKind.REVOLUTE,
    "JointModelRY": JointKind.REVOLUTE,
    "JointModelRZ": JointKind.REVOLUTE,
    "JointModelRevoluteUnaligned": JointKind.REVOLUTE,
    "JointModelRUBX": JointKind.CONTINUOUS,
    "JointModelRUBY": JointKind.CONTINUOUS,
    "JointModelRUBZ": JointKind.CONTINUOUS,
    "JointModelRevoluteUnboundedUnaligned": JointKind.CONTINUOUS,
    "JointModelPX": JointKind.PRISMATIC,
    "JointModelPY": JointKind.PRISMATIC,
    "JointModelPZ": JointKind.PRISMATIC,
    "JointModelPrismaticUnaligned": JointKind.PRISMATIC,
}


def _vector(name: str, value, size: int) -> np.ndarray:
    """``value`` as a finite float vector of ``size``, or InvalidState naming ``name``."""
    array = np.asarray(value, dtype=float)
    if array.shape != (size,):
        raise InvalidState(f"{name} must have shape ({size},), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise InvalidState(f"{name} must be finite, got {array}")
    return array


class Robot:
    """A fixed-base arm: Pinocchio model and data, joint metadata, limits and dynamics.

    Build one with :func:`load_robot`. Arrays returned are fresh copies; the limit arrays are
    read-only views.

    Attributes:
        name: catalog name or URDF file stem.
        source: the URDF path, or ``"generated"`` for the SCARA.
        model: the (reduced) :class:`pinocchio.Model`.
        data: a :class:`pinocchio.Data` for ``model``, used by the dynamics methods.
        locked_joints: locked joint names and the value each is held at.
        motors: Table A3 motor time constants per joint, where the URDF names a known motor.
    """

    def __init__(
        self,
        *,
        name: str,
        source: str,
        urdf_xml: str,
        full_model: pin.Model,
        locked_joints: Mapping[str, float | None],
        package_dirs: Sequence[str] = (),
        motors: Mapping[str, object] | None = None,
        link_inertials: Mapping[str, bool] | None = None,
    ) -> None:
        self.name = name
        self.source = source
        self._urdf_xml = urdf_xml
        self._full_model = full_model
        self._package_dirs = list(package_dirs)
        self._link_inertials = dict(link_inertials or {})
        self._lock_ids, self._lock_q = _lock_plan(full_model, locked_joints)
        self.locked_joints = {
            full_model.names[i]: float(
                math.atan2(self._lock_q[full_model.joints[i].idx_q + 1], self._lock_q[full_model.joints[i].idx_q])
                if full_model.joints[i].nq == 2
                else self._lock_q[full_model.joints[i].idx_q]
            )
            for i in self._lock_ids
        }
        if self._lock_ids:
            self.model = pin.buildReducedModel(full_model, self._lock_ids, self._lock_q)
        else:
            self.model = full_model.copy()
        self.data = self.model.createData()
        self._visual_model: pin.GeometryModel | None = None
        self._collision_model: pin.GeometryModel | None = None
        self._setup_joints()
        self.motors = {j: m for j, m in (motors or {}).items() if j in self.joint_names}

    def _setup_joints(self) -> None:
        model = self.model
        names, kinds, idx_q = [], [], []
        for joint_id in range(1, model.njoints):
            joint = model.joints[joint_id]
            kind = _JOINT_KINDS.get(joint.shortname())
            if kind is None:
                raise InvalidURDF(
                    f"{self.source}: joint '{model.names[joint_id]}' is a {joint.shortname()}; "
                    f"supported: revolute, continuous, prismatic (fixed-base arms)"
                )
            names.append(model.names[joint_id])
            kinds.append(kind)
            idx_q.append(joint.idx_q)
        if not names:
            raise InvalidURDF(f"{self.source}: no movable joint (after locking {sorted(self.locked_joints)})")
        self.joint_names: tuple[str, ...] = tuple(names)
        self.joint_kinds: tuple[JointKind, ...] = tuple(kinds)
        self.nq: int = model.nq
        self.nv: int = model.nv
        self._idx_q = np.array(idx_q)
        continuous = [i for i, k in enumerate(kinds) if k is JointKind.CONTINUOUS]
        self._continuous = np.array(continuous, dtype=int)
        self._cos_index = self._idx_q[self._continuous]
        self.has_continuous = bool(continuous)
        lower = np.empty(self.nv)
        upper = np.empty(self.nv)
        for i, kind in enumerate(kinds):
            if kind is JointKind.CONTINUOUS:
                lower[i], upper[i] = -math.inf, math.inf
            else:
                lower[i] = model.lowerPositionLimit[idx_q[i]]
                upper[i] = model.upperPositionLimit[idx_q[i]]
        self._position_lower = _read_only(lower)
        self._position_upper = _read_only(upper)
        self._velocity_limit = _read_only(model.velocityLimit)
        self._effort_limit = _read_only(model.effortLimit)

    # ----------------------------------------------------------------------------- metadata
    @property
    def position_lower(self) -> np.ndarray:
        """Lower position limits per joint coordinate [rad or m]; -inf for continuous joints."""
        return self._position_lower

    @property
    def position_upper(self) -> np.ndarray:
        """Upper position limits per joint coordinate [rad or m]; +inf for continuous joints."""
        return self._position_upper

    @property
    def velocity_limit(self) -> np.ndarray:
        """Velocity limit per joint [rad/s or m/s], from the URDF."""
        return self._velocity_limit

    @property
    def effort_limit(self) -> np.ndarray:
        """Effort limit per joint [N m or N], from the URDF."""
        return self._effort_limit

    @property
    def visual_model(self) -> pin.GeometryModel:
        """Visual geometry, built (and meshes loaded) on first use."""
        if self._visual_model is None:
            self._visual_model = self._build_geometry(pin.GeometryType.VISUAL)
        return self._visual_model

    @property
    def collision_model(self) -> pin.GeometryModel:
        """Collision geometry, built on first use."""
        if self._collision_model is None:
            self._collision_model = self._build_geometry(pin.GeometryType.COLLISION)
        return self._collision_model

    def _build_geometry(self, kind: pin.GeometryType) -> pin.GeometryModel:
        try:
            geometry = pin.buildGeomFromUrdfString(self._full_model, self._urdf_xml, kind, None, self._package_dirs)
        except (RuntimeError, ValueError) as exc:
            raise InvalidURDF(f"{self.source}: cannot load {kind.name.lower()} geometry: {exc}") from None
        if self._lock_ids:
            _, geometry = pin.buildReducedModel(self._full_model, geometry, self._lock_ids, self._lock_q)
        return geometry

    def joint_index(self, name: str) -> int:
        """Index of joint ``name`` in the coordinate arrays.

        Raises:
            UnknownJoint: no movable joint has that name.
        """
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise UnknownJoint(f"unknown joint '{name}'; joints are {list(self.joint_names)}") from None

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, nv={self.nv}, joints={list(self.joint_names)})"

    # ------------------------------------------------------------------ coordinates and states
    def neutral_coordinates(self) -> np.ndarray:
        """A configuration inside every limit: zero, moved to the nearest limit where needed."""
        return np.clip(np.zeros(self.nv), self._position_lower, self._position_upper)

    def configuration(self, coordinates) -> np.ndarray:
        """Pinocchio configuration ``q`` (size nq) from joint coordinates (size nv)."""
        coordinates = _vector("coordinates", coordinates, self.nv)
        if not self.has_continuous:
            return coordinates.copy()
        q = np.empty(self.nq)
        q[self._idx_q] = coordinates
        angles = coordinates[self._continuous]
        q[self._cos_index] = np.cos(angles)
        q[self._cos_index + 1] = np.sin(angles)
        return q

    def coordinates(self, q) -> np.ndarray:
        """Joint coordinates (size nv) from a Pinocchio configuration ``q`` (size nq)."""
        q = _vector("q", q, self.nq)
        if not self.has_continuous:
            return q.copy()
        out = q[self._idx_q].copy()
        out[self._continuous] = np.arctan2(q[self._cos_index + 1], q[self._cos_index])
        return out

    def position_error(self, q, desired) -> np.ndarray:
        """``actual - desired`` per joint coordinate; wrapped to [-pi, pi) on continuous joints.

        Args:
            q: actual configuration (size nq).
            desired: desired joint coordinates (size nv).
        """
        if not self.has_continuous:
            return np.subtract(q, desired)
        error = q[self._idx_q] - desired
        angle = np.arctan2(q[self._cos_index + 1], q[self._cos_index])
        error[self._continuous] = wrap_angle(angle - desired[self._continuous])
        return error

    def integrate(self, q, v, dt: float) -> np.ndarray:
        """Configuration reached from ``q`` moving at joint velocity ``v`` for ``dt`` [s]."""
        if not self.has_continuous:
            return q + v * dt
        return pin.integrate(self.model, q, v * dt)

    def check_state(self, q, v) -> tuple[np.ndarray, np.ndarray]:
        """Validated float copies of ``(q, v)``; unit-norm (cos, sin) pairs for continuous joints.

        Raises:
            InvalidState: wrong shape, non-finite values, or a continuous joint's pair far from
                the unit circle.
        """
        q = _vector("q", q, self.nq).copy()
        v = _vector("v", v, self.nv).copy()
        if self.has_continuous:
            norm = np.hypot(q[self._cos_index], q[self._cos_index + 1])
            if np.any(np.abs(norm - 1.0) > 1e-6):
                bad = [self.joint_names[i] for i in self._continuous[np.abs(norm - 1.0) > 1e-6]]
                raise InvalidState(f"continuous joints {bad} need (cos, sin) of unit norm in q")
        return q, v

    # ------------------------------------------------------------------------------ dynamics
    def mass_matrix(self, q) -> np.ndarray:
        """Joint-space inertia matrix H(q) (nv x nv, symmetric), by CRBA."""
        q = _vector("q", q, self.nq)
        upper = np.triu(pin.crba(self.model, self.data, q))
        return upper + np.triu(upper, 1).T

    def bias(self, q, v) -> np.ndarray:
        """C(q, v) v + G(q), by RNEA with zero acceleration [N m or N]."""
        return pin.nonLinearEffects(self.model, self.data, _vector("q", q, self.nq), _vector("v", v, self.nv))

    def coriolis_matrix(self, q, v) -> np.ndarray:
        """The Coriolis matrix C(q, v) (nv x nv) with H' - 2C skew-symmetric."""
        q, v = _vector("q", q, self.nq), _vector("v", v, self.nv)
        return pin.computeCoriolisMatrix(self.model, self.data, q, v).copy()

    def gravity(self, q) -> np.ndarray:
        """Generalised gravity G(q) [N m or N]."""
        return pin.computeGeneralizedGravity(self.model, self.data, _vector("q", q, self.nq))

    def inverse_dynamics(self, q, v, a) -> np.ndarray:
        """Torque that produces acceleration ``a``: H(q) a + C(q, v) v + G(q), by RNEA."""
        q, v = _vector("q", q, self.nq), _vector("v", v, self.nv)
        return pin.rnea(self.model, self.data, q, v, _vector("a", a, self.nv))

    def forward_dynamics(self, q, v, tau) -> np.ndarray:
        """Joint acceleration under torque ``tau``, by ABA [rad/s^2 or m/s^2]."""
        q, v = _vector("q", q, self.nq), _vector("v", v, self.nv)
        return pin.aba(self.model, self.data, q, v, _vector("tau", tau, self.nv))

    def kinetic_energy(self, q, v) -> float:
        """Kinetic energy 1/2 v' H(q) v [J]."""
        q, v = _vector("q", q, self.nq), _vector("v", v, self.nv)
        return float(pin.computeKineticEnergy(self.model, self.data, q, v))

    def potential_energy(self, q) -> float:
        """Gravitational potential energy [J] (zero at the world origin's height)."""
        return float(pin.computePotentialEnergy(self.model, self.data, _vector("q", q, self.nq)))

    # -------------------------------------------------------------------------- variants
    def with_mass_scale(self, scale: float) -> Robot:
        """A copy whose link masses and rotational inertias are multiplied by ``scale``.

        Centres of mass stay where they are. Used to make a plant that differs from the model a
        controller was built with.

        Raises:
            InvalidArgument: ``scale`` is not a finite number > 0.
        """
        if not (isinstance(scale, (int, float)) and math.isfinite(scale) and scale > 0):
            raise InvalidArgument(f"mass scale must be a finite number > 0, got {scale!r}")
        full = self._full_model.copy()
        for i, inertia in enumerate(full.inertias):
            full.inertias[i] = pin.Inertia(inertia.mass * scale, inertia.lever, inertia.inertia * scale)
        return Robot(
            name=self.name,
            source=self.source,
            urdf_xml=self._urdf_xml,
            full_model=full,
            locked_joints=self.locked_joints,
            package_dirs=self._package_dirs,
            motors=self.motors,
            link_inertials=self._link_inertials,
        )

    # ----------------------------------------------------------------------- completeness
    def completeness(self) -> list[ModelProblem]:
        """What the model lacks for simulation and control.

        Blocking problems: a movable joint without a finite positive effort or velocity limit, a
        bounded joint without ``lower < upper``, a moving body with zero mass and zero
        rotational inertia (forward dynamics would be singular). Non-blocking: a moving link
        whose URDF gives no inertial or a zero mass (it is carried as massless).
        """
        problems = []
        model = self.model
        for i, name in enumerate(self.joint_names):
            if not 0 < self._effort_limit[i] < math.inf:
                problems.append(ModelProblem(name, "effort limit missing or not > 0", True))
            if not 0 < self._velocity_limit[i] < math.inf:
                problems.append(ModelProblem(name, "velocity limit missing or not > 0", True))
            kind = self.joint_kinds[i]
            if kind is not JointKind.CONTINUOUS and not self._position_lower[i] < self._position_upper[i]:
                problems.append(ModelProblem(name, "position limits missing (lower must be < upper)", True))
        for joint_id in range(1, model.njoints):
            inertia = model.inertias[joint_id]
            if inertia.mass <= 0 and not np.any(inertia.inertia > 0):
                problems.append(ModelProblem(model.names[joint_id], "moving body has no mass or inertia", True))
        moving = _moving_links(self.model)
        for link, has_inertial in self._link_inertials.items():
            if link in moving and not has_inertial:
                problems.append(ModelProblem(link, "moving link has no inertial or zero mass", False))
        return problems

    def check_complete(self) -> None:
        """Raise :class:`IncompleteModel` listing every blocking problem, if there is one."""
        blocking = [f"{p.item}: {p.message}" for p in self.completeness() if p.blocking]
        if blocking:
            raise IncompleteModel(f"{self.source}: cannot simulate: " + "; ".join(blocking))


def wrap_angle(angle):
    """``angle`` [rad] mapped to [-pi, pi): the short way round."""
    return np.remainder(angle + math.pi, 2 * math.pi) - math.pi


def _read_only(array) -> np.ndarray:
    out = np.array(array, dtype=float)
    out.flags.writeable = False
    return out


def _moving_links(model: pin.Model) -> set[str]:
    """URDF link (body frame) names that move with at least one joint of ``model``."""
    moving = set()
    for frame in model.frames:
        if frame.type == pin.FrameType.BODY and frame.parentJoint > 0:
            moving.add(frame.name)
    return moving


def _lock_plan(model: pin.Model, locked: Mapping[str, float | None]) -> tuple[list[int], np.ndarray]:
    """Joint ids to lock and the full configuration they are held at (None: zero, clipped)."""
    movable = [model.names[i] for i in range(1, model.njoints)]
    q = pin.neutral(model)
    q = np.clip(q, model.lowerPositionLimit, model.upperPositionLimit)
    ids = []
    for name, value in locked.items():
        if not model.existJointName(name):
            raise UnknownJoint(f"cannot lock unknown joint '{name}'; joints are {movable}")
        joint_id = model.getJointId(name)
        joint = model.joints[joint_id]
        ids.append(joint_id)
        if value is None:
            continue
        if not math.isfinite(float(value)):
            raise InvalidArgument(f"lock value of joint '{name}' must be finite, got {value!r}")
        if joint.nq == 2:
            q[joint.idx_q : joint.idx_q + 2] = (math.cos(value), math.sin(value))
        else:
            lo, hi = model.lowerPositionLimit[joint.idx_q], model.upperPositionLimit[joint.idx_q]
            if lo < hi and not lo <= value <= hi:
                raise InvalidArgument(f"lock value {value} of joint '{name}' is outside its limits [{lo}, {hi}]")
            q[joint.idx_q] = value
    return sorted(ids), q


# ----------------------------------------------------------------------------------- loading
_FORBIDDEN_XML = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False)


def _read_urdf(path: Path) -> str:
    """The URDF's text, after checking it is well-formed XML with a <robot> root and no entities."""
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise RobotNotFound(f"cannot read URDF '{path}': {exc.strerror}") from None
    if b"<!ENTITY" in raw:
        # Parameter and general entities alike: never expanded, so never allowed.
        raise InvalidURDF(f"{path}: XML entity declarations are not allowed in a URDF (never expanded)")
    try:
        root = etree.fromstring(raw, parser=_FORBIDDEN_XML)
    except etree.XMLSyntaxError as exc:
        raise InvalidURDF(f"{path}: malformed XML: {exc}") from None
    if root.tag != "robot":
        raise InvalidURDF(f"{path}: root element is <{root.tag}>, expected <robot>")
    return raw.decode("utf-8")


def _link_inertials(urdf_xml: str) -> dict[str, bool]:
    """Per URDF link: does it have an inertial with a positive mass? (yourdfpy's model)."""
    import io

    import yourdfpy

    urdf = yourdfpy.URDF.load(io.BytesIO(urdf_xml.encode("utf-8")), build_scene_graph=False, load_meshes=False)
    return {
        link.name: bool(link.inertial is not None and link.inertial.mass is not None and link.inertial.mass > 0)
        for link in urdf.robot.links
    }


def _build(
    name: str, source: str, urdf_xml: str, locked: Mapping[str, float | None], package_dirs: Sequence[str]
) -> Robot:
    try:
        full_model = pin.buildModelFromXML(urdf_xml)
    except (RuntimeError, ValueError) as exc:
        raise InvalidURDF(f"{source}: Pinocchio cannot build a model: {exc}") from None
    if full_model.njoints <= 1:
        raise InvalidURDF(f"{source}: the URDF has no movable joint")
    motors = {}
    if source == "generated":
        from .models import scara

        motors = {joint: scara.MOTORS[motor] for joint, motor in scara.JOINT_MOTORS.items()}
    return Robot(
        name=name,
        source=source,
        urdf_xml=urdf_xml,
        full_model=full_model,
        locked_joints=locked,
        package_dirs=package_dirs,
        motors=motors,
        link_inertials=_link_inertials(urdf_xml),
    )


def load_robot(
    spec: str | Path,
    *,
    locked_joints: Mapping[str, float] | Sequence[str] | None = None,
    package_dirs: Sequence[str | Path] = (),
) -> Robot:
    """Load a robot by catalog name or URDF path.

    Args:
        spec: ``"scara"`` (the paper's 2-DOF case: joints 3 and 4 locked at
            :data:`scara_pin.catalog.SCARA_2DOF_LOCK`), ``"scara-4dof"``, another name from
            :data:`scara_pin.catalog.CATALOG` (``ur5``, ``panda`` ...), or a path to a URDF.
        locked_joints: joints to lock, as ``{name: value}`` or a list of names (held at zero,
            moved inside the joint's limits). ``None`` keeps the catalog's default (Panda's
            fingers, the SCARA's joints 3-4); ``{}`` locks nothing.
        package_dirs: extra folders for resolving ``package://`` mesh paths; the
            example-robot-data root and the URDF's folder's ancestors are always searched.

    Raises:
        RobotNotFound: unknown name and no such file (the message lists the known names).
        InvalidURDF: malformed XML, entity declarations, no movable joint, unsupported joints.
        UnknownJoint: a joint to lock does not exist.
    """
    spec_str = str(spec)
    entry = catalog.CATALOG.get(spec_str)
    dirs = [str(d) for d in package_dirs]
    if entry is not None:
        if entry.urdf is None:
            from .models import scara

            name, source, xml = spec_str, "generated", scara.urdf_string()
        else:
            root = catalog.example_robot_data_root()
            path = root / "example-robot-data" / "robots" / entry.urdf
            name, source, xml = spec_str, str(path), _read_urdf(path)
            dirs.append(str(root))
        default_lock = entry.locked_joints
    else:
        path = Path(spec_str).expanduser()
        if not path.is_file():
            raise RobotNotFound(
                f"unknown robot '{spec_str}': not a URDF file, and not a known name; "
                f"known: {', '.join(catalog.known_robot_names())}"
            )
        name, source, xml = path.stem, str(path), _read_urdf(path)
        dirs.extend(str(p) for p in path.resolve().parents)
        try:
            dirs.append(str(catalog.example_robot_data_root()))
        except MissingDependency:  # meshes of example-robot-data simply stay unresolved
            pass
        default_lock = {}
    locked: dict[str, float | None]
    if locked_joints is None:
        locked = dict(default_lock)
    elif isinstance(locked_joints, Mapping):
        locked = {str(k): float(v) for k, v in locked_joints.items()}
    elif isinstance(locked_joints, str):
        raise InvalidArgument(f"locked_joints must be a list of names or a mapping, got the string {locked_joints!r}")
    else:
        locked = {str(k): None for k in locked_joints}
    return _build(name, source, xml, locked, dirs)
