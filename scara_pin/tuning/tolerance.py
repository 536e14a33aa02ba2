"""What the gains promise: the tracking tolerance of a layer, its stiffness, and friction's hold on it."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..robot import Robot
from ..trajectories import Trajectory
from .coverage import friction_allowance
from .envelope import FRICTION_BREAKAWAY_SHARE, FRICTION_COULOMB_SHARE, MODEL_ERROR, TOLERANCE_FLOOR, dynamics_envelope
from .loop import layer_stiffness
from .rules import rule_gains, stick_slip_lurch

__all__ = [
    "TOLERANCE_SHARE",
    "FrictionLimit",
    "friction_findings",
    "friction_limit",
    "layer_bound",
    "tracking_tolerance",
]


TOLERANCE_SHARE = 0.25
"""A stated tolerance above this share of a joint's move is reported before the run."""


def layer_bound(
    controller: str,
    robot: Robot,
    reference: Trajectory,
    parameters: dict,
    control_period: float,
    model_error: float = MODEL_ERROR,
):
    """The position bound of a sliding-mode law's boundary layer per joint [rad or m], or None.

    * ``vs``, ``vs-eq``: ``eps / k1`` (``|sigma| <= eps`` on a run that starts on the reference).
    * ``vs-implicit``: its layer in the predicted sigma is ``eps + (k1 T + k2) T h u0`` wide
      (:mod:`scara_pin.controllers.implicit`, per joint), so ``(eps + (k1 T + k2) T h u0) / k1``.
    * ``sta``: the ``vs-eq`` rule's ``eps / k1`` at the sign-flip bound: the same surface (``k1 = 0.05 / T``)
      and sampled loop rejecting the same unpredicted torque (a model-based law's), with no layer of its own.
    """
    if controller == "sta":  # the ideal loop: there the vs-eq rule is the sign-flip one, sta's surface
        parameters = rule_gains(
            "vs-eq",
            robot,
            reference,
            control_period,
            model_error,
            delay_ticks=0,
            actuator_lag=0.0,
            velocity_cutoff=None,
        )
        controller = "vs-eq"
    if "boundary_layer" not in parameters:
        return None
    k1, k2 = np.asarray(parameters["k1"], float), np.asarray(parameters["k2"], float)
    width = np.asarray(parameters["boundary_layer"], dtype=float) * np.ones(robot.nv)
    if controller == "vs-implicit":
        mobility = dynamics_envelope(robot, reference).mobility
        u0 = np.asarray(parameters["switching_gain"], dtype=float)
        width = width + (k1 * control_period + k2) * control_period * mobility * u0
    return width / k1


def tracking_tolerance(
    controller: str,
    robot: Robot,
    reference: Trajectory,
    parameters: dict,
    control_period: float,
    model_error: float = MODEL_ERROR,
):
    """The tracking tolerance a law's gains promise per joint: ``max(layer bound, TOLERANCE_FLOOR)``, or None.

    See :func:`layer_bound`; None for laws without a layer bound (the classical ones).
    """
    bound = layer_bound(controller, robot, reference, parameters, control_period, model_error)
    return None if bound is None else np.maximum(bound, TOLERANCE_FLOOR)


class FrictionLimit(NamedTuple):
    """What a joint's friction does to a sliding-mode law inside its layer (:func:`friction_limit`).

    Attributes:
        stiffness: the layer's position stiffness the loop allows [N m/rad or N/m].
        friction: the friction the joint must beat, breakaway plus viscous at the reference's peak
            speed (:func:`friction_allowance`) [N m or N].
        error: ``friction / stiffness``, the position error at which the layer's torque beats it;
            with ``vs-implicit``'s friction integral of rate ``R`` and deadband ``delta``, at most its
            stick-slip, ``delta + a (friction / R)^2 / 2 + 2 v_s (F_s - F_c) / R``: the reference's peak
            acceleration ``a`` for as long as the integral takes to break the joint free, then the lurch
            :func:`stick_slip_lurch` ``v_s`` while it unwinds the drop from breakaway to dry friction,
            out and back [rad or m].
    """

    stiffness: np.ndarray
    friction: np.ndarray
    error: np.ndarray


