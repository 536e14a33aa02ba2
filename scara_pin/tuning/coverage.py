"""Whether a switching gain covers what the law cannot predict: model error, friction, coupling."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..robot import Robot
from ..trajectories import Trajectory
from .envelope import FRICTION_BREAKAWAY_SHARE, FRICTION_VISCOUS_SHARE, MODEL_ERROR, DynamicsEnvelope, dynamics_envelope

__all__ = [
    "Coverage",
    "boundary_layer_contraction",
    "coupled_friction",
    "friction_allowance",
    "switching_coverage",
    "unpredicted_torque",
]


class Coverage(NamedTuple):
    """What a switching gain covers, per joint (see :func:`switching_coverage`).

    Attributes:
        unpredicted: torque the law cannot predict under the model error [N m or N].
        switching_gain: ``u0`` [N m or N].
        covered: ``u0 >= unpredicted``.
    """

    unpredicted: np.ndarray
    switching_gain: np.ndarray
    covered: np.ndarray


def friction_allowance(effort, peak_velocity) -> np.ndarray:
    """The joint friction the sliding-mode rules cover: breakaway plus viscous at the peak speed [N m or N].

    ``effort (FRICTION_BREAKAWAY_SHARE + FRICTION_VISCOUS_SHARE |v|max)``: what the realistic plant
    (:func:`scara_pin.plant.realistic_rule`) puts on a joint of that effort limit moving at the
    reference's peak speed.
    """
    effort = np.asarray(effort, dtype=float)
    return effort * (FRICTION_BREAKAWAY_SHARE + FRICTION_VISCOUS_SHARE * np.asarray(peak_velocity, dtype=float))


def coupled_friction(envelope: DynamicsEnvelope, friction) -> np.ndarray:
    """Joint i's share of every joint's friction ``F``: ``max over samples of sum_j |(H^-1)_ij| F_j / (H^-1)_ii``.

    The switched term of joint i acts on sigma_i through ``(H^-1)_ii``, and joint j's friction
    through ``(H^-1)_ij``: on a coupled arm the heavy proximal joints' friction falls partly on
    the light joints they carry. At least ``F_i`` (equal to it on a decoupled arm) [N m or N].
    """
    friction = np.asarray(friction, dtype=float)
    inverses = envelope.inverse_inertias
    shares = np.abs(inverses) @ friction / np.diagonal(inverses, axis1=1, axis2=2)
    return shares.max(axis=0)


def unpredicted_torque(controller: str, envelope: DynamicsEnvelope, model_error: float, friction=0.0) -> np.ndarray:
    """The torque a sliding-mode law's switched term must supply under ``model_error`` (module doc).

    ``friction``: the joint friction to cover as well (:func:`friction_allowance`) [N m or N].
    """
    if controller in ("vs", "vs-implicit"):
        motion = (1.0 + model_error) * envelope.feedforward_torque + model_error * envelope.max_gravity
    else:
        motion = model_error * (envelope.feedforward_torque + envelope.max_gravity)
    return motion + friction


def switching_coverage(
    controller: str,
    robot: Robot,
    reference: Trajectory,
    switching_gain,
    model_error: float = MODEL_ERROR,
    friction=None,
) -> Coverage:
    """Whether ``switching_gain`` covers what ``controller`` cannot predict along ``reference``.

    Args:
        controller: ``vs``, ``vs-implicit`` or ``vs-eq``.
        robot: the controller's model.
        reference: the move.
        switching_gain: ``u0``, scalar or per joint [N m or N].
        model_error: relative error of masses and inertias to cover.
        friction: the plant's friction per joint at the reference's peak speed (breakaway plus
            viscous) [N m or N], shared through the coupling (:func:`coupled_friction`); None for a
            plant without friction.
    """
    envelope = dynamics_envelope(robot, reference)
    shares = 0.0 if friction is None else coupled_friction(envelope, friction)
    unpredicted = unpredicted_torque(controller, envelope, model_error, shares)
    u0 = np.asarray(switching_gain, dtype=float) * np.ones(robot.nv)
    return Coverage(unpredicted, u0, u0 >= unpredicted)


def boundary_layer_contraction(robot: Robot, q, velocity_gain, control_period: float) -> float:
    """Spectral radius of ``I - T H(q)^-1 diag(velocity_gain)`` at configuration ``q``.

    The velocity-error map of one held tick inside the boundary layer (the position term,
    ``T k1 / k2`` smaller, is left out). Below 1 the layer is reached and kept; above 1 the
    error grows with alternating sign until the law saturates at ``+-u0``: chattering.

    Args:
        robot: the plant.
        q: configuration (size nq).
        velocity_gain: ``u0 k2 / eps`` per joint [N m s/rad].
        control_period: the hold period ``T`` [s].
    """
    inverse = np.linalg.inv(robot.mass_matrix(q))
    step = np.eye(robot.nv) - control_period * inverse * np.asarray(velocity_gain, dtype=float)[None, :]
    return float(np.abs(np.linalg.eigvals(step)).max())
