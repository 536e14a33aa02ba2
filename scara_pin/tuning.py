"""Default gains: the paper's (23) for its SCARA, and documented rules for any other arm.

The rules use the arm's own dynamics sampled along the reference:

* ``m_i``: the largest diagonal entry ``H_ii(q)`` over the sampled configurations [kg m^2].
* ``h_i``: the largest ``(H(q)^-1)_ii`` over them, joint i's worst mobility [1/(kg m^2)].
* ``tau_ff_i``: the largest ``|H(q_d) a_d + C(q_d, v_d) v_d|`` along the reference, the torque
  beyond gravity that following it takes [N m or N].

Classical controllers (bandwidth ``omega`` = :data:`DEFAULT_BANDWIDTH`, critically damped):
``pd``/``pdg``: ``Kp = m omega^2``, ``Kd = 2 m omega``; ``pid`` adds ``Ki = 0.1 Kp omega``;
``ct``: ``Kp = omega^2``, ``Kd = 2 omega``. Where the arm's coupling makes ``T H(q)^-1 Kd`` exceed 1
(see below), ``Kp`` and ``Kd`` are scaled down together until it does not.

Sliding mode (``vs``), for arms other than the paper's. Inside the boundary layer the law is
a PD, ``u = -(u0/eps)(k1 e + k2 e') + G``: a velocity feedback of gain ``K = u0 k2 / eps`` and a
position feedback ``K k1 / k2``. Held for a period ``T``, one tick maps the velocity error by
``I - T H(q)^-1 K``: its eigenvalues flip sign once ``T H^-1 K`` passes 1 and grow past 2, and
the torque then chatters between ``+-u0`` (the paper's (23) reach 2.6 near ``q2 = 0``). So:

* ``k2 = 1`` and ``k1 = lambda = 0.05 / T`` (50 rad/s at 1 ms): on the surface the error decays
  by 5 % per tick, slow against the hold, and the layer's position stiffness is ``lambda K``.
* ``K_i`` proportional to ``1 / h_i`` (each joint's worst mobility), scaled so that the largest
  eigenvalue of ``T H(q)^-1 K`` over the sampled configurations is 1: the stiffest layer with
  no sign flip, a factor 2 from chattering.
* ``u0 = min(2 tau_ff + d max|G| + F + 0.05 effort, 0.9 effort - max|G|)``: twice the torque the
  motion needs plus the gravity the model mispredicts under a model error ``d``
  (:data:`MODEL_ERROR`, masses and inertias within +-30 %, or the scenario's ``model_error``),
  plus the friction allowance ``F``, inside the effort limit with the gravity compensation on top.
* ``eps = u0 k2 / K``.

The friction allowance (:func:`friction_allowance`, :func:`coupled_friction`): each joint's
breakaway :data:`FRICTION_BREAKAWAY_SHARE` (4.5 %) of its effort limit plus viscous drag of
:data:`FRICTION_VISCOUS_SHARE` (2 %) of it per rad/s at the reference's peak speed, what
``--plant realistic`` puts in; joint i covers its share of every joint's,
``max over samples of sum_j |(H^-1)_ij| F_j / (H^-1)_ii`` (the heavy joints' friction falls partly
on the light joints they carry). The effort limits are the working ones
(:meth:`scara_pin.Robot.working_limits`: placeholders such as 1e9 N m replaced by sensible values).

``vs-implicit``: the same ``u0``, but its layer is sized from a model of the sampled loop
(:func:`loop_design`, :func:`loop_radius`), not from the sign-flip bound. Its projection applies
the share ``rho = c T h u0 / (eps + c T h u0)`` of the one-tick (deadbeat) correction, ``c = k1 T + k2``,
so however thin ``eps`` its velocity gain stays below ``1 / (c T h)`` and its stiffness below
``k1 / (c T h)``: at the explicit rule's ``k1 = 0.05 / T`` that is ``0.05 H / T^2`` (2 N m/rad on the
SO-101's wrist roll, against 0.95 N m of friction), which is why thinner layers alone leave a light
joint off. The loop model (a rigid joint in ticks: the velocity the drive estimates, the law's
prediction through its delay, the torque's delay and first-order lag) gives, for the delay, lag and
velocity filter the rules are told (default: the realistic preset's, :data:`ASSUMED_DELAY_TICKS`,
:data:`ASSUMED_ACTUATOR_LAG`, :data:`ASSUMED_VELOCITY_CUTOFF`), the surface rate ``lambda T`` and the
share ``rho`` of the stiffest layer stable for plant inertias within :data:`LOOP_MARGIN` of the
model's lightest: on that loop ``k1 = 0.204 / T``, ``rho = 0.204``, a stiffness of ``0.035 H / T^2``
(twice the sign-flip rule's ``0.017``; without the lag and the filter the same model allows
``0.25 H / T^2``, without the delay too ``0.4``). Then ``eps = c T h u0 (1 / rho - 1)``. A scenario
tells the rules the loop its plant is (:meth:`scara_pin.scenario.Scenario.build_controller`: the
plant's delay, its largest torque lag, its velocity filter; the ideal plant: none of them). The
explicit laws keep the sign-flip rule: on the realistic loop it is not stable at the lightest
configuration (radius 1.035), their chattering, but the design that is (``lambda T = 0.17``,
``T K h = 0.15``) halves their stiffness through the coupling. Told the loop (measured on UR5, Panda,
Kinova, SO-101 and UR5e), it cut ``vs``'s realistic TV(u) 2.6-68x (UR5 7.0e4 to 1.5e3 N m) but not
``vs-eq``'s everywhere (Kinova 7.8e3 to 1.6e4), doubled both laws' lag on light joints (SO-101 wrist
roll 0.62 to 0.99 rad, UR5e wrist 3 0.21 to 0.40) and raised ``vs``'s ideal TV(u) 2-4x: ``vs`` is
left as it was; ``vs-eq`` takes it where its own loop is unstable (below).

``vs-implicit``'s friction integral (:mod:`scara_pin.controllers.implicit`):
no linear layer the loop allows beats the realistic preset's friction on a light joint, so on each
joint whose own allowance ``F`` over the layer's stiffness ``S`` exceeds :data:`TOLERANCE_FLOOR` the
law adds a relay integral of rate ``R = F /`` :data:`FRICTION_BUILD_TIME` bounded by ``B = F``, held
inside :data:`FRICTION_DEADBAND`. The paper's SCARA keeps its gains (23) and no integral.

Friction inside the layer (:func:`friction_limit`, :func:`friction_findings`): the layer is a spring
of :func:`layer_stiffness`; a joint whose friction ``F`` (breakaway and viscous drag at the peak
speed) exceeds the spring's force lags until ``e = F / S``. Where the loop limits ``S`` and the joint
is light against its effort limit (bare wrists: 1e5 rad/s^2 and more) that is large; on the held-out
arms it is the realistic run's error on such joints within a factor 2 (the layer alone). With the
friction integral, the estimate is its stick-slip (:class:`FrictionLimit`): on the held-out arms'
worst joints the runs show 0.47-1.8x it, all within 0.05 rad (README, light joints).

``vs-eq`` (model-based equivalent control) needs only to reject model error and friction: its
``u0 = min(d (tau_ff + max|G|) + F + 0.05 effort, 0.9 effort - max|G|)``, with the same ``K`` (so
a thinner layer where ``u0`` is smaller) where the loop it is told keeps the sign-flip layer stable
within :data:`LOOP_MARGIN` (the ideal loop: radius 0.95), else the loop's own design
(:func:`loop_design`; the realistic loop: ``lambda T = 0.17``, ``T K h = 0.15``). Its model term
cancels the dynamics, so the layer is the only feedback left: on the realistic loop the sign-flip
layer is unstable at the model's own inertia (radius 1.14), a plant heavier than its model (the
URDF's against a payload) damps it and an identified model does not. Measured
(``scripts/identify_control.py``, SCARA 2 kg, UR5 3 kg, Panda 1 kg): with the identified model the
largest error 2.1e-3 to 5.3e-4, 4.5e-3 to 7.2e-4, 6.8e-3 to 2.1e-3 rad, TV(u) 4-10x lower; with the
URDF's model 1.9e-3 to 4.1e-3, 5.0e-3 to 9.7e-3, 4.5e-3 to 7.5e-3 rad.

What the switching gain must cover (:func:`unpredicted_torque`): for ``vs``, whose model holds
only ``G``, the whole motion torque of a plant up to ``1 + d`` times heavier and the gravity
error, ``(1 + d) tau_ff + d max|G|``; for ``vs-eq``, ``d (tau_ff + max|G|)``; on a plant with
friction, its share of that plant's friction too. Where the effort room is smaller,
:func:`switching_coverage` says so before a run. With ``u0`` covering it, sigma stays in its
layer, and the position error stays within ``eps / k1`` (``|sigma| <= eps`` and
``sigma = k1 e + k2 e'`` give ``|e| <= eps / k1`` for a run that starts on the reference): the
error bound the tests hold the catalog arms to at plant masses x1.2 and x1.3.

The tracking tolerance the gains state (:func:`tracking_tolerance`, printed with each run, in the
result's metadata): that layer bound (for ``vs-implicit`` its wider implicit layer, for ``sta``
the ``vs-eq`` rule's), at least :data:`TOLERANCE_FLOOR`; a joint whose tolerance exceeds
:data:`TOLERANCE_SHARE` of its move is reported before the run. Inside the layer the law is a PD
of stiffness ``K k1`` with ``K`` at the sampled-loop bound, so a friction ``F`` holds a light
joint up to ``F / (K k1)`` off: about ``0.9 (effort / H) T^2`` under the realistic preset. Where
the effort limit is large against the joint's inertia (bare wrists: 1e5 rad/s^2 and more) that
is a large share of the move at a 1 ms period, and the warning says so; a faster control period
shrinks it as ``T^2``.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .errors import IncompleteModel, InvalidArgument
from .paper import PAPER_GAINS
from .robot import Robot
from .trajectories import Trajectory

__all__ = [
    "ASSUMED_ACTUATOR_LAG",
    "ASSUMED_DELAY_TICKS",
    "ASSUMED_VELOCITY_CUTOFF",
    "DEFAULT_BANDWIDTH",
    "DYNAMICS_SAMPLES",
    "FRICTION_BREAKAWAY_SHARE",
    "FRICTION_BUILD_TIME",
    "FRICTION_COULOMB_SHARE",
    "FRICTION_DEADBAND",
    "FRICTION_VISCOUS_SHARE",
    "LOOP_MARGIN",
    "MODEL_ERROR",
    "TOLERANCE_FLOOR",
    "TOLERANCE_SHARE",
    "Coverage",
    "DynamicsEnvelope",
    "FrictionLimit",
    "LoopDesign",
    "boundary_layer_contraction",
    "check_gravity_room",
    "coupled_friction",
    "default_gains",
    "dynamics_envelope",
    "friction_allowance",
    "friction_findings",
    "friction_limit",
    "is_paper_scara",
    "layer_bound",
    "layer_stiffness",
    "loop_design",
    "loop_radius",
    "rule_gains",
    "sampled_loop_gain",
    "stick_slip_lurch",
    "switching_coverage",
    "tracking_tolerance",
    "unpredicted_torque",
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


ASSUMED_DELAY_TICKS = 1
"""Computation delay the rules assume when not told the loop's [ticks]: the realistic preset's."""

ASSUMED_ACTUATOR_LAG = 1e-3
"""Torque lag the rules assume when not told the loop's [s]: the realistic preset's first-order lag."""

ASSUMED_VELOCITY_CUTOFF = 100.0
"""Velocity low-pass the rules assume when not told the loop's [Hz]: the realistic preset's drive."""

LOOP_MARGIN = 1.5
"""The designed loop stays stable for a plant inertia from ``1 / LOOP_MARGIN`` to ``LOOP_MARGIN`` times
the model's lightest: the +-30 % model error (``1 / 0.7 = 1.43``) with a little room."""

