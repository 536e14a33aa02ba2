"""Plant effects the paper left out: friction, actuator lag, sensing, computation delay.

Every effect is a small object with explicit state, written on arrays of shape ``(nv,)`` and
``(batch, nv)`` alike (elementwise numpy), so that one loop can step a batch of plants in
lockstep; the parts that need the arm's inertia (the coupled friction projection) take ``H``
per member. An effect that is off is ``None`` in :class:`~scara_pin.plant.plant.Plant` and
costs nothing.

Friction (:class:`JointFriction`): viscous + Coulomb + Stribeck,
``f(v) = b v + (Fc + (Fs - Fc) exp(-(v / vs)^2)) sgn(v)``, set-valued at ``v = 0`` where it is any
force in ``[-Fs, Fs]``. An explicit force at the integrator's stages would chatter around zero
velocity; instead, as time-stepping simulators do, the rigid body is stepped without friction to
a free velocity ``v_free``, and the velocity after the step solves ``H v' = f - b v - lambda``
over it (``f h = H (v_free - v0)``), ``lambda_i`` in ``F_i(v) [-1, 1]``, ``lambda_i = F_i sgn(v_i)``
where ``v_i != 0``. The viscous part is not left to that projection: with the RK4 integrator
it is integrated inside the rigid-body step (:meth:`~scara_pin.plant.rigid_body.RigidBodyPlant.step_damped`,
an integrating-factor RK4 whose stiff part ``-H^-1 B v`` flows exactly, :class:`ViscousFlow`),
second order on a coupled arm and exact on a single joint under a held torque at any ``b h / H``.
An implicit Euler step, ``(H + h B) v = H v_free``, under-damped light joints (a fifth of the
speed they shed in a millisecond), and damping after a frictionless step left a first-order
coupling error (an apparent 0.7 % of the SCARA's ``armature[joint2]`` at 1 ms); with the
semi-implicit Euler integrator the viscous flow still follows the step (:func:`viscous_step`).
The dry impulse then acts through the same step's mobility ``W``: per joint that is a
soft-thresholding (:func:`shrink`); coupled through ``H`` it is a small box problem in the
friction impulse, solved exactly by an active set (:func:`project_box_velocity`). Sticking is
then exact at any step: a joint whose free velocity the friction can cancel within the step
stops exactly. The Stribeck level ``F_i`` is taken at the step's starting velocity
(semi-implicit), so a joint at rest meets its full breakaway level. The velocity change is
applied as a constant force over the step, so positions move by ``h / 2 (v - v_free)`` more
(with viscous friction, by the share :meth:`ViscousFlow.position_share` gives: ``h / 2`` to
first order). What is exact:
a stuck joint's velocity is exactly zero, and on a single joint (or any joint whose frictionless
stage accelerations are equal) its position does not move by one bit. On a coupled arm the RK4
stages of a stuck joint see the other joints move, and with ``a1 ... a4`` its frictionless stage
accelerations the position still creeps by ``(h^2 / 12)(a1 - a4)`` a step (RK4's position update
``h v + h^2/6 (a1 + a2 + a3)`` less the ``h/2`` share of the velocity change
``h/6 (a1 + 2 a2 + 2 a3 + a4)``): about 4e-11 rad a tick at 1 ms on the 2-DOF SCARA, kept as it
is (taking the stuck joints' position from the projected velocity would change every realistic
number for a drift far below the encoder's 1.6e-5 rad resolution).
"""

from __future__ import annotations

import collections
import copy
import math
from collections.abc import Sequence

import numpy as np
import scipy.linalg
from scipy.linalg.lapack import dsygv as _dsygv

from ..boxqp import solve_box_qp, solve_spd
from ..errors import InvalidArgument
from ..estimation import FilteredDifference, VelocityEstimator, per_joint
from ..robot import Robot

__all__ = [
    "ActuatorLag",
    "ComputationDelay",
    "Encoder",
    "JointFriction",
    "ViscousFlow",
    "box_impulse",
    "phi1",
    "project_box_velocity",
    "shrink",
    "viscous_step",
]


