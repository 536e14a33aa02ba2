"""The :class:`Robot`: a fixed-base arm's Pinocchio model, joint coordinates, limits and rigid-body dynamics.

Joint coordinates: every movable joint contributes one coordinate (an angle [rad] or a
displacement [m]), so references, errors and limits are arrays of size ``nv``. Pinocchio's
configuration ``q`` has size ``nq``; it differs from ``nv`` for continuous joints, stored as
``(cos, sin)``. :meth:`Robot.configuration` and :meth:`Robot.coordinates` convert, and
:meth:`Robot.position_error` gives ``actual - desired`` with angle wrapping on continuous joints.

The class reads better whole: every method is a view of the same model and data (the checks,
working limits and variants it delegates to live beside it).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import pinocchio as pin

from ..errors import IncompleteModel, InvalidArgument, InvalidState, InvalidURDF, UnknownFrame, UnknownJoint
from .checks import ALL_REQUIREMENTS, LinkInertial, ModelProblem, Requirement, completeness
from .friction import Friction
from .joints import JOINT_KINDS, JointKind
from .limits import WorkingLimits, working_limits
from .locking import lock_plan
from .values import checked_vector, read_only, read_only_int, wrap_angle
from .variants import (
    BodyInertial,
    Edit,
    FrictionEdit,
    checked_armature,
    checked_friction,
    checked_inertials,
    checked_link_scales,
    checked_mass_scale,
    checked_payload,
    scaled_bodies,
    tool_frame_index,
)

__all__ = ["Robot"]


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

    Variants (:meth:`with_mass_scale`, :meth:`with_payload`, :meth:`with_inertials` ...) are new
    robots that compose in any order (see :mod:`scara_pin.robot.variants`).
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
        edits: Sequence[Edit] = (),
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
        self._edits = tuple(edits)
        self._no_friction: Friction | None = None
        self._lock_ids, self._lock_q = lock_plan(full_model, locked_joints)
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
        for edit in self._edits:
            edit.apply(self.model)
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
            kind = JOINT_KINDS.get(joint.shortname())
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
        self._idx_q = read_only_int(idx_q)
        continuous = [i for i, k in enumerate(kinds) if k is JointKind.CONTINUOUS]
        self._continuous = read_only_int(continuous)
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
        self._position_lower = read_only(lower)
        self._position_upper = read_only(upper)
        self._velocity_limit = read_only(model.velocityLimit)
        self._effort_limit = read_only(model.effortLimit)
        self._bounded = read_only_int(np.flatnonzero(lower < upper))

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
        coordinates = checked_vector("coordinates", coordinates, self.nv, batch=True)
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
        q = checked_vector("q", q, self.nq, batch=True)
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
        q = checked_vector("q", q, self.nq).copy()
        v = checked_vector("v", v, self.nv).copy()
        if self.has_continuous:
            norm = np.hypot(q[self._cos_index], q[self._cos_index + 1])
            if np.any(np.abs(norm - 1.0) > 1e-6):
                bad = [self.joint_names[i] for i in self._continuous[np.abs(norm - 1.0) > 1e-6]]
                raise InvalidState(f"continuous joints {bad} need (cos, sin) of unit norm in q")
        return q, v

    # ------------------------------------------------------------------------------ dynamics
    def mass_matrix(self, q) -> np.ndarray:
        """Joint-space inertia matrix H(q) (nv x nv, symmetric), by CRBA."""
        q = checked_vector("q", q, self.nq)
        upper = np.triu(pin.crba(self.model, self.data, q))
        return upper + np.triu(upper, 1).T

    def bias(self, q, v) -> np.ndarray:
        """C(q, v) v + G(q), by RNEA with zero acceleration [N m or N]."""
        q, v = checked_vector("q", q, self.nq), checked_vector("v", v, self.nv)
        return pin.nonLinearEffects(self.model, self.data, q, v)

    def coriolis_matrix(self, q, v) -> np.ndarray:
        """The Coriolis matrix C(q, v) (nv x nv) with H' - 2C skew-symmetric."""
        q, v = checked_vector("q", q, self.nq), checked_vector("v", v, self.nv)
        return pin.computeCoriolisMatrix(self.model, self.data, q, v).copy()

    def gravity(self, q) -> np.ndarray:
        """Generalised gravity G(q) [N m or N]."""
        return pin.computeGeneralizedGravity(self.model, self.data, checked_vector("q", q, self.nq))

    def inverse_dynamics(self, q, v, a) -> np.ndarray:
        """Torque that produces acceleration ``a``: H(q) a + C(q, v) v + G(q), by RNEA."""
        q, v = checked_vector("q", q, self.nq), checked_vector("v", v, self.nv)
        return pin.rnea(self.model, self.data, q, v, checked_vector("a", a, self.nv))

    def forward_dynamics(self, q, v, tau) -> np.ndarray:
        """Joint acceleration under torque ``tau``, by ABA [rad/s^2 or m/s^2]."""
        q, v = checked_vector("q", q, self.nq), checked_vector("v", v, self.nv)
        return pin.aba(self.model, self.data, q, v, checked_vector("tau", tau, self.nv))

    def kinetic_energy(self, q, v) -> float:
        """Kinetic energy 1/2 v' H(q) v [J]."""
        q, v = checked_vector("q", q, self.nq), checked_vector("v", v, self.nv)
        return float(pin.computeKineticEnergy(self.model, self.data, q, v))

    def potential_energy(self, q) -> float:
        """Gravitational potential energy [J] (zero at the world origin's height)."""
        return float(pin.computePotentialEnergy(self.model, self.data, checked_vector("q", q, self.nq)))

    # -------------------------------------------------------------------------- variants
    def with_mass_scale(self, scale: float) -> Robot:
        """A copy whose link masses and rotational inertias are multiplied by ``scale``.

        Centres of mass stay where they are. Used to make a plant that differs from the model a
        controller was built with. Bodies set with :meth:`with_inertials` are scaled too; a
        payload and armature are kept as they are (they are not links).

        Raises:
            InvalidArgument: ``scale`` is not a finite number > 0.
        """
        scale = checked_mass_scale(scale)
        factors = np.full(self.body_count, scale)
        return self._scaled(factors, factors)

    def with_link_scales(self, mass_scales, inertia_scales=None) -> Robot:
        """A copy whose bodies' masses and rotational inertias are scaled one by one.

        Args:
            mass_scales: per moving body of the URDF model (:attr:`body_count` of them, in
                Pinocchio's joint order), > 0; scales mass and, unless ``inertia_scales`` is given,
                rotational inertia alike. Centres of mass stay where they are. A body set with
                :meth:`with_inertials` is scaled by the factors of the URDF body its joint moves.
            inertia_scales: separate factors for the rotational inertias, > 0.
        """
        masses, inertias = checked_link_scales(self.body_count, mass_scales, inertia_scales)
        return self._scaled(masses, inertias)

    def _scaled(self, mass_scales: np.ndarray, inertia_scales: np.ndarray) -> Robot:
        full = scaled_bodies(self._full_model, mass_scales, inertia_scales)
        by_joint = {name: self._full_model.getJointId(name) - 1 for name in self.joint_names}
        mass_factors = {name: float(mass_scales[i]) for name, i in by_joint.items()}
        inertia_factors = {name: float(inertia_scales[i]) for name, i in by_joint.items()}
        return self._rebuilt(full, tuple(edit.scaled(mass_factors, inertia_factors) for edit in self._edits))

    def _rebuilt(self, full_model: pin.Model, edits: Sequence[Edit]) -> Robot:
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
            edits=edits,
        )

    def with_payload(self, mass: float, center=(0.0, 0.0, 0.0), inertia=(0.0, 0.0, 0.0)) -> Robot:
        """A copy carrying a load at the tool frame (:meth:`tool_frame`).

        Args:
            mass: [kg], >= 0.
            center: its centre of mass in the tool frame [m].
            inertia: principal moments about its centre, along the tool frame's axes [kg m^2], >= 0;
                or the full 3 x 3 inertia about its centre in the tool frame (symmetric, positive
                semi-definite).
        """
        return self._rebuilt(self._full_model, (*self._edits, checked_payload(mass, center, inertia)))

    def with_armature(self, armature) -> Robot:
        """A copy with rotor inertia reflected at each joint (added to ``H``'s diagonal) [kg m^2 or kg]."""
        return self._rebuilt(self._full_model, (*self._edits, checked_armature(armature, self.nv)))

    def with_friction(self, friction) -> Robot:
        """A copy whose model believes in this joint friction (what a law with a model term feeds forward).

        Args:
            friction: a :class:`~scara_pin.robot.friction.Friction` (or any ``(viscous, coulomb,
                offset)``, each a number or one per joint), or ``"urdf"``: the URDF's
                ``<dynamics damping friction>`` with no offset.

        Raises:
            InvalidArgument: not three finite terms of ``nv`` values, or a negative viscous or
                Coulomb term.
        """
        if isinstance(friction, str):
            if friction != "urdf":
                raise InvalidArgument(f'friction must be (viscous, coulomb, offset) or "urdf", got {friction!r}')
            friction = Friction.of_urdf(self)
        return self._rebuilt(self._full_model, (*self._edits, checked_friction(friction, self.nv)))

    @property
    def friction(self) -> Friction:
        """The joint friction the model believes in (read-only arrays); zeros unless given.

        Set by :meth:`with_friction` or an identified model
        (:func:`scara_pin.identification.apply_model`); kept by every other variant. See
        :mod:`scara_pin.robot.friction` for why the URDF's ``<dynamics>`` does not seed it by default.
        """
        for edit in reversed(self._edits):
            if isinstance(edit, FrictionEdit):
                return edit.friction
        if self._no_friction is None:
            zero = Friction.zero(self.nv)
            for array in zero:
                array.flags.writeable = False
            self._no_friction = zero
        return self._no_friction

    def friction_torque(self, velocity) -> np.ndarray:
        """The model's friction torque at ``velocity`` (``(nv,)`` or ``(N, nv)``) [N m or N]."""
        return self.friction.torque(np.asarray(velocity, dtype=float))

    def inertials(self) -> dict[str, BodyInertial]:
        """Per movable joint (by name), the body it moves as the dynamics see it.

        Each body is the reduced model's: the joint's URDF link with the links locked to it merged
        in, any payload and edits included. :meth:`with_inertials` takes the same mapping back.
        """
        out = {}
        for joint_id in range(1, self.model.njoints):
            inertia = self.model.inertias[joint_id]
            out[self.model.names[joint_id]] = BodyInertial(
                float(inertia.mass), np.array(inertia.lever, dtype=float), np.array(inertia.inertia, dtype=float)
            )
        return out

    def with_inertials(self, bodies: Mapping[str, BodyInertial | tuple]) -> Robot:
        """A copy whose named joints move the given bodies instead (the others are kept).

        Args:
            bodies: ``{joint: (mass [kg], center [m] (3,), inertia [kg m^2] 3 x 3)}`` in the frame
                of the joint, as :meth:`inertials` gives them (a :class:`BodyInertial` or any
                3-tuple). The body replaces everything that joint moves in the reduced model
                (locked links and payload included).

        Raises:
            UnknownJoint: a key is not a movable joint.
            InvalidArgument: a mass < 0, a centre that is not 3 finite numbers, an inertia that is
                not a symmetric positive semi-definite 3 x 3 matrix.
        """
        return self._rebuilt(self._full_model, (*self._edits, checked_inertials(bodies, self.joint_names)))

    @property
    def body_count(self) -> int:
        """Bodies of the URDF model (one per joint, locked ones included): what ``with_link_scales`` scales.

        The dynamics see fewer when joints are locked: :attr:`reduced_body_count`.
        """
        return self._full_model.njoints - 1

    @property
    def reduced_body_count(self) -> int:
        """Bodies the dynamics see: one per movable joint with the links locked to it (keys of :meth:`inertials`)."""
        return self.model.njoints - 1

    def tool_frame(self) -> int:
        """The frame taken as the tool: the last frame attached to the last joint."""
        return tool_frame_index(self.model)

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
            self._working = working_limits(self)
        return self._working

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
        return completeness(self, self._missing_limits, self._link_inertials)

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
