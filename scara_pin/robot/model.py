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
import numbers
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .. import catalog
from ..errors import (
    IncompleteModel,
    InvalidArgument,
    InvalidState,
    InvalidURDF,
    MissingDependency,
    RobotNotFound,
    UnknownFrame,
    UnknownJoint,
)
from ..urdf import UrdfDocument, check_urdf_text, quiet_stderr, read_urdf

__all__ = [
    "ALL_REQUIREMENTS",
    "LARGE_EFFORT",
    "PLAUSIBLE_ACCELERATION",
    "PLAUSIBLE_VELOCITY",
    "SENSIBLE_ACCELERATION",
    "SENSIBLE_VELOCITY",
    "JointKind",
    "LinkInertial",
    "ModelProblem",
    "Requirement",
    "Robot",
    "WorkingLimits",
    "gripper_joints",
    "load_robot",
    "wrap_angle",
]


class JointKind(enum.Enum):
    """The kinds of movable joint the library supports."""

    REVOLUTE = "revolute"
    CONTINUOUS = "continuous"
    PRISMATIC = "prismatic"


class Requirement(enum.Enum):
    """What a finding of :meth:`Robot.completeness` stands in the way of."""

    DYNAMICS = "dynamics"
    """Forward dynamics would be singular: nothing that moves with a joint has mass or inertia."""
    EFFORT = "effort"
    """A torque law needs a finite effort limit > 0 to clamp its command."""
    VELOCITY = "velocity"
    """A default move needs a finite velocity limit > 0."""
    POSITION = "position"
    """A default move and the limit watch need ``lower < upper`` on bounded joints."""
    NONE = "none"
    """Nothing is blocked: a warning (a link without inertial, an unphysical inertia ...)."""


ALL_REQUIREMENTS = (Requirement.DYNAMICS, Requirement.EFFORT, Requirement.VELOCITY, Requirement.POSITION)
"""Everything a default scenario (reference, gains, simulation) needs."""


class ModelProblem(NamedTuple):
    """One finding of :meth:`Robot.completeness`.

    Attributes:
        item: the link or joint concerned.
        message: what is wrong.
        requirement: what it blocks (:attr:`Requirement.NONE` for a warning).
    """

    item: str
    message: str
    requirement: Requirement

    @property
    def blocking(self) -> bool:
        """True if the finding blocks something (it is not only a warning)."""
        return self.requirement is not Requirement.NONE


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


PLAUSIBLE_ACCELERATION = 1e6
"""Above this acceleration [rad/s^2 or m/s^2] of a joint's own inertia, an effort limit is taken as a placeholder."""

LARGE_EFFORT = 1000.0
"""An effort limit [N m or N] this large is taken as a placeholder if it would still accelerate its joint past
:data:`SENSIBLE_ACCELERATION`."""

SENSIBLE_ACCELERATION = 1e4
"""The acceleration [rad/s^2 or m/s^2] a placeholder effort limit is replaced by (about a real wrist's)."""

PLAUSIBLE_VELOCITY = 100.0
"""Above this joint speed [rad/s] (a tenth of it in m/s) a velocity limit is taken as a placeholder."""

SENSIBLE_VELOCITY = 10.0
"""The speed [rad/s] (a tenth of it in m/s) a placeholder velocity limit is replaced by."""


class WorkingLimits(NamedTuple):
    """The limits the defaults derive from (see :meth:`Robot.working_limits`).

    Attributes:
        effort: per joint [N m or N].
        velocity: per joint [rad/s or m/s].
        findings: one line per kind of limit replaced.
    """

    effort: np.ndarray
    velocity: np.ndarray
    findings: tuple[str, ...]


class LinkInertial(NamedTuple):
    """A URDF link's ``<inertial>`` as written (``None`` mass: the link has none).

    Attributes:
        mass: [kg], or None without ``<inertial>``.
        inertia: 3 x 3 rotational inertia about the centre of mass [kg m^2], or None.
        has_geometry: the link has visual or collision geometry (a body, not just a frame).
    """

    mass: float | None
    inertia: np.ndarray | None
    has_geometry: bool = False