def shrink(x: np.ndarray, threshold: np.ndarray) -> np.ndarray:
    """Soft-thresholding ``sgn(x) max(|x| - threshold, 0)``: the projection behind friction and relays."""
    return np.sign(x) * np.maximum(np.abs(x) - threshold, 0.0)


def phi1(x: np.ndarray) -> np.ndarray:
    """``(1 - e^(-x)) / x``, 1 at ``x = 0``: the share of a constant force's impulse a decay ``x`` keeps."""
    out = np.ones_like(x)
    np.divide(-np.expm1(-x), x, out=out, where=x > 0.0)
    return out


class ViscousFlow:
    """The flow of ``v' = a - A v``, ``A = H^-1 B``, over one plant step with ``H`` held: its viscous friction.

    Built from the generalised eigenvectors of ``B x = mu H x`` (``X' H X = I``, LAPACK's dsygv):
    ``e^(-A t) = X e^(-mu t) X' H`` and ``phi1(A t) H^-1 = X phi1(mu t) X'``, where
    ``phi1(x) = (1 - e^(-x)) / x``; the matrices a step needs (at ``h / 2`` and ``h``) are formed
    once. One arm's (``(nv,)`` vectors) or a batch's (rows of ``(batch, nv)``): either way the
    matrices are stacked, one arm being a batch of one, so a batch member's arithmetic is exactly
    its run's alone (stacked products apply the same kernel to every member).

    Args:
        inertia: ``H``, ``(nv, nv)`` or ``(batch, nv, nv)``, symmetric positive definite.
        viscous: ``b`` per joint (``B = diag(b)``, >= 0), ``(nv,)`` or ``(batch, nv)``.
        h: the step [s].
    """

    def __init__(self, inertia: np.ndarray, viscous: np.ndarray, h: float) -> None:
        self.single = inertia.ndim == 2
        stack = inertia[None] if self.single else inertia
        viscous = np.broadcast_to(np.asarray(viscous, dtype=float), stack.shape[:-1])
        pairs = [_generalised_eigen(b, H) for b, H in zip(viscous, stack, strict=True)]
        rates = np.array([rate for rate, _ in pairs])  # (batch, nv)
        vectors = np.array([vector for _, vector in pairs])  # (batch, nv, nv)
        transposed = np.swapaxes(vectors, -1, -2)
        weighted = transposed @ stack  # X' H = X^-1
        half_kept, kept = phi1(0.5 * h * rates), phi1(h * rates)
        scales = np.stack(
            [
                rates,  # A
                np.exp(-0.5 * h * rates),  # e^(-A h/2)
                0.5 * h * half_kept,  # (h/2) phi1(A h/2)
                np.exp(-h * rates),  # e^(-A h)
                h * kept,  # h phi1(A h)
                (h / 6.0) * (2.0 * half_kept + kept) / kept,  # the dry impulse's position share
            ],
            axis=1,
        )  # (batch, 6, nv)
        # X diag(s) X' H for every scale at once (one stacked product forms them all)
        matrices = (vectors[:, None] * scales[:, :, None, :]) @ weighted[:, None]
        self._rate, self._half_decay, self._half_gain, self._decay, self._gain, self._share = (
            matrices[:, k] for k in range(6)
        )
        self._mobility = (vectors * kept[:, None, :]) @ transposed  # W = phi1(A h) H^-1

    def _apply(self, matrix: np.ndarray, vector: np.ndarray) -> np.ndarray:
        stacked = vector[None] if self.single else vector
        out = (matrix @ stacked[..., None])[..., 0]
        return out[0] if self.single else out

    @property
    def mobility(self) -> np.ndarray:
        """``W = phi1(A h) H^-1``: an impulse ``p`` as a constant force over the step changes ``v(h)`` by ``-W p``."""
        return self._mobility[0] if self.single else self._mobility

    def half(self, velocity: np.ndarray, acceleration: np.ndarray) -> np.ndarray:
        """``v(h/2)`` from ``velocity`` under the held frictionless ``acceleration``: ``e^(-A t) v + t phi1(A t) a``."""
        return self._apply(self._half_decay, velocity) + self._apply(self._half_gain, acceleration)

    def full(self, velocity: np.ndarray, acceleration: np.ndarray) -> np.ndarray:
        """``v(h)``, as :meth:`half`."""
        return self._apply(self._decay, velocity) + self._apply(self._gain, acceleration)

    def rate(self, velocity: np.ndarray) -> np.ndarray:
        """``A v = H^-1 B v`` with this flow's ``H``."""
        return self._apply(self._rate, velocity)

    def push(self, impulse: np.ndarray) -> np.ndarray:
        """``W p``: what an impulse ``p`` as a constant force over the step takes off ``v(h)``."""
        return self._apply(self._mobility, impulse)

    def position_share(self, change: np.ndarray) -> np.ndarray:
        """The position change over the step of an impulse that changed ``v(h)`` by ``change``.

        By the same quadrature as :meth:`RigidBodyPlant.step_damped` takes of the stage
        velocities (``h/6 (v1 + 2 v2 + 2 v3 + v4)``): the impulse's share of the velocity is
        ``-(t phi1(A t) H^-1 p) / h`` at ``t``, so the position moves by
        ``(h/6) X r X' H change`` with ``r = (2 phi1(mu h / 2) + phi1(mu h)) / phi1(mu h)``
        (``h/2 change`` without viscous friction, as a constant force gives). A joint that a dry
        impulse holds at rest therefore does not move.
        """
        return self._apply(self._share, change)