def friction_limit(
    controller: str, robot: Robot, reference: Trajectory, parameters: dict, control_period: float, friction=None
):
    """The error friction holds a sliding-mode law's joints at inside the layer, or None (no layer).

    Inside the boundary layer the law is a spring of :func:`layer_stiffness`; a joint whose friction
    exceeds the spring's force lags until the error reaches ``friction / stiffness``. Where the loop's
    lag limits the stiffness (:func:`loop_design`) and the joint is light against its effort limit,
    that is large; on the catalog and held-out arms it gives the realistic run's error on such joints
    within a factor 2 (``scripts/arm_table.py --light``).

    Args:
        controller: a sliding-mode law's name.
        robot: the controller's model.
        reference: the move.
        parameters: the law's gains (:meth:`~scara_pin.controllers.Controller.parameters`).
        control_period: ``T`` [s].
        friction: the plant's breakaway plus viscous drag at the reference's peak speed per joint
            [N m or N]; None: what ``--plant realistic`` puts in (:func:`friction_allowance`).
    """
    envelope = dynamics_envelope(robot, reference)
    stiffness = layer_stiffness(controller, parameters, envelope.mobility, control_period)
    if stiffness is None:
        return None
    if friction is None:
        friction = friction_allowance(robot.working_limits().effort, envelope.peak_velocity)
    friction = np.asarray(friction, dtype=float) * np.ones(robot.nv)
    error = friction / stiffness
    rate = np.asarray(parameters.get("integral_rate", 0.0), dtype=float) * np.ones(robot.nv)
    if np.any(rate > 0):
        # A friction integral ramps the torque at R once the error passes its deadband: the joint sticks
        # while the reference leaves rest at its peak acceleration a, for F / R (a lag of a (F / R)^2 / 2),
        # then breaks free and slips at the lurch speed while the integral unwinds the drop from breakaway
        # to dry friction at R, past the reference and back as much again (at most the spring's F / S).
        samples = reference.sample_many(np.linspace(0.0, reference.duration, 201))
        acceleration = np.abs(samples.a).max(axis=0)
        drop = (FRICTION_BREAKAWAY_SHARE - FRICTION_COULOMB_SHARE) * robot.working_limits().effort
        with np.errstate(divide="ignore"):
            per_rate = np.where(rate > 0, 1.0 / np.where(rate > 0, rate, 1.0), np.inf)
        deadband = np.asarray(parameters.get("integral_deadband", 0.0), dtype=float) * np.ones(robot.nv)
        breakaway = 0.5 * acceleration * (friction * per_rate) ** 2
        slip = 2.0 * stick_slip_lurch() * drop * per_rate
        error = np.minimum(error, deadband + breakaway + slip)
    return FrictionLimit(stiffness, friction, error)


def friction_findings(
    controller: str,
    robot: Robot,
    reference: Trajectory,
    parameters: dict,
    control_period: float,
    threshold: float = 0.05,
    friction=None,
) -> list[str]:
    """One line per joint that friction holds more than ``threshold`` off [rad or m] (:func:`friction_limit`)."""
    limit = friction_limit(controller, robot, reference, parameters, control_period, friction)
    if limit is None:
        return []
    return [
        f"joint {robot.joint_names[i]}: at a {control_period * 1e3:g} ms period the loop allows a layer stiffness "
        f"of {limit.stiffness[i]:.3g} (its inertia, the delay and the lag), against {limit.friction[i]:.3g} of "
        f"friction: expect it up to {limit.error[i]:.2g} behind on a plant with that friction"
        for i in np.flatnonzero(limit.error > threshold)
    ]
