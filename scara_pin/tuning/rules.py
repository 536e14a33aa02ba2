"""The gain rules: the paper's (23) for its SCARA, and a rule per law for any other arm."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import IncompleteModel, InvalidArgument
from ..paper import PAPER_GAINS
from ..robot import Robot
from ..trajectories import Trajectory
from .coverage import coupled_friction, friction_allowance
from .envelope import (
    _LOOP_GAIN,
    _SURFACE_RATE_PER_SAMPLE,
    DEFAULT_BANDWIDTH,
    FRICTION_BREAKAWAY_SHARE,
    FRICTION_COULOMB_SHARE,
    FRICTION_VISCOUS_SHARE,
    MODEL_ERROR,
    TOLERANCE_FLOOR,
    DynamicsEnvelope,
    dynamics_envelope,
    sampled_loop_gain,
)
from .loop import (
    _SIGN_FLIP,
    ASSUMED_ACTUATOR_LAG,
    ASSUMED_DELAY_TICKS,
    ASSUMED_VELOCITY_CUTOFF,
    _design_for,
    _equivalent_control_design,
    layer_stiffness,
)

__all__ = [
    "FRICTION_BUILD_TIME",
    "FRICTION_DEADBAND",
    "STA_RATE_WINDOW",
    "check_gravity_room",
    "default_gains",
    "is_paper_scara",
    "rule_gains",
    "stick_slip_lurch",
]


def is_paper_scara(robot: Robot) -> bool:
    """True for the paper's 2-DOF SCARA (catalog name ``scara``)."""
    return robot.name == "scara" and robot.joint_names == ("joint1", "joint2") and robot.source == "generated"


def check_gravity_room(robot: Robot, envelope: DynamicsEnvelope) -> np.ndarray:
    """The effort room ``0.9 effort - max|G|`` per joint, the working effort (:meth:`Robot.working_limits`).

    Raises:
        IncompleteModel: some joint cannot hold the arm against gravity within 90 % of its effort.
    """
    room = 0.9 * robot.working_limits().effort - envelope.max_gravity
    if np.any(room <= 0):
        weak = [robot.joint_names[i] for i in np.flatnonzero(room <= 0)]
        raise IncompleteModel(
            f"{robot.name}: joints {weak} cannot hold the arm against gravity within 90% of their effort limit"
        )
    return room


def default_gains(
    controller: str,
    robot: Robot,
    reference: Trajectory,
    control_period: float,
    model_error: float = MODEL_ERROR,
    *,
    delay_ticks: int = ASSUMED_DELAY_TICKS,
    actuator_lag: float = ASSUMED_ACTUATOR_LAG,
    velocity_cutoff: float | None = ASSUMED_VELOCITY_CUTOFF,
) -> dict:
    """Gains for ``controller`` by the rules of this module.

    The gains follow the model they are given: with an identified model (a scenario's ``model``,
    ``--model``; :func:`scara_pin.identification.apply_model`), the rules read its inertias,
    gravity and armature, so they change with what was identified; they are not kept as tuned on
    the URDF's model. Gains given explicitly (a scenario's ``gains``) stay as given.

    Args:
        controller: a name of :data:`scara_pin.controllers.CONTROLLERS`.
        robot: the controller's model (identified or the URDF's).
        reference: the motion to follow (the rules sample it).
        control_period: the controller's sampling period [s].
        model_error: relative error of the model's masses and inertias the switching gain covers.
        delay_ticks: the loop's computation delay [ticks] (default: the realistic preset's).
        actuator_lag: the drive's first-order torque lag [s] (default: the realistic preset's).
        velocity_cutoff: the drive's velocity low-pass [Hz], None for none (default: the realistic
            preset's). These three set the sliding-mode layer's stiffness (:func:`loop_design`).

    Raises:
        IncompleteModel: the arm cannot hold itself against gravity within 90 % of its limits.
        InvalidArgument: unknown controller name, or a loop the rules do not model.
    """
    if controller in ("vs", "vs-implicit") and is_paper_scara(robot):
        return {key: list(value) for key, value in PAPER_GAINS.items()}
    check_gravity_room(robot, dynamics_envelope(robot, reference))  # every law, whatever its rule
    return rule_gains(
        controller,
        robot,
        reference,
        control_period,
        model_error,
        delay_ticks=delay_ticks,
        actuator_lag=actuator_lag,
        velocity_cutoff=velocity_cutoff,
    )