_MAX_DESIGN_DELAY = 20


class LoopDesign(NamedTuple):
    """The stiffest boundary layer a joint's sampled loop allows (:func:`loop_design`), dimensionless.

    Attributes:
        surface_rate: ``lambda T = k1 T / k2``, the surface's decay per tick.
        loop_gain: explicit laws: ``T K h``, the layer's velocity gain ``K = u0 k2 / eps`` times ``T``
            over the joint's lightest inertia ``1 / h``; ``vs-implicit``: ``rho``, the share of the
            one-tick (deadbeat) correction its projection applies, ``c T h u0 / (eps + c T h u0)``.
        stiffness: the layer's position stiffness times ``T^2 h`` (explicit ``lambda T x T K h``,
            implicit ``rho lambda T / (1 + lambda T)``).
    """

    surface_rate: float
    loop_gain: float
    stiffness: float


def loop_radius(
    implicit: bool,
    surface_rate: float,
    loop_gain: float,
    delay_ticks: int,
    lag_ticks: float,
    velocity_keep: float,
    inertia_ratio: float = 1.0,
) -> float:
    """Spectral radius of one tick of a joint's loop inside the boundary layer (linear; stable below 1).

    The joint is a rigid inertia (the model's, scaled by ``inertia_ratio`` for the plant) in units where
    the period and the model's inertia are 1. Each tick: the position is read, the velocity estimated
    as the drive does (``v <- a v + (1 - a) dq``, ``a = velocity_keep``), the law computes a torque, which
    acts ``delay_ticks`` later, held, through a first-order lag of ``lag_ticks`` periods (exactly
    integrated). The explicit law (``vs``, ``vs-eq``) is ``u = -g (lambda e + e')``; ``vs-implicit``
    first predicts through the torques in flight with the model (no lag: it is not told one) and
    applies ``-(g / c)(lambda e + c e')``, ``c = 1 + lambda`` (module doc of
    :mod:`scara_pin.controllers.implicit`), ``g = rho``.
    """
    size = 5 + delay_ticks  # q, v, lagged torque, velocity estimate, last position, torques in flight
    x = np.eye(size)
    q, v, torque, estimate, last = x[0], x[1], x[2], x[3], x[4]
    in_flight = [x[5 + i] for i in range(delay_ticks)]  # oldest first
    estimate = velocity_keep * estimate + (1.0 - velocity_keep) * (q - last)
    if implicit:
        predicted_q, predicted_v = q, estimate
        for command in in_flight:
            predicted_v = predicted_v + command
            predicted_q = predicted_q + predicted_v
        c = 1.0 + surface_rate
        command = -(loop_gain / c) * (surface_rate * predicted_q + c * predicted_v)
    else:
        command = -loop_gain * (surface_rate * q + estimate)
    acting = in_flight[0] if delay_ticks else command
    in_flight = [*in_flight[1:], command] if delay_ticks else []
    if lag_ticks > 0:
        decay = math.exp(-1.0 / lag_ticks)
        once = lag_ticks * -math.expm1(-1.0 / lag_ticks)  # integral of the decay over the tick
        twice = lag_ticks * (1.0 - once)  # its double integral
        new_q = q + v + (0.5 * acting + twice * (torque - acting)) / inertia_ratio
        new_v = v + (acting + once * (torque - acting)) / inertia_ratio
        new_torque = acting + decay * (torque - acting)
    else:
        new_q = q + v + 0.5 * acting / inertia_ratio
        new_v = v + acting / inertia_ratio
        new_torque = acting
    step = np.array([new_q, new_v, new_torque, estimate, q, *in_flight])
    return float(np.abs(np.linalg.eigvals(step)).max())


