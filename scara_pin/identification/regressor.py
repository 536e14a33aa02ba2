"""The joint-torque regressor with friction and armature columns, and the arm's base parameters.

The torque of a rigid arm is linear in its dynamic parameters:
``tau = Y(q, v, a) theta``. Per moving body of the reduced model the dynamic controller uses
(:attr:`scara_pin.Robot.model`, locked links merged into their parents), Pinocchio's
:func:`pinocchio.computeJointTorqueRegressor` gives ten columns, in Pinocchio's order
``m, m cx, m cy, m cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz``: mass [kg], first moment [kg m] and
rotational inertia about the joint frame's origin [kg m^2], all in the body's joint frame.
Per joint this module adds four columns: armature (rotor inertia, ``a_j``), viscous friction
(``v_j``), Coulomb friction (``sgn v_j``) and a constant offset (``1``), so

``tau_j = (Y theta)_j + armature_j a_j + viscous_j v_j + coulomb_j sgn(v_j) + offset_j``.

Not every column is independent (a body's mass moves a distal joint only through the parents'
inertias; a planar arm feels no mass along its axes): :func:`base_parameters` finds the
independent combinations by a pivoted QR (:func:`scipy.linalg.qr` with ``pivoting=True``) of the
regressor on random states, as Gautier's numerical method does. The base parameters are
``beta = theta[independent] + K theta[dependent]``, and ``Y theta = Y[:, independent] beta`` for
every state.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import scipy.linalg

from ..errors import InvalidArgument
from ..robot import Friction, JointKind, Robot

__all__ = [
    "INERTIAL_KINDS",
    "BaseParameters",
    "Friction",
    "base_parameters",
    "parameter_names",
    "parameter_vector",
    "prismatic_mask",
    "random_states",
    "regressor",
]

INERTIAL_KINDS = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
"""A body's ten dynamic parameters, in Pinocchio's order (about the joint frame's origin)."""

JOINT_KINDS = ("armature", "viscous", "coulomb", "offset")
"""The four per-joint columns, in the order they follow the inertial ones."""


def parameter_names(robot: Robot) -> tuple[str, ...]:
    """The full parameter vector's names: ``"Izz[joint1]"`` (the body moving with joint1), ``"viscous[joint2]"`` ..."""
    names = [f"{kind}[{joint}]" for joint in robot.joint_names for kind in INERTIAL_KINDS]
    names += [f"{kind}[{joint}]" for kind in JOINT_KINDS for joint in robot.joint_names]
    return tuple(names)


def parameter_vector(robot: Robot, friction: Friction | None = None) -> np.ndarray:
    """``robot``'s full parameter vector: its reduced model's inertials and armature, then ``friction``.

    Args:
        robot: the arm (its :attr:`~scara_pin.Robot.model` is read, payload and armature included).
        friction: default the model's own (:attr:`~scara_pin.Robot.friction`).
    """
    friction = robot.friction if friction is None else friction
    model = robot.model
    inertial = [model.inertias[i].toDynamicParameters() for i in range(1, model.njoints)]
    return np.concatenate([*inertial, robot.armature, friction.viscous, friction.coulomb, friction.offset])


def _coordinates_columns(robot: Robot, positions, velocities, accelerations) -> tuple[np.ndarray, ...]:
    positions = np.atleast_2d(np.asarray(positions, dtype=float))
    velocities = np.atleast_2d(np.asarray(velocities, dtype=float))
    accelerations = np.atleast_2d(np.asarray(accelerations, dtype=float))
    shape = (positions.shape[0], robot.nv)
    for label, array in (("positions", positions), ("velocities", velocities), ("accelerations", accelerations)):
        if array.shape != shape:
            raise InvalidArgument(f"{label} must have shape {shape} (samples, joints), got {array.shape}")
        if not np.all(np.isfinite(array)):
            raise InvalidArgument(f"{label} must be finite (a NaN or inf was given)")
    return positions, velocities, accelerations


def regressor(robot: Robot, positions, velocities, accelerations, *, direction=None) -> np.ndarray:
    """``Y`` at each sample, shape ``(samples, nv, parameters)``: ``tau[k] = Y[k] @ parameter_vector(...)``.

    Args:
        robot: the arm (its reduced model; gravity as the model has it).
        positions: joint coordinates, ``(samples, nv)`` [rad or m] (angles for continuous joints).
        velocities: ``(samples, nv)`` [rad/s or m/s].
        accelerations: ``(samples, nv)`` [rad/s^2 or m/s^2].
        direction: the Coulomb column ``(samples, nv)`` in place of ``sgn(velocities)`` (the
            filtered sign, :func:`~scara_pin.identification.estimate.prepare`).

    Raises:
        InvalidArgument: wrong shapes or values that are not finite.
    """
    positions, velocities, accelerations = _coordinates_columns(robot, positions, velocities, accelerations)
    count, nv = positions.shape
    inertial = 10 * (robot.model.njoints - 1)
    out = np.zeros((count, nv, inertial + 4 * nv))
    model, data = robot.model, robot.model.createData()
    configurations = robot.configuration(positions)
    compute = pin.computeJointTorqueRegressor
    for k in range(count):
        out[k, :, :inertial] = compute(model, data, configurations[k], velocities[k], accelerations[k])
    joints = np.arange(nv)
    out[:, joints, inertial + joints] = accelerations
    out[:, joints, inertial + nv + joints] = velocities
    out[:, joints, inertial + 2 * nv + joints] = np.sign(velocities) if direction is None else direction
    out[:, joints, inertial + 3 * nv + joints] = 1.0
    return out


@dataclasses.dataclass(frozen=True)
class BaseParameters:
    """The independent combinations of an arm's parameters: ``beta = theta[independent] + K theta[dependent]``.

    Attributes:
        names: the full parameter vector's names (:func:`parameter_names`).
        independent: indices of the parameters each base parameter is led by.
        dependent: indices of the parameters folded into the base ones.
        combination: ``K``, shape ``(len(independent), len(dependent))``.
        tolerance: the pivoted QR's rank threshold, relative to the largest diagonal of ``R``.
    """

    names: tuple[str, ...]
    independent: np.ndarray
    dependent: np.ndarray
    combination: np.ndarray
    tolerance: float

    @property
    def size(self) -> int:
        """The number of base parameters."""
        return int(self.independent.size)

    def from_full(self, theta) -> np.ndarray:
        """The base parameters of a full parameter vector ``theta``."""
        theta = np.asarray(theta, dtype=float)
        if theta.shape[-1] != len(self.names):
            raise InvalidArgument(f"a full parameter vector has {len(self.names)} entries, got {theta.shape[-1]}")
        return theta[..., self.independent] + theta[..., self.dependent] @ self.combination.T

    def columns(self, full_regressor: np.ndarray) -> np.ndarray:
        """The base regressor: the independent columns of a full regressor (any leading shape)."""
        return full_regressor[..., self.independent]

    def matrix(self) -> np.ndarray:
        """The map from full to base parameters as a matrix ``(size, parameters)``."""
        out = np.zeros((self.size, len(self.names)))
        out[np.arange(self.size), self.independent] = 1.0
        out[:, self.dependent] = self.combination
        return out

    def labels(self, digits: int = 4) -> tuple[str, ...]:
        """Each base parameter written out: ``"Izz[joint1] + 0.0625 m[joint2] + armature[joint1]"``."""
        labels = []
        for row, lead in enumerate(self.independent):
            terms = [self.names[lead]]
            for column, index in enumerate(self.dependent):
                weight = self.combination[row, column]
                if weight != 0.0:
                    sign = "-" if weight < 0 else "+"
                    size = abs(weight)
                    factor = "" if abs(size - 1.0) < 10.0**-digits else f"{size:.{digits}g} "
                    terms.append(f"{sign} {factor}{self.names[index]}")
            labels.append(" ".join(terms))
        return tuple(labels)


def random_states(robot: Robot, count: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``count`` random ``(positions, velocities, accelerations)`` inside the position limits, for structure."""
    rng = np.random.default_rng(seed)
    lower = np.where(np.isfinite(robot.position_lower), robot.position_lower, -np.pi)
    upper = np.where(np.isfinite(robot.position_upper), robot.position_upper, np.pi)
    positions = rng.uniform(lower, upper, (count, robot.nv))
    return positions, rng.uniform(-2.0, 2.0, (count, robot.nv)), rng.uniform(-5.0, 5.0, (count, robot.nv))


def base_parameters(
    robot: Robot, *, samples: int | None = None, seed: int = 0, tolerance: float = 1e-8
) -> BaseParameters:
    """The base parameters of ``robot``'s regressor (with friction and armature columns), by pivoted QR.

    The regressor is stacked over random states (:func:`random_states`), its columns scaled to
    unit norm (the rank decision must not depend on units), and factored ``W P = Q R`` with
    column pivoting; the first ``r`` pivots, ``|R_ii| > tolerance |R_00|``, are independent.
    ``K`` solves ``W[:, dependent] = W[:, independent] K`` (exact to round-off: the dependence
    is structural).

    Args:
        robot: the arm.
        samples: random states (default ``max(100, 4 * parameters / nv)``).
        seed: their seed.
        tolerance: the rank threshold.
    """
    names = parameter_names(robot)
    count = samples if samples is not None else max(100, 4 * len(names) // robot.nv)
    stacked = regressor(robot, *random_states(robot, count, seed)).reshape(-1, len(names))
    norms = np.linalg.norm(stacked, axis=0)
    present = norms > 1e-12 * max(float(norms.max()), 1e-300)
    scaled = np.where(present, stacked / np.where(present, norms, 1.0), 0.0)
    _, r, pivots = scipy.linalg.qr(scaled, mode="economic", pivoting=True)
    diagonal = np.abs(np.diag(r))
    rank = int(np.sum(diagonal > tolerance * diagonal[0]))
    independent = np.sort(pivots[:rank])
    dependent = np.setdiff1d(np.arange(len(names)), independent)
    combination, *_ = np.linalg.lstsq(stacked[:, independent], stacked[:, dependent], rcond=None)
    combination[np.abs(combination) < 1e-10 * max(float(np.abs(combination).max(initial=0.0)), 1.0)] = 0.0
    return BaseParameters(names, independent, dependent, combination, tolerance)


def prismatic_mask(robot: Robot) -> np.ndarray:
    """True for the prismatic joints (their speeds and thresholds are in m, a tenth of the rad ones)."""
    return np.array([kind is JointKind.PRISMATIC for kind in robot.joint_kinds])