def rule_gains(
    controller: str,
    robot: Robot,
    reference: Trajectory,
    control_period: float,
    model_error: float = MODEL_ERROR,
    *,
    delay_ticks: int = ASSUMED_DELAY_TICKS,
    actuator_lag: float = ASSUMED_ACTUATOR_LAG,
    velocity_cutoff: float | None = ASSUMED_VELOCITY_CUTOFF,
) -> dict:
    """Gains for ``controller`` by this module's rules, for any arm (the paper's SCARA too).

    Arguments and errors as for :func:`default_gains`.
    """
    envelope = dynamics_envelope(robot, reference)
    omega = DEFAULT_BANDWIDTH
    m = envelope.inertia_diagonal
    if controller in ("pd", "pdg", "pid"):
        kp, kd = m * omega**2, 2 * m * omega
        # The same sampled-data bound as the sliding-mode layer: T H^-1 Kd must not flip sign.
        scale = min(1.0, _LOOP_GAIN / sampled_loop_gain(envelope, kd, control_period))
        kp, kd = scale * kp, scale * kd
        if controller == "pid":
            return {"kp": kp.tolist(), "ki": (0.1 * kp * omega).tolist(), "kd": kd.tolist()}
        return {"kp": kp.tolist(), "kd": kd.tolist()}
    if controller == "ct":
        return {"kp": [omega**2] * robot.nv, "kd": [2 * omega] * robot.nv}
    if controller in ("vs", "vs-eq", "vs-implicit"):
        if controller == "vs-implicit":
            design = _design_for(controller, control_period, delay_ticks, actuator_lag, velocity_cutoff)
        elif controller == "vs-eq":
            design = _equivalent_control_design(control_period, delay_ticks, actuator_lag, velocity_cutoff)
        else:
            # vs keeps the sign-flip bound (T H^-1 K = 1, 5 % a tick) on every loop: the loop design
            # halves its chattering on a realistic loop but doubles its lag on light joints (module doc).
            design = _SIGN_FLIP
        k1 = np.full(robot.nv, design.surface_rate / control_period)
        k2 = np.ones(robot.nv)
        effort = robot.working_limits().effort
        room = check_gravity_room(robot, envelope)
        friction = coupled_friction(envelope, friction_allowance(effort, envelope.peak_velocity))
        if controller in ("vs", "vs-implicit"):
            wanted = 2.0 * envelope.feedforward_torque + model_error * envelope.max_gravity
        else:
            wanted = model_error * (envelope.feedforward_torque + envelope.max_gravity)
        u0 = np.minimum(wanted + friction + 0.05 * effort, room)
        if controller == "vs-implicit":
            # Its layer in the predicted sigma is eps + c T h u0 wide (controllers/implicit.py): the share
            # rho of the one-tick correction it applies is c T h u0 / (eps + c T h u0).
            c = k1 * control_period + k2
            eps = c * control_period * envelope.mobility * u0 * (1.0 / design.loop_gain - 1.0)
        else:
            velocity_gain = 1.0 / envelope.mobility  # the layer's K, scaled over the coupled sampled loop
            velocity_gain *= design.loop_gain / sampled_loop_gain(envelope, velocity_gain, control_period)
            eps = u0 * k2 / velocity_gain
        gains = {"k1": k1.tolist(), "k2": k2.tolist(), "switching_gain": u0.tolist(), "boundary_layer": eps.tolist()}
        return {**gains, **_friction_integral(controller, gains, envelope, robot, control_period)}
    from ..controllers import CONTROLLERS

    if controller == "sta":
        gains = _super_twisting_rule(robot, reference, control_period, model_error)
        envelope = dynamics_envelope(robot, reference)
        return {**gains, **_friction_integral(controller, gains, envelope, robot, control_period)}
    raise InvalidArgument(f"no gain rule for controller '{controller}'; known: {', '.join(CONTROLLERS)}")


FRICTION_BUILD_TIME = 0.05
"""``vs-implicit``'s friction integral ramps a joint's breakaway-plus-drag allowance in this long [s]."""

FRICTION_DEADBAND = 0.005
"""Position error below which ``vs-implicit``'s friction integral holds [rad or m]: half the
:data:`TOLERANCE_FLOOR`, what sensing and delay move the error by; a joint without friction stays inside it."""


def stick_slip_lurch() -> float:
    """How much faster than its reference a joint moves when it breaks free [rad/s or m/s].

    At breakaway the torque holds the breakaway friction; sliding, the friction falls to the dry
    share plus the viscous drag, so the joint (light: it gets there within a tick) moves at
    ``(breakaway - dry) / viscous`` share of its effort: 0.75 rad/s whatever the effort, under the
    realistic preset's friction.
    """
    return (FRICTION_BREAKAWAY_SHARE - FRICTION_COULOMB_SHARE) / FRICTION_VISCOUS_SHARE