def _vector(name: str, value, size: int, *, batch: bool = False) -> np.ndarray:
    """``value`` as a finite float vector of ``size`` (rows of them with ``batch``), or InvalidState naming ``name``."""
    array = np.asarray(value, dtype=float)
    if array.shape != (size,) and not (batch and array.ndim == 2 and array.shape[1] == size):
        allowed = f"({size},) or (batch, {size})" if batch else f"({size},)"
        raise InvalidState(f"{name} must have shape {allowed}, got {array.shape}")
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
        link_inertials: Mapping[str, LinkInertial] | None = None,
        missing_limits: Mapping[str, tuple[str, ...]] | None = None,
        urdf_notes: Sequence[str] = (),
    ) -> None:
        self.name = name
        self.source = source
        self._urdf_xml = urdf_xml
        self._full_model = full_model
        self._package_dirs = list(package_dirs)
        self._link_inertials = dict(link_inertials or {})
        self._missing_limits = dict(missing_limits or {})
        self._working: WorkingLimits | None = None
        self._urdf_notes = tuple(urdf_notes)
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
        self._idx_q = _read_only_int(idx_q)
        continuous = [i for i, k in enumerate(kinds) if k is JointKind.CONTINUOUS]
        self._continuous = _read_only_int(continuous)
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
        self._bounded = _read_only_int(np.flatnonzero(lower < upper))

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
    def configuration_index(self) -> np.ndarray:
        """Per joint coordinate, its index in Pinocchio's ``q`` (the cosine for continuous joints)."""
        return self._idx_q

    @property
    def continuous_joints(self) -> np.ndarray:
        """Indices (in the coordinate arrays) of the continuous joints (read-only)."""
        return self._continuous

    @property
    def bounded_joints(self) -> np.ndarray:
        """Indices of the joints with position limits ``lower < upper`` (read-only)."""
        return self._bounded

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
        """Pinocchio configuration ``q`` (size nq) from joint coordinates (size nv); row by row for (batch, nv)."""
        coordinates = _vector("coordinates", coordinates, self.nv, batch=True)
        if not self.has_continuous:
            return coordinates.copy()
        q = np.empty((*coordinates.shape[:-1], self.nq))
        q[..., self._idx_q] = coordinates
        angles = coordinates[..., self._continuous]
        q[..., self._cos_index] = np.cos(angles)
        q[..., self._cos_index + 1] = np.sin(angles)
        return q

    def coordinates(self, q) -> np.ndarray:
        """Joint coordinates (size nv) from a Pinocchio configuration ``q`` (size nq); row by row for (batch, nq)."""
        q = _vector("q", q, self.nq, batch=True)
        if not self.has_continuous:
            return q.copy()
        out = q[..., self._idx_q].copy()
        out[..., self._continuous] = np.arctan2(q[..., self._cos_index + 1], q[..., self._cos_index])
        return out

    def position_error(self, q, desired) -> np.ndarray:
        """``actual - desired`` per joint coordinate; wrapped to [-pi, pi) on continuous joints.

        Args:
            q: actual configuration (size nq, or (batch, nq) row by row).
            desired: desired joint coordinates (size nv).
        """
        if not self.has_continuous:
            return np.subtract(q, desired)
        error = q[..., self._idx_q] - desired
        angle = np.arctan2(q[..., self._cos_index + 1], q[..., self._cos_index])
        error[..., self._continuous] = wrap_angle(angle - desired[self._continuous])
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
        if not (is_real_number(scale) and math.isfinite(scale) and scale > 0):
            raise InvalidArgument(f"mass scale must be a finite number > 0, got {scale!r}")
        scale = float(scale)
        full = self._full_model.copy()
        for i, inertia in enumerate(full.inertias):
            full.inertias[i] = pin.Inertia(inertia.mass * scale, inertia.lever, inertia.inertia * scale)
        return self._rebuilt(full)

    def with_link_scales(self, mass_scales, inertia_scales=None) -> Robot:
        """A copy whose bodies' masses and rotational inertias are scaled one by one.

        Args:
            mass_scales: per moving body of the URDF model (``full_model.njoints - 1`` of them, in
                Pinocchio's joint order), > 0; scales mass and, unless ``inertia_scales`` is given,
                rotational inertia alike. Centres of mass stay where they are.
            inertia_scales: separate factors for the rotational inertias, > 0.
        """
        full = self._full_model.copy()
        count = full.njoints - 1
        masses = np.asarray(mass_scales, dtype=float)
        inertias = masses if inertia_scales is None else np.asarray(inertia_scales, dtype=float)
        for label, values in (("mass_scales", masses), ("inertia_scales", inertias)):
            if values.shape != (count,) or not np.all(np.isfinite(values)) or np.any(values <= 0):
                raise InvalidArgument(
                    f"{label} must be {count} finite numbers > 0 (one per body), got {values.tolist()}"
                )
        for i in range(1, full.njoints):
            inertia = full.inertias[i]
            full.inertias[i] = pin.Inertia(
                inertia.mass * masses[i - 1], inertia.lever, inertia.inertia * inertias[i - 1]
            )
        return self._rebuilt(full)

    def _rebuilt(self, full_model: pin.Model) -> Robot:
        return Robot(
            name=self.name,
            source=self.source,
            urdf_xml=self._urdf_xml,
            full_model=full_model,
            locked_joints=self.locked_joints,
            package_dirs=self._package_dirs,
            motors=self.motors,
            link_inertials=self._link_inertials,
            missing_limits=self._missing_limits,
            urdf_notes=self._urdf_notes,
        )

    def _reduced_copy(self) -> Robot:
        """A copy whose reduced model keeps this one's changes (payload, armature) to change further."""
        copy = self._rebuilt(self._full_model.copy())
        for i in range(1, self.model.njoints):
            copy.model.inertias[i] = self.model.inertias[i]
        copy.model.armature[:] = self.model.armature
        copy.data = copy.model.createData()
        return copy

    def with_payload(self, mass: float, center=(0.0, 0.0, 0.0), inertia=(0.0, 0.0, 0.0)) -> Robot:
        """A copy carrying a load at the tool frame (:meth:`tool_frame`).

        Args:
            mass: [kg], >= 0.
            center: its centre of mass in the tool frame [m].
            inertia: principal moments about its centre, along the tool frame's axes [kg m^2], >= 0.
        """
        center, moments = np.asarray(center, dtype=float), np.asarray(inertia, dtype=float)
        if not (is_real_number(mass) and math.isfinite(mass) and mass >= 0):
            raise InvalidArgument(f"payload mass must be a finite number >= 0 [kg], got {mass!r}")
        if center.shape != (3,) or moments.shape != (3,) or not np.all(np.isfinite(np.r_[center, moments])):
            raise InvalidArgument("payload center and inertia must be 3 finite numbers each")
        if np.any(moments < 0):
            raise InvalidArgument(f"payload inertia must be >= 0, got {moments.tolist()}")
        copy = self._reduced_copy()
        frame = copy.model.frames[self.tool_frame()]
        load = frame.placement.act(pin.Inertia(float(mass), center, np.diag(moments)))
        copy.model.inertias[frame.parentJoint] = copy.model.inertias[frame.parentJoint] + load
        copy.data = copy.model.createData()
        return copy

    def with_armature(self, armature) -> Robot:
        """A copy with rotor inertia reflected at each joint (added to ``H``'s diagonal) [kg m^2 or kg]."""
        values = np.asarray(armature, dtype=float) * np.ones(self.nv)
        if values.shape != (self.nv,) or not np.all(np.isfinite(values)) or np.any(values < 0):
            raise InvalidArgument(
                f"armature must be {self.nv} finite numbers >= 0, got {np.asarray(armature).tolist()}"
            )
        copy = self._reduced_copy()
        copy.model.armature[:] = values
        copy.data = copy.model.createData()
        return copy

    @property
    def body_count(self) -> int:
        """Bodies of the URDF model (one per joint, locked ones included): what ``with_link_scales`` scales."""
        return self._full_model.njoints - 1

    def tool_frame(self) -> int:
        """The frame taken as the tool: the last frame attached to the last joint."""
        model = self.model
        last_joint = model.njoints - 1
        return [i for i, frame in enumerate(model.frames) if frame.parentJoint == last_joint][-1]

    def frame_id(self, name: str | None = None) -> int:
        """Index in ``model.frames`` of frame ``name``; ``None``: the tool (:meth:`tool_frame`).

        Raises:
            UnknownFrame: the model has no frame of that name (the message lists the frames).
        """
        if name is None:
            return self.tool_frame()
        if not isinstance(name, str) or not self.model.existFrame(name):
            frames = [frame.name for frame in self.model.frames if frame.name != "universe"]
            raise UnknownFrame(f"unknown frame {name!r}; frames of {self.name} are {frames}")
        return int(self.model.getFrameId(name))

    @property
    def joint_damping(self) -> np.ndarray:
        """Viscous friction per joint from the URDF's ``<dynamics damping>`` [N m s/rad or N s/m]."""
        return np.array(self.model.damping, dtype=float)

    @property
    def joint_friction(self) -> np.ndarray:
        """Coulomb friction per joint from the URDF's ``<dynamics friction>`` [N m or N]."""
        return np.array(self.model.friction, dtype=float)

    @property
    def armature(self) -> np.ndarray:
        """Rotor inertia per joint added to ``H``'s diagonal [kg m^2 or kg]."""
        return np.array(self.model.armature, dtype=float)

    # ------------------------------------------------------------------------ working limits
    def working_limits(self) -> WorkingLimits:
        """The effort and velocity limits the defaults derive from: the URDF's, or sensible ones where those are not.

        Placeholder limits (1e4 to 1e9 in humanoid and research models) would give default moves
        of thousands of rad/s and switching gains of millions of N m. Two tests, at the neutral
        configuration (:meth:`neutral_coordinates`), with ``h_i = (H^-1)_ii`` joint i's mobility:

        * effort: ``effort_i h_i``, the acceleration the motor would give its joint with every
          other joint held, above :data:`PLAUSIBLE_ACCELERATION` (1e6 rad/s^2: the bare wrist
          rolls of real arms reach 1.5e5 to 2.5e5), or an effort above :data:`LARGE_EFFORT`
          (1000 N m: the joints of heavy industrial arms, which move inertias of hundreds of
          kg m^2) that would still accelerate its joint at more than
          :data:`SENSIBLE_ACCELERATION`; replaced by ``SENSIBLE_ACCELERATION / h_i + 2 |G_i|``.
        * velocity: above :data:`PLAUSIBLE_VELOCITY` (rad/s; the tenth of it in m/s for a
          prismatic joint); replaced by :data:`SENSIBLE_VELOCITY` (the tenth in m/s).

        The URDF's limits stay the ones the controllers clamp to and the result reports.
        """
        if self._working is None:
            self._working = self._compute_working_limits()
        return self._working

    def _compute_working_limits(self) -> WorkingLimits:
        effort, velocity = np.array(self._effort_limit), np.array(self._velocity_limit)
        prismatic = np.array([k is JointKind.PRISMATIC for k in self.joint_kinds])
        unit = np.where(prismatic, 0.1, 1.0)  # m/s for rad/s
        findings = []
        q = self.configuration(self.neutral_coordinates())
        try:
            mobility = np.diag(np.linalg.inv(self.mass_matrix(q)))
        except np.linalg.LinAlgError:  # singular dynamics: completeness() says so
            mobility = np.zeros(self.nv)
        with np.errstate(all="ignore"):
            acceleration = effort * mobility
        implausible = (
            np.isfinite(effort)
            & np.isfinite(acceleration)
            & (
                (acceleration > PLAUSIBLE_ACCELERATION)
                | ((effort > LARGE_EFFORT) & (acceleration > SENSIBLE_ACCELERATION))
            )
        )
        if implausible.any():
            sensible = SENSIBLE_ACCELERATION / mobility + 2.0 * np.abs(self.gravity(q))
            names = [self.joint_names[i] for i in np.flatnonzero(implausible)]
            findings.append(
                f"effort limits of {names} ({_listing(effort[implausible])}) would accelerate their joints at "
                f"{_listing(acceleration[implausible])} rad/s^2, far above what a motor gives its links "
                f"(placeholders?): the default move, gains and realistic plant use {_listing(sensible[implausible])}"
                " instead"
            )
            effort = np.where(implausible, sensible, effort)
        fast = np.isfinite(velocity) & (velocity > PLAUSIBLE_VELOCITY * unit)
        if fast.any():
            names = [self.joint_names[i] for i in np.flatnonzero(fast)]
            findings.append(
                f"velocity limits of {names} ({_listing(velocity[fast])}) are far above the "
                f"{PLAUSIBLE_VELOCITY:g} rad/s "
                f"({0.1 * PLAUSIBLE_VELOCITY:g} m/s) an arm joint reaches (placeholders?): the default move uses "
                f"{SENSIBLE_VELOCITY:g} rad/s ({0.1 * SENSIBLE_VELOCITY:g} m/s) instead"
            )
            velocity = np.where(fast, SENSIBLE_VELOCITY * unit, velocity)
        return WorkingLimits(_read_only(effort), _read_only(velocity), tuple(findings))

    # ----------------------------------------------------------------------- completeness
    def completeness(self) -> list[ModelProblem]:
        """What the model lacks, each finding with what it blocks (see :class:`Requirement`).

        * DYNAMICS: a joint with nothing of mass or inertia moving with it (``H_ii = 0``): forward
          dynamics would be singular. This is the only finding that blocks a simulation.
        * EFFORT, VELOCITY, POSITION: a movable joint without ``<limit>``, without ``effort`` or
          ``velocity``, with a zero or infinite one, or a bounded joint without ``lower < upper``.
        * NONE (warnings): a moving link without inertial or with zero mass; a rotational inertia
          that breaks the triangle inequality. (A negative mass or principal moment is refused at
          load: :func:`load_robot`.)
        """
        problems = []
        for i, name in enumerate(self.joint_names):
            lacking = self._missing_limits.get(name, ())
            bounded = self.joint_kinds[i] is not JointKind.CONTINUOUS
            if "<limit>" in lacking:
                needs = [Requirement.EFFORT, Requirement.VELOCITY] + ([Requirement.POSITION] if bounded else [])
                for requirement in needs:
                    problems.append(
                        ModelProblem(name, f"no <limit> element ({requirement.value} missing)", requirement)
                    )
                continue
            for requirement, limits in (
                (Requirement.EFFORT, self._effort_limit),
                (Requirement.VELOCITY, self._velocity_limit),
            ):
                label = requirement.value
                if label in lacking:
                    problems.append(ModelProblem(name, f"<limit> has no {label} attribute", requirement))
                elif not 0 < limits[i] < math.inf:
                    problems.append(
                        ModelProblem(name, f"{label} limit is {limits[i]:g}; it must be finite and > 0", requirement)
                    )
            if bounded and not self._position_lower[i] < self._position_upper[i]:
                problems.append(
                    ModelProblem(
                        name,
                        f"position limits [{self._position_lower[i]:g}, {self._position_upper[i]:g}]: "
                        "lower must be < upper",
                        Requirement.POSITION,
                    )
                )
        problems.extend(self._singular_joints())
        moving = _moving_links(self.model)
        for link, inertial in self._link_inertials.items():
            if link not in moving:
                continue
            problems.extend(ModelProblem(link, message, Requirement.NONE) for message in _inertial_findings(inertial))
        return problems

    def _singular_joints(self) -> list[ModelProblem]:
        """Joints whose subtree carries no mass or inertia along their axis (``H_ii = 0``)."""
        model, data = self.model, self.model.createData()
        q = self.configuration(np.clip(np.zeros(self.nv), self._position_lower, self._position_upper))
        diagonal = np.diag(pin.crba(model, data, q))
        children = {
            model.frames[f].parentJoint: model.frames[f].name
            for f in range(len(model.frames))
            if model.frames[f].type == pin.FrameType.BODY
        }
        scale = max(float(np.abs(diagonal).max(initial=0.0)), 1.0)
        return [
            ModelProblem(
                self.joint_names[i],
                f"nothing of mass or inertia moves with it (link '{children.get(i + 1, '?')}' and below): "
                "its forward dynamics would be singular",
                Requirement.DYNAMICS,
            )
            for i in range(self.nv)
            if not diagonal[i] > 1e-12 * scale
        ]

    def check_complete(self, needs: Sequence[Requirement] = ALL_REQUIREMENTS) -> None:
        """Raise :class:`IncompleteModel` listing every problem that blocks one of ``needs``.

        Args:
            needs: what the caller uses: a plant needs DYNAMICS, a torque law EFFORT, a default
                move VELOCITY and POSITION.
        """
        blocking = [f"{p.item}: {p.message}" for p in self.completeness() if p.requirement in needs]
        if blocking:
            raise IncompleteModel(f"{self.source}: cannot run: " + "; ".join(blocking))

    def warnings(self) -> list[str]:
        """The non-blocking findings of :meth:`completeness` and of :meth:`working_limits`, one line each."""
        findings = [f"{p.item}: {p.message}" for p in self.completeness() if not p.blocking]
        return [*self._urdf_notes, *findings, *self.working_limits().findings]