@functools.lru_cache(maxsize=64)
def loop_design(
    implicit: bool, delay_ticks: int, lag_ticks: float, velocity_keep: float, margin: float = LOOP_MARGIN
) -> LoopDesign:
    """The surface rate and layer gain of the stiffest layer stable within ``margin`` (:func:`loop_radius`).

    For a rigid joint the loop depends on ``K T h`` and ``lambda T`` only, so one design serves every
    joint: ``K = loop_gain / (T h)``, a stiffness ``stiffness / (T^2 h)`` that scales with the
    joint's inertia and with the inverse square of the period. Over 31 surface rates from 0.005 to 1
    per tick, the largest gain (by bisection) whose loop is stable for plant inertias of ``1 / margin``,
    1 and ``margin`` times the model's; the rate of the stiffest.

    Raises:
        InvalidArgument: a delay of more than 20 ticks (the rules do not model it), a negative lag,
            a velocity filter outside [0, 1), or a margin below 1.
    """
    if not 0 <= delay_ticks <= _MAX_DESIGN_DELAY:
        raise InvalidArgument(f"the gain rules model 0 to {_MAX_DESIGN_DELAY} ticks of delay, got {delay_ticks}")
    if not (math.isfinite(lag_ticks) and lag_ticks >= 0):
        raise InvalidArgument(f"the actuator lag must be >= 0 periods, got {lag_ticks}")
    if not 0 <= velocity_keep < 1:
        raise InvalidArgument(f"the velocity filter's pole must be in [0, 1), got {velocity_keep}")
    if not margin >= 1:
        raise InvalidArgument(f"the loop margin must be >= 1, got {margin}")
    ratios = (1.0 / margin, 1.0, margin)

    def stable(rate: float, gain: float) -> bool:
        return all(loop_radius(implicit, rate, gain, delay_ticks, lag_ticks, velocity_keep, r) < 1.0 for r in ratios)

    best = LoopDesign(0.0, 0.0, 0.0)
    for rate in np.geomspace(0.005, 1.0, 31):
        low, high = 0.0, 1.0 if implicit else 4.0  # rho <= 1: the projection corrects at most in one tick
        if stable(rate, high):
            low = high
        else:
            for _ in range(16):
                middle = 0.5 * (low + high)
                low, high = (middle, high) if stable(rate, middle) else (low, middle)
        stiffness = low * rate / (1.0 + rate) if implicit else low * rate
        if stiffness > best.stiffness:
            best = LoopDesign(float(rate), float(low), float(stiffness))
    return best