def _friction_integral(
    controller: str, gains: dict, envelope: DynamicsEnvelope, robot: Robot, control_period: float
) -> dict:
    """A sliding-mode law's friction integral: on the joints whose layer alone friction holds off.

    Every sliding-mode law carries it (:mod:`scara_pin.controllers.friction_integral`). A joint whose
    own friction allowance ``F`` (:func:`friction_allowance`) over the law's layer stiffness ``S``
    (:func:`layer_stiffness`) exceeds :data:`TOLERANCE_FLOOR` gets ``R = F / FRICTION_BUILD_TIME``
    and ``B = F``, with the deadband :data:`FRICTION_DEADBAND`; the others none: the layer holds their
    friction within 0.01 rad already, and an error from another cause (a fast move, the model's error)
    is not theirs to wind up. The joint's own allowance, not its coupled share (what ``u0`` covers):
    sized by the share, the integral hunted on the joint that carries the arm (Kinova Gen3 x1.2's
    joint 1, 0.21 rad off under ``vs-implicit``). Nor where breaking free (:func:`stick_slip_lurch`,
    above the reference's peak speed) would pass the joint's velocity limit: Kinova's wrists
    (0.84 rad/s) tripped the loop's velocity guard with it; without it they lag and the scenario's
    friction finding says by how much.
    """
    limits = robot.working_limits()
    friction = friction_allowance(limits.effort, envelope.peak_velocity)
    stiffness = layer_stiffness(controller, gains, envelope.mobility, control_period)
    room = envelope.peak_velocity + stick_slip_lurch() < np.asarray(limits.velocity, dtype=float)
    held = (friction / stiffness > TOLERANCE_FLOOR) & room
    return {
        "integral_rate": np.where(held, friction / FRICTION_BUILD_TIME, 0.0).tolist(),
        "integral_bound": np.where(held, friction, 0.0).tolist(),
        "integral_deadband": np.where(held, FRICTION_DEADBAND, 0.0).tolist(),
    }


STA_RATE_WINDOW = 0.02
"""Window over which the rule measures the rate of the torque the law must reject [s]."""


def _super_twisting_rule(robot: Robot, reference: Trajectory, control_period: float, model_error: float) -> dict:
    """Moreno and Osorio's gains for the rate ``L`` of the acceleration the law cannot predict.

    ``sta`` commands accelerations (``u = G + H nu``), so its disturbance is what its model
    leaves out, in acceleration: ``a_d + H^-1 C v`` along the reference (the motion, for a plant
    up to ``1 + d`` times heavier) and ``d H^-1 G`` (the gravity error).
    ``L_i = ((1 + d) max |A_i(t + W) - A_i(t)| + d max |B_i(t + W) - B_i(t)| + F_i h_i) / W``,
    with those two sampled along the reference, ``W`` = :data:`STA_RATE_WINDOW` (the LSPB's
    acceleration steps spread over it) and ``F h`` the friction allowance (:func:`friction_allowance`)
    through the joint's worst mobility ``h``: an acceleration that appears within a window as the
    joint breaks away, at
    least 1; ``alpha = 1.5 sqrt(L)``, ``beta = 1.1 L``; the surface as the ``vs`` rule's
    (``k1 = 0.05 / T``, ``k2 = 1``). The law is told its loop's delay (``delay_ticks``) and
    predicts through it.
    """
    times = np.arange(0.0, reference.duration + STA_RATE_WINDOW, STA_RATE_WINDOW / 4)
    samples = reference.sample_many(times)
    motion, gravity, inverses = [], [], []
    data = robot.model.createData()
    for coords, velocity, acceleration in zip(samples.q, samples.v, samples.a, strict=True):
        q = robot.configuration(coords)
        inverse = np.linalg.inv(robot.mass_matrix(q))
        g = pin.computeGeneralizedGravity(robot.model, data, q)
        coriolis = pin.nonLinearEffects(robot.model, data, q, velocity) - g
        motion.append(acceleration + inverse @ coriolis)
        inverses.append(inverse)
        gravity.append(inverse @ g)
    lag = 4  # samples per window
    motion_array, gravity_array = np.array(motion), np.array(gravity)
    rate = np.abs(motion_array[lag:] - motion_array[:-lag]).max(axis=0)
    gravity_rate = np.abs(gravity_array[lag:] - gravity_array[:-lag]).max(axis=0)
    # Friction: an acceleration of up to F_i h_i (the joint's allowance through its worst mobility),
    # which appears within a window when the joint breaks away or reverses. Through the coupling,
    # |H^-1| F, the rate is as accurate on the catalog arms and chatters 1.2-2x more (Kinova: TV(u)
    # 6.2e5 against 5.1e5 N m, joint 1 saturated 20 % of the run against 1.5 %).
    effort = robot.working_limits().effort
    allowance = friction_allowance(effort, np.abs(samples.v).max(axis=0))
    friction = allowance * np.max([np.diag(inverse) for inverse in inverses], axis=0)
    bound = np.maximum(((1 + model_error) * rate + model_error * gravity_rate + friction) / STA_RATE_WINDOW, 1.0)
    return {
        "k1": [_SURFACE_RATE_PER_SAMPLE / control_period] * robot.nv,
        "k2": [1.0] * robot.nv,
        "alpha": (1.5 * np.sqrt(bound)).tolist(),
        "beta": (1.1 * bound).tolist(),
    }