def _refuse_impossible_inertials(source: str, model: pin.Model, inertials: Mapping[str, LinkInertial]) -> None:
    """Refuse a moving link whose mass is negative or whose rotational inertia has a negative principal moment.

    Such a body has no physical meaning and can make ``H(q)`` indefinite (forward dynamics then
    accelerates against the applied torque). A triangle-inequality violation is only warned about
    (:meth:`Robot.completeness`): ``H`` stays positive definite, and published files need it
    (pybullet's xArm 6 breaks it by up to 41 %).
    """
    moving = _moving_links(model)
    for link, inertial in inertials.items():
        if link not in moving or inertial.mass is None:
            continue
        if inertial.mass < 0:
            raise InvalidURDF(f"{source}: link '{link}' has a negative mass {inertial.mass:g} kg; masses must be >= 0")
        if inertial.inertia is None or inertial.mass == 0:
            continue
        moments = np.linalg.eigvalsh(0.5 * (inertial.inertia + inertial.inertia.T))
        if moments.min() < -1e-12 * max(float(np.abs(moments).max()), 1e-300):
            raise InvalidURDF(
                f"{source}: link '{link}': rotational inertia is not positive (semi-)definite, principal moments "
                f"{moments.round(12).tolist()} kg m^2; a body's moments are >= 0"
            )