def _design_for(
    controller: str, control_period: float, delay_ticks: int, actuator_lag: float, velocity_cutoff: float | None
) -> LoopDesign:
    """:func:`loop_design` for a law (``vs-implicit`` or an explicit one) told this loop (units: s, Hz)."""
    keep = 0.0 if velocity_cutoff is None else math.exp(-2.0 * math.pi * velocity_cutoff * control_period)
    # Rounded so that loops equal to within 1e-6 share the cached design.
    lag_ticks = round(actuator_lag / control_period, 6)
    return loop_design(controller == "vs-implicit", int(delay_ticks), lag_ticks, round(keep, 6))


_SIGN_FLIP = LoopDesign(_SURFACE_RATE_PER_SAMPLE, _LOOP_GAIN, _SURFACE_RATE_PER_SAMPLE * _LOOP_GAIN)


def _equivalent_control_design(
    control_period: float, delay_ticks: int, actuator_lag: float, velocity_cutoff: float | None
) -> LoopDesign:
    """``vs-eq``'s layer: the sign-flip rule where the loop keeps it stable within the margin, else :func:`loop_design`.

    With its model term cancelling the dynamics, the layer is the only feedback left, and on a loop with
    a tick of delay or a torque lag the sign-flip rule's loop is unstable at the model's own inertia
    (radius 1.14 on the realistic preset's loop): it sits in a torque limit cycle, which a plant heavier
    than its model (the URDF's against a payload) damps and an accurate (identified) model does not.
    """
    keep = 0.0 if velocity_cutoff is None else math.exp(-2.0 * math.pi * velocity_cutoff * control_period)
    lag_ticks, keep = round(actuator_lag / control_period, 6), round(keep, 6)
    designed = loop_design(False, int(delay_ticks), lag_ticks, keep)  # first: it checks the loop's values
    return _SIGN_FLIP if _sign_flip_stable(int(delay_ticks), lag_ticks, keep) else designed


