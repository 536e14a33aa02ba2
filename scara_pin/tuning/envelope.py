"""The arm's dynamics sampled along a reference, and the constants every gain rule shares."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..robot import Robot
from ..trajectories import Trajectory

__all__ = [
    "DEFAULT_BANDWIDTH",
    "DYNAMICS_SAMPLES",
    "FRICTION_BREAKAWAY_SHARE",
    "FRICTION_COULOMB_SHARE",
    "FRICTION_VISCOUS_SHARE",
    "MODEL_ERROR",
    "TOLERANCE_FLOOR",
    "DynamicsEnvelope",
    "dynamics_envelope",
    "sampled_loop_gain",
]


DEFAULT_BANDWIDTH = 20.0
"""Closed-loop bandwidth of the classical controllers' default gains [rad/s]."""

DYNAMICS_SAMPLES = 41
"""Instants of the reference, evenly spaced from start to end, at which the rules sample the dynamics."""

FRICTION_BREAKAWAY_SHARE = 0.045
"""Breakaway friction the sliding-mode rules cover, as a share of each joint's effort limit."""

FRICTION_VISCOUS_SHARE = 0.02
"""Viscous friction the rules cover, as a share of the effort limit per rad/s (per m/s) of speed."""

FRICTION_COULOMB_SHARE = 0.03
"""Dry (sliding) friction of the realistic preset, as a share of the effort limit: below the breakaway,
so a joint that breaks free lurches (:func:`stick_slip_lurch`)."""

_LOOP_GAIN = 1.0
_SURFACE_RATE_PER_SAMPLE = 0.05
MODEL_ERROR = 0.3
"""Default model error the sliding-mode gains cover: masses and inertias within +-30 %."""


class DynamicsEnvelope(NamedTuple):
    """Bounds of the arm's dynamics along a reference (see the module docstring).

    Attributes:
        inertia_diagonal: ``m_i``, largest ``H_ii`` [kg m^2 or kg].
        mobility: ``h_i``, largest ``(H^-1)_ii``.
        inverse_inertias: ``H(q)^-1`` at each sample, shape (samples, nv, nv).
        feedforward_torque: ``tau_ff_i``.
        max_gravity: largest ``|G_i(q_d)|``.
        peak_velocity: largest ``|v_d,i|`` along the reference [rad/s or m/s].
    """

    inertia_diagonal: np.ndarray
    mobility: np.ndarray
    inverse_inertias: np.ndarray
    feedforward_torque: np.ndarray
    max_gravity: np.ndarray
    peak_velocity: np.ndarray


def dynamics_envelope(robot: Robot, reference: Trajectory) -> DynamicsEnvelope:
    """Sample the robot's dynamics at evenly spaced instants of ``reference``."""
    samples = reference.sample_many(np.linspace(0.0, reference.duration, DYNAMICS_SAMPLES))
    inertia_diagonal = np.zeros(robot.nv)
    inverses = []
    feedforward = np.zeros(robot.nv)
    gravity = np.zeros(robot.nv)
    speed = np.zeros(robot.nv)
    for coords, velocity, acceleration in zip(samples.q, samples.v, samples.a, strict=True):
        q = robot.configuration(coords)
        inertia = robot.mass_matrix(q)
        inertia_diagonal = np.maximum(inertia_diagonal, np.diag(inertia))
        inverses.append(np.linalg.inv(inertia))
        g = pin.computeGeneralizedGravity(robot.model, robot.data, q)
        tau = pin.rnea(robot.model, robot.data, q, velocity, acceleration) - g
        feedforward = np.maximum(feedforward, np.abs(tau))
        gravity = np.maximum(gravity, np.abs(g))
        speed = np.maximum(speed, np.abs(velocity))
    inverse_inertias = np.array(inverses)
    mobility = np.max(np.diagonal(inverse_inertias, axis1=1, axis2=2), axis=0)
    return DynamicsEnvelope(inertia_diagonal, mobility, inverse_inertias, feedforward, gravity, speed)


def sampled_loop_gain(envelope: DynamicsEnvelope, velocity_gain: np.ndarray, control_period: float) -> float:
    """Worst spectral radius of ``T H(q)^-1 diag(velocity_gain)`` over the sampled configurations.

    Inside the boundary layer the sliding-mode law is a velocity feedback of gain
    ``u0 k2 / eps``; held for a period ``T``, the velocity error maps by ``I - T H^-1 K``.
    Above 1 that map flips sign every tick, above 2 it grows: the torque then chatters between
    the switching limits.
    """
    products = control_period * envelope.inverse_inertias * velocity_gain[None, None, :]
    return float(max(np.abs(np.linalg.eigvals(p)).max() for p in products))


TOLERANCE_FLOOR = 0.01
"""The smallest tracking tolerance the rules state [rad or m]: below it a realistic plant's sensing,
delay and breakaway friction move the error by up to about 6e-3 on the catalog arms."""