def _inertial_findings(inertial: LinkInertial) -> list[str]:
    """What is unphysical or missing in one link's inertial."""
    # A link without geometry and without mass is a frame (tool0, a TCP): nothing to report.
    if inertial.mass is None:
        return ["link has geometry but no inertial (carried as massless)"] if inertial.has_geometry else []
    findings = []
    if inertial.mass < 0:
        findings.append(f"negative mass {inertial.mass:g} kg")
    elif inertial.mass == 0 and inertial.has_geometry:
        findings.append("link has geometry but zero mass (carried as massless)")
    if inertial.inertia is not None and inertial.mass != 0:
        moments = np.linalg.eigvalsh(0.5 * (inertial.inertia + inertial.inertia.T))
        scale = max(float(np.abs(moments).max()), 1e-300)
        if moments.min() < -1e-12 * scale:
            findings.append(
                f"rotational inertia is not positive definite (principal moments {moments.round(12).tolist()})"
            )
        elif moments[0] + moments[1] < moments[2] * (1 - 1e-9):
            findings.append(
                f"principal moments {moments.round(12).tolist()} break the triangle inequality (I1 + I2 >= I3)"
            )
    return findings


def _listing(values) -> str:
    return ", ".join(f"{x:.3g}" for x in values)


def is_real_number(value) -> bool:
    """True for a real number (Python or numpy int/float), False for bools, strings, arrays."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def wrap_angle(angle):
    """``angle`` [rad] mapped to [-pi, pi): the short way round."""
    return np.remainder(angle + math.pi, 2 * math.pi) - math.pi


def _read_only(array) -> np.ndarray:
    out = np.array(array, dtype=float)
    out.flags.writeable = False
    return out


def _read_only_int(values) -> np.ndarray:
    out = np.array(values, dtype=int)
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
def _link_inertials(urdf_xml: str) -> dict[str, LinkInertial]:
    """Per URDF link, its inertial as written (yourdfpy's model)."""
    import io

    import yourdfpy

    urdf = yourdfpy.URDF.load(io.BytesIO(urdf_xml.encode("utf-8")), build_scene_graph=False, load_meshes=False)
    out = {}
    for link in urdf.robot.links:
        inertial = link.inertial
        has_geometry = bool(link.visuals or link.collisions)
        if inertial is None or inertial.mass is None:
            out[link.name] = LinkInertial(None, None, has_geometry)
        else:
            inertia = None if inertial.inertia is None else np.asarray(inertial.inertia, dtype=float)
            out[link.name] = LinkInertial(float(inertial.mass), inertia, has_geometry)
    return out


_GRIPPER_WORDS = ("finger", "gripper", "jaw")


def gripper_joints(urdf_xml: str) -> dict[str, float]:
    """The joints of a gripper, and the value each is locked at, by this rule.

    1. ``<mimic>`` joints and the joints they mimic (their drivers). The driver is held at 0
       moved into its limits, each mimic joint at ``multiplier * driver + offset``: consistent
       with the coupling, which the plant does not model (Pinocchio's own mimic joints would add
       no coordinate; locking keeps every coordinate a real, independent joint).
    2. Movable joints with no movable joint below them (leaves) where two or more such leaves hang
       below the same movable joint: the fingers of a parallel gripper beyond the last wrist joint.
    3. Movable leaves whose name contains "finger", "gripper" or "jaw" (single-finger grippers).

    Joints of rules 2 and 3 are held at 0 moved into their limits.
    """
    import lxml.etree as etree

    root = etree.fromstring(urdf_xml.encode("utf-8"))
    joints = {j.get("name"): j for j in root.findall("joint")}
    movable = {name for name, j in joints.items() if j.get("type") in ("revolute", "prismatic", "continuous")}
    parent_joint = {}  # child link -> joint
    for name, joint in joints.items():
        parent_joint[joint.find("child").get("link")] = name

    def limits(name: str) -> tuple[float, float]:
        limit = joints[name].find("limit")
        if joints[name].get("type") == "continuous" or limit is None:
            return -math.inf, math.inf
        lower, upper = float(limit.get("lower", 0.0)), float(limit.get("upper", 0.0))
        return (lower, upper) if lower < upper else (-math.inf, math.inf)

    def held(name: str, value: float) -> float:
        lower, upper = limits(name)
        return float(min(max(value, lower), upper))

    def movable_ancestor(name: str) -> str | None:
        link = joints[name].find("parent").get("link")
        while link in parent_joint:
            above = parent_joint[link]
            if above in movable:
                return above
            link = joints[above].find("parent").get("link")
        return None

    locked: dict[str, float] = {}
    for name in sorted(movable):
        mimic = joints[name].find("mimic")
        if mimic is None or mimic.get("joint") not in movable:
            continue
        driver = mimic.get("joint")
        locked.setdefault(driver, held(driver, 0.0))
        multiplier, offset = float(mimic.get("multiplier", 1.0)), float(mimic.get("offset", 0.0))
        locked[name] = held(name, multiplier * locked[driver] + offset)
    has_movable_child = {movable_ancestor(name) for name in movable}
    leaves = [name for name in movable if name not in has_movable_child]
    below: dict[str | None, list[str]] = {}
    for name in leaves:
        below.setdefault(movable_ancestor(name), []).append(name)
    for wrist, fingers in below.items():
        if len(fingers) >= 2 and wrist is not None:
            for name in fingers:
                locked.setdefault(name, held(name, 0.0))
    for name in leaves:
        if any(word in name.lower() for word in _GRIPPER_WORDS):
            locked.setdefault(name, held(name, 0.0))
    return locked


def _build(
    name: str, source: str, document: UrdfDocument, locked: Mapping[str, float | None], package_dirs: Sequence[str]
) -> Robot:
    urdf_xml = document.xml
    with quiet_stderr() as parser_lines:
        try:
            full_model = pin.buildModelFromXML(urdf_xml)
        except (RuntimeError, ValueError) as exc:
            failure: str | None = str(exc)
        else:
            failure = None
    if failure is not None:
        # urdfdom's first line says what is wrong; the exception only that something is.
        detail = next(
            (line.removeprefix("Error:").strip() for line in parser_lines if line.startswith("Error:")), failure
        )
        raise InvalidURDF(f"{source}: Pinocchio cannot read it: {detail}")
    if full_model.njoints <= 1:
        raise InvalidURDF(f"{source}: the URDF has no movable joint")
    inertials = _link_inertials(urdf_xml)
    _refuse_impossible_inertials(source, full_model, inertials)
    motors = {}
    if source == "generated":
        from ..models import scara

        motors = {joint: scara.MOTORS[motor] for joint, motor in scara.JOINT_MOTORS.items()}
    return Robot(
        name=name,
        source=source,
        urdf_xml=urdf_xml,
        full_model=full_model,
        locked_joints=locked,
        package_dirs=package_dirs,
        motors=motors,
        link_inertials=inertials,
        missing_limits=document.missing_limits,
        urdf_notes=document.notes,
    )


def load_robot(
    spec: str | Path,
    *,
    locked_joints: Mapping[str, float] | Sequence[str] | None = None,
    package_dirs: Sequence[str | Path] = (),
    unlocked_joints: Sequence[str] = (),
) -> Robot:
    """Load a robot by catalog name or URDF path.

    Args:
        spec: ``"scara"`` (the paper's 2-DOF case: joints 3 and 4 locked at
            :data:`scara_pin.catalog.SCARA_2DOF_LOCK`), ``"scara-4dof"``, another name from
            :data:`scara_pin.catalog.CATALOG` (``ur5``, ``panda`` ...), or a path to a URDF.
        locked_joints: joints to lock, as ``{name: value}`` or a list of names (held at zero,
            moved inside the joint's limits). ``None`` keeps the default: the catalog's (Panda's
            fingers, the SCARA's joints 3-4), or for a URDF path its gripper joints found by
            :func:`gripper_joints`; ``{}`` locks nothing.
        package_dirs: extra folders for resolving ``package://`` mesh paths; the
            example-robot-data root and the URDF's folder's ancestors are always searched.
        unlocked_joints: joints to take out of the default lock (with ``locked_joints=None``).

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
            from ..models import scara

            name, source, xml = spec_str, "generated", check_urdf_text(scara.urdf_string(), "generated SCARA")
        else:
            root = catalog.example_robot_data_root()
            path = root / "example-robot-data" / "robots" / entry.urdf
            name, source, xml = spec_str, str(path), read_urdf(path)
            dirs.append(str(root))
        default_lock = entry.locked_joints
    else:
        path = Path(spec_str).expanduser()
        if not path.is_file():
            raise RobotNotFound(
                f"unknown robot '{spec_str}': not a URDF file, and not a known name; "
                f"known: {', '.join(catalog.known_robot_names())}"
            )
        name, source, xml = path.stem, str(path), read_urdf(path)
        dirs.extend(str(p) for p in path.resolve().parents)
        try:
            dirs.append(str(catalog.example_robot_data_root()))
        except MissingDependency:  # meshes of example-robot-data simply stay unresolved
            pass
        default_lock = gripper_joints(xml.xml)
    locked: dict[str, float | None]
    if locked_joints is None:
        locked = dict(default_lock)
        for joint in unlocked_joints:
            if joint not in locked:
                raise UnknownJoint(
                    f"cannot unlock '{joint}': it is not locked by default; locked by default: {sorted(default_lock)}"
                )
            del locked[joint]
    elif isinstance(locked_joints, Mapping):
        bad = {k: v for k, v in locked_joints.items() if not is_real_number(v)}
        if bad:
            raise InvalidArgument(f"lock values must be numbers [rad or m], got {bad}")
        locked = {str(k): float(v) for k, v in locked_joints.items()}
    elif isinstance(locked_joints, str):
        raise InvalidArgument(f"locked_joints must be a list of names or a mapping, got the string {locked_joints!r}")
    else:
        locked = {str(k): None for k in locked_joints}
    return _build(name, source, xml, locked, dirs)