@functools.lru_cache(maxsize=64)
def _sign_flip_stable(delay_ticks: int, lag_ticks: float, velocity_keep: float) -> bool:
    """Whether the sign-flip rule's loop is stable for plant inertias within :data:`LOOP_MARGIN` of the model's."""
    loop = (delay_ticks, lag_ticks, velocity_keep)
    ratios = (1.0 / LOOP_MARGIN, 1.0, LOOP_MARGIN)
    return all(loop_radius(False, _SIGN_FLIP.surface_rate, _SIGN_FLIP.loop_gain, *loop, r) < 1.0 for r in ratios)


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
            gains = {
                "k1": k1.tolist(),
                "k2": k2.tolist(),
                "switching_gain": u0.tolist(),
                "boundary_layer": eps.tolist(),
            }
            limits = robot.working_limits()
            return {**gains, **_friction_integral(gains, envelope, limits.effort, limits.velocity, control_period)}
        else:
            velocity_gain = 1.0 / envelope.mobility  # the layer's K, scaled over the coupled sampled loop
            velocity_gain *= design.loop_gain / sampled_loop_gain(envelope, velocity_gain, control_period)
            eps = u0 * k2 / velocity_gain
        return {"k1": k1.tolist(), "k2": k2.tolist(), "switching_gain": u0.tolist(), "boundary_layer": eps.tolist()}
    from .controllers import CONTROLLERS

    if controller == "sta":
        return _super_twisting_rule(robot, reference, control_period, model_error)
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