def _generalised_eigen(viscous: np.ndarray, inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(mu, X)`` of ``diag(viscous) X = H X diag(mu)``, ``X' H X = I``; ``mu`` >= 0."""
    rates, vectors, info = _dsygv(np.diag(viscous), inertia)
    if info != 0:  # H not positive definite to working precision: the dense generalised solver
        rates, vectors = scipy.linalg.eigh(np.diag(viscous), inertia)
    return np.maximum(rates, 0.0), vectors  # >= 0 up to round-off (B is positive semidefinite)


def viscous_step(
    inertia: np.ndarray, viscous: np.ndarray, h: float, velocity: np.ndarray, free_velocity: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The exact step of ``H v' = f - B v`` over ``h``, ``f`` and ``H`` held, and what an impulse does to its end.

    Args:
        inertia: ``H`` (nv x nv, symmetric positive definite), held over the step.
        viscous: ``b`` per joint (``B = diag(b)``, >= 0).
        h: the step [s].
        velocity: ``v0``, the velocity at the start of the step.
        free_velocity: ``v_free``, the frictionless velocity at its end: ``f h = H (v_free - v0)``.

    Returns:
        ``(v_b, W)``: the velocity after the step with the viscous force,
        ``e^(-A h) v0 + phi1(A h) (v_free - v0)`` (:class:`ViscousFlow`), and the mobility ``W``
        (symmetric positive definite) with which a constant force of impulse ``p`` over the step
        changes it by ``-W p``. Without viscous friction ``v_b = v_free`` and ``W = H^-1``; per
        joint ``v_b`` decays exactly as ``e^(-b h / H)``, where an implicit Euler step
        ``v_free / (1 + b h / H)`` under-damps a light joint (``b h / H = 0.9`` kept 0.53 of its
        speed, not 0.41).
    """
    if not np.any(viscous > 0.0):
        return free_velocity, solve_spd(inertia, np.eye(free_velocity.size))
    flow = ViscousFlow(inertia, viscous, h)
    return flow.full(velocity, (free_velocity - velocity) / h), flow.mobility


def project_box_velocity(velocity: np.ndarray, mobility: np.ndarray, threshold: np.ndarray) -> np.ndarray:
    """Solve ``v = v_b - W p``, ``|p_i| <= c_i``, ``p_i = c_i sgn(v_i)`` where ``v_i != 0``.

    Args:
        velocity: ``v_b``, the velocity the step would reach without dry friction (nv).
        mobility: ``W`` (nv x nv, symmetric positive definite); both from :func:`viscous_step`.
        threshold: ``c = h F`` per joint, the friction impulse bound (>= 0).

    Returns:
        ``v``. The conditions on the impulse ``p`` are the optimality conditions of the box QP
        ``min 1/2 p' W p - p' v_b`` over ``|p_i| <= c_i`` (its gradient is ``-v``), solved exactly
        by :func:`~scara_pin.boxqp.solve_box_qp`. The joints whose impulse is inside its bound
        stick: their velocity is set to exactly zero. The usual case while the arm moves is
        tried first: every joint slides on the way it was going, ``p = c sgn(v_b)``; where the
        resulting ``v`` keeps those signs that is the (unique: ``W`` is positive definite) solution.
    """
    return box_impulse(velocity, mobility, threshold)[0]


def box_impulse(velocity: np.ndarray, mobility: np.ndarray, threshold: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`project_box_velocity`'s ``(v, p)``: the velocity and the dry impulse that gave it."""
    direction = np.sign(velocity)
    impulse = threshold * direction
    v = velocity - mobility @ impulse
    if (np.sign(v) == direction).all():  # consistent (a joint at zero with zero impulse included)
        return v, impulse
    impulse = solve_box_qp(mobility, -velocity, threshold)
    v = velocity - mobility @ impulse
    v[np.abs(impulse) < threshold] = 0.0  # inside its bound: stuck (a joint without friction slides freely)
    return v, impulse


class JointFriction:
    """Viscous + Coulomb + Stribeck joint friction, integrated by a velocity-level projection.

    Args:
        robot: the plant (its joints' count).
        viscous: ``b`` [N m s/rad or N s/m], >= 0.
        coulomb: ``Fc`` [N m or N], >= 0.
        static: ``Fs >= Fc``, the breakaway level [N m or N]; default ``Fc`` (no Stribeck dip).
        stribeck_velocity: ``vs`` [rad/s or m/s], > 0: how fast ``Fs`` decays to ``Fc``.
        coupled: solve the coupled box problem through ``H`` (True) or per joint with
            ``m_i = 1 / (H^-1)_ii`` (False, an approximation).
    """

    def __init__(
        self,
        robot: Robot,
        *,
        viscous=0.0,
        coulomb=0.0,
        static=None,
        stribeck_velocity=0.01,
        coupled: bool = True,
    ) -> None:
        nv = robot.nv
        self.viscous = per_joint("friction viscous", viscous, nv, positive=False)
        self.coulomb = per_joint("friction coulomb", coulomb, nv, positive=False)
        self.static = self.coulomb if static is None else per_joint("friction static", static, nv, positive=False)
        if np.any(self.static < self.coulomb):
            raise InvalidArgument(
                f"friction static {self.static.tolist()} must be >= coulomb {self.coulomb.tolist()} on every joint"
            )
        self.stribeck_velocity = per_joint("friction stribeck_velocity", stribeck_velocity, nv, positive=True)
        self.coupled = bool(coupled)

    @classmethod
    def stack(cls, members: Sequence[JointFriction]) -> JointFriction:
        """One friction for a batch: each member's parameters as a row of ``(batch, nv)`` arrays."""
        if len({member.coupled for member in members}) != 1:
            raise InvalidArgument("a batch's friction must be coupled on every member or on none")
        out = copy.copy(members[0])
        for name in ("viscous", "coulomb", "static", "stribeck_velocity"):
            setattr(out, name, np.array([getattr(member, name) for member in members]))
        return out

    @classmethod
    def from_urdf(cls, robot: Robot, **overrides) -> JointFriction:
        """Friction from the URDF's ``<dynamics damping friction>`` (viscous, Coulomb), then ``overrides``."""
        values = {"viscous": robot.joint_damping, "coulomb": robot.joint_friction, **overrides}
        return cls(robot, **values)

    @property
    def active(self) -> bool:
        """Whether any joint has friction."""
        return bool(np.any(self.viscous > 0) or np.any(self.coulomb > 0) or np.any(self.static > 0))

    def level(self, velocity: np.ndarray) -> np.ndarray:
        """The dry-friction level ``Fc + (Fs - Fc) exp(-(v / vs)^2)`` at ``velocity`` [N m or N]."""
        return self.coulomb + (self.static - self.coulomb) * np.exp(-((velocity / self.stribeck_velocity) ** 2))

    def force(self, velocity: np.ndarray) -> np.ndarray:
        """``f(v)`` for ``v != 0`` (0 where ``v = 0``: the set-valued part is the projection's)."""
        return self.viscous * velocity + self.level(velocity) * np.sign(velocity)

    def dry_step(
        self, velocity: np.ndarray, flow: ViscousFlow, h: float, start: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(v, p)``: the velocity after a step whose result without dry friction was ``velocity``, and the impulse.

        Args:
            velocity: the step's end velocity with the viscous friction and without the dry one.
            flow: the step's viscous flow (its mobility carries the impulse to the velocity).
            h: the step [s].
            start: the velocity at the start of the step (the Stribeck level is taken there).
        """
        threshold = h * self.level(start)
        mobility = flow.mobility
        if not self.coupled:  # per joint, through the mobility's diagonal (an approximation)
            share = np.diagonal(mobility, axis1=-2, axis2=-1)
            v = shrink(velocity, threshold * share)
            return v, (velocity - v) / share
        if velocity.ndim == 1:
            return box_impulse(velocity, mobility, threshold)
        pairs = [box_impulse(*row) for row in zip(velocity, mobility, threshold, strict=True)]
        return np.array([v for v, _ in pairs]), np.array([p for _, p in pairs])

    def project(self, inertia: np.ndarray, free_velocity: np.ndarray, h: float, velocity: np.ndarray) -> np.ndarray:
        """The velocity after a step of ``h`` [s] whose frictionless result was ``free_velocity``.

        The viscous flow follows the step (:func:`viscous_step`), then the dry impulse: for a
        rigid-body step that did not integrate the friction itself (the semi-implicit Euler
        plant; the RK4 plant integrates it inside its stages, :meth:`dry_step`).

        Args:
            inertia: ``H`` for the step.
            free_velocity: the step's end velocity without friction.
            h: the step [s].
            velocity: the velocity at the start of the step: the Stribeck level is taken there,
                so a joint at rest meets its full breakaway level ``Fs``.
        """
        threshold = h * self.level(velocity)
        if self.coupled:
            if free_velocity.ndim == 1:
                return project_box_velocity(*viscous_step(inertia, self.viscous, h, velocity, free_velocity), threshold)
            viscous = np.broadcast_to(self.viscous, free_velocity.shape)
            members = zip(inertia, viscous, velocity, free_velocity, threshold, strict=True)
            return np.array(
                [project_box_velocity(*viscous_step(H, b, h, v0, free), c) for H, b, v0, free, c in members]
            )
        mass = 1.0 / np.diagonal(np.linalg.inv(inertia), axis1=-2, axis2=-1)
        decay = h * self.viscous / mass
        kept = phi1(decay)
        return shrink(np.exp(-decay) * velocity + kept * (free_velocity - velocity), kept * threshold / mass)


class ActuatorLag:
    """First-order torque lag per joint: ``T tau' = tau_cmd - tau``, updated exactly.

    Over a plant step of ``h`` with the command held, ``tau(h) = tau_cmd + (tau0 - tau_cmd) e^(-h/T)``;
    the rigid body sees the step's mean torque ``tau_cmd + (tau0 - tau_cmd) (T/h)(1 - e^(-h/T))``
    (the exact impulse of the lagged torque over the step, held constant inside it).

    Args:
        robot: the plant.
        time_constant: ``T`` per joint [s], >= 0 (0: no lag on that joint).
    """

    def __init__(self, robot: Robot, time_constant) -> None:
        self.time_constant = per_joint("actuator time_constant", time_constant, robot.nv, positive=False)
        self.torque = np.zeros(robot.nv)
        self._coefficients: dict[float, tuple[np.ndarray, np.ndarray]] = {}

    @classmethod
    def stack(cls, members: Sequence[ActuatorLag]) -> ActuatorLag:
        """One lag for a batch: each member's time constants as a row."""
        out = copy.copy(members[0])
        out.time_constant = np.array([member.time_constant for member in members])
        out._coefficients = {}
        out.reset()
        return out

    def reset(self, torque=None) -> None:
        """Start from ``torque`` (default zero)."""
        self.torque = np.zeros_like(self.time_constant) if torque is None else np.array(torque, dtype=float)

    def coefficients(self, h: float) -> tuple[np.ndarray, np.ndarray]:
        """``(decay, mean_weight)`` for a step of ``h``: ``e^(-h/T)`` and ``(T/h)(1 - e^(-h/T))`` (kept per ``h``)."""
        known = self._coefficients.get(h)
        if known is None:
            known = self._coefficients[h] = self._compute_coefficients(h)
        return known

    def _compute_coefficients(self, h: float) -> tuple[np.ndarray, np.ndarray]:
        lag = self.time_constant
        # expm1, not 1 - exp: a lag far longer than the step leaves 1 - e^(-h/T) ~ h/T, which the
        # subtraction rounds to 0 (then the mean weight would be 0, as if there were no lag).
        with np.errstate(divide="ignore", over="ignore", under="ignore"):
            ratio = np.where(lag > 0, h / np.where(lag > 0, lag, 1.0), np.inf)  # 0 lag: no memory of tau0
            decay = np.exp(-ratio)
            # ratio 0 (h/T underflowed): the torque does not move within the step, the weight is 1.
            mean = np.where(ratio > 0, -np.expm1(-ratio) / np.where(ratio > 0, ratio, 1.0), 1.0)
            mean = np.where(lag > 0, mean, 0.0)
        return decay, mean

    def step(self, command: np.ndarray, decay: np.ndarray, mean: np.ndarray) -> np.ndarray:
        """Advance one plant step under ``command``; return the torque the rigid body sees."""
        offset = self.torque - command
        applied = command + offset * mean
        self.torque = command + offset * decay
        return applied


class Encoder:
    """What the controller measures: quantised (and optionally noisy) positions, estimated velocities.

    Position: rounded to the encoder's resolution ``2 pi / counts`` [rad] (revolute) or
    ``1 / counts`` [m] (prismatic, counts per metre), plus Gaussian noise of ``noise`` [rad or m]
    from a seeded generator. Velocity: as a drive computes it from the measured positions, by a
    :mod:`scara_pin.estimation` estimator, the one a control loop would use on the robot. The
    default is the backward difference over the control period, low-pass filtered (first order,
    cutoff ``velocity_cutoff`` [Hz]: ``v <- a v + (1 - a) dq / T`` with ``a = exp(-2 pi fc T)``;
    :class:`~scara_pin.estimation.FilteredDifference`); with ``velocity_cutoff=None`` the
    difference is used as it is.

    Args:
        robot: the plant (joint kinds choose rad or m).
        counts: counts per revolution (revolute, continuous) or per metre (prismatic), >= 1.
        noise: position noise standard deviation per joint [rad or m], >= 0.
        velocity_cutoff: [Hz], > 0, or None: the default estimator's low-pass.
        seed: seed of the noise generator.
        velocity_estimator: the estimator for ``robot``'s joints; default the filtered difference.

    Raises:
        InvalidArgument: both ``velocity_cutoff`` and ``velocity_estimator`` (the cutoff belongs
            to the default estimator), or an estimator for another joint count.
    """

    def __init__(
        self,
        robot: Robot,
        *,
        counts,
        noise=0.0,
        velocity_cutoff: float | None = None,
        seed: int = 0,
        velocity_estimator: VelocityEstimator | None = None,
    ) -> None:
        nv = robot.nv
        counts = per_joint("sensor counts", counts, nv, positive=True)
        if np.any(counts < 1.0):  # fewer than one count a revolution (metre) measures nothing: resolution 2 pi / 0
            raise InvalidArgument(
                f"sensor counts must be >= 1 per revolution (per metre for prismatic joints), got {counts.tolist()}"
            )
        prismatic = np.array([kind.value == "prismatic" for kind in robot.joint_kinds])
        self.resolution = np.where(prismatic, 1.0 / counts, 2.0 * math.pi / counts)
        self.noise = per_joint("sensor noise", noise, nv, positive=False)
        if velocity_estimator is None:
            try:
                velocity_estimator = FilteredDifference.for_robot(robot, cutoff=velocity_cutoff)
            except InvalidArgument:
                raise InvalidArgument(
                    f"sensor velocity_cutoff must be a number > 0 [Hz] or None, got {velocity_cutoff!r}"
                ) from None
        elif velocity_cutoff is not None:
            raise InvalidArgument("give the encoder a velocity_cutoff or a velocity_estimator, not both")
        elif not isinstance(velocity_estimator, VelocityEstimator) or velocity_estimator.nv != nv:
            raise InvalidArgument(f"the encoder's velocity_estimator must be a VelocityEstimator for {nv} joints")
        self.velocity_estimator = velocity_estimator
        self.velocity_cutoff = None if velocity_cutoff is None else float(velocity_cutoff)
        self.seed = int(seed)
        self._seeds = [self.seed]
        self.reset()

    @classmethod
    def stack(cls, members: Sequence[Encoder]) -> Encoder:
        """One encoder for a batch: each member's resolution, noise and estimator as a row, each its own noise."""
        out = copy.copy(members[0])
        out.resolution = np.array([member.resolution for member in members])
        out.noise = np.array([member.noise for member in members])
        out.velocity_estimator = type(members[0].velocity_estimator).stack(
            [member.velocity_estimator for member in members]
        )
        out._seeds = [member.seed for member in members]
        out.reset()
        return out

    def reset(self, position=None) -> None:
        """Restart the noise generator and the velocity estimate (at rest at ``position``)."""
        self._fine = bool(np.any(self.resolution < 1e-290))  # counts so fine that rounding may overflow
        self._rngs = [np.random.default_rng(seed) for seed in self._seeds]
        self.velocity_estimator.reset(None if position is None else self.quantise(np.asarray(position, float)))

    def quantise(self, position: np.ndarray) -> np.ndarray:
        """Positions rounded to the encoder's counts (exact where a count is below a double's spacing)."""
        if not self._fine:
            return np.round(position / self.resolution) * self.resolution
        # Past ~1e290 counts the division may overflow; there the reading is the position itself.
        with np.errstate(over="ignore", invalid="ignore"):
            counted = np.round(position / self.resolution) * self.resolution
        return np.where(np.isfinite(counted), counted, position)

    def measure(self, position: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
        """``(measured position, estimated velocity)`` from the true joint coordinates."""
        measured = self.quantise(position)
        if np.any(self.noise > 0):
            if measured.ndim == 1:
                draw = self._rngs[0].standard_normal(measured.shape)
            else:  # each member's own stream, drawn as its run alone draws it
                draw = np.array([rng.standard_normal(measured.shape[1]) for rng in self._rngs])
            measured = measured + self.noise * draw
        # measured is this call's own array; a plant gone non-finite is the simulation's to report
        return measured, self.velocity_estimator.update_unchecked(measured, period)


class ComputationDelay:
    """The torque computed at tick k acts from tick k + ticks (a queue of the torques pushed; zeros before).

    ``nv``: the torque's size, or its shape (``(batch, nv)`` for a batch).
    """

    def __init__(self, ticks: int, nv: int | tuple[int, ...]) -> None:
        if isinstance(ticks, bool) or not isinstance(ticks, (int, np.integer)) or ticks < 0:
            raise InvalidArgument(f"delay must be a whole number of ticks >= 0, got {ticks!r}")
        self.ticks = int(ticks)
        self._nv = nv
        self.reset()

    def reset(self) -> None:
        """Empty the buffer (zero torque for the first ``ticks`` ticks)."""
        # Only the torques pushed so far are kept: a delay longer than the run (1e12 ticks) costs
        # what the run's ticks cost, and no torque ever comes out.
        self._buffer: collections.deque[np.ndarray] = collections.deque()

    def push(self, torque: np.ndarray) -> np.ndarray:
        """Store this tick's torque; return the one that acts now."""
        if self.ticks == 0:
            return torque
        buffer = self._buffer
        buffer.append(torque)
        if len(buffer) > self.ticks:
            return buffer.popleft()
        return np.zeros(self._nv)