def _friction_integral(gains: dict, envelope: DynamicsEnvelope, effort, velocity_limit, control_period: float) -> dict:
    """``vs-implicit``'s friction integral: on the joints whose layer alone friction holds off (module doc).

    A joint whose own friction allowance ``F`` (:func:`friction_allowance`) over the layer's stiffness
    ``S`` (:func:`layer_stiffness`) exceeds :data:`TOLERANCE_FLOOR` gets ``R = F / FRICTION_BUILD_TIME``
    and ``B = F``, with the deadband :data:`FRICTION_DEADBAND`; the others none: the layer holds their
    friction within 0.01 rad already, and an error from another cause (a fast move, the model's error)
    is not theirs to wind up. The joint's own allowance, not its coupled share (what ``u0`` covers):
    sized by the share, the integral hunted on the joint that carries the arm (Kinova Gen3 x1.2's
    joint 1, 0.21 rad off). Nor where breaking free (:func:`stick_slip_lurch`, above the reference's
    peak speed) would pass the joint's velocity limit: Kinova's wrists (0.84 rad/s) tripped the loop's
    velocity guard with it; without it they lag and the scenario's friction finding says by how much.
    """
    friction = friction_allowance(effort, envelope.peak_velocity)
    stiffness = layer_stiffness("vs-implicit", gains, envelope.mobility, control_period)
    room = envelope.peak_velocity + stick_slip_lurch() < np.asarray(velocity_limit, dtype=float)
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


TOLERANCE_FLOOR = 0.01
"""The smallest tracking tolerance the rules state [rad or m]: below it a realistic plant's sensing,
delay and breakaway friction move the error by up to about 6e-3 on the catalog arms."""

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


def layer_stiffness(controller: str, parameters: dict, mobility, control_period: float) -> np.ndarray | None:
    """The position stiffness of a sliding-mode law's boundary layer per joint [N m/rad or N/m], or None.

    Explicit laws (``vs``, ``vs-eq``): ``u0 k1 / eps`` (inside the layer ``u = -(u0 / eps) sigma``);
    ``vs-implicit``: ``u0 k1 / (eps + c T h u0)``, its layer in the predicted sigma, at the joint's
    worst mobility ``h`` (the lightest configuration). The reciprocal of ``layer_bound / u0``.
    """
    if "boundary_layer" not in parameters:
        return None
    k1, k2 = np.asarray(parameters["k1"], dtype=float), np.asarray(parameters["k2"], dtype=float)
    u0 = np.asarray(parameters["switching_gain"], dtype=float)
    width = np.asarray(parameters["boundary_layer"], dtype=float) * np.ones_like(u0)
    if controller == "vs-implicit":
        width = width + (k1 * control_period + k2) * control_period * np.asarray(mobility, dtype=float) * u0
    with np.errstate(divide="ignore"):
        return np.where(width > 0, u0 * k1 / np.where(width > 0, width, 1.0), np.inf)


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
