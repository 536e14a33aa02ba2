"""A model of the sampled loop (delay, torque lag, velocity filter) and the stiffest layer it keeps stable."""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np

from ..errors import InvalidArgument
from .envelope import _LOOP_GAIN, _SURFACE_RATE_PER_SAMPLE

__all__ = [
    "ASSUMED_ACTUATOR_LAG",
    "ASSUMED_DELAY_TICKS",
    "ASSUMED_VELOCITY_CUTOFF",
    "LOOP_MARGIN",
    "LoopDesign",
    "layer_stiffness",
    "loop_design",
    "loop_radius",
]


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


def layer_stiffness(controller: str, parameters: dict, mobility, control_period: float) -> np.ndarray | None:
    """The position stiffness of a sliding-mode law's boundary layer per joint [N m/rad or N/m], or None.

    Explicit laws (``vs``, ``vs-eq``): ``u0 k1 / eps`` (inside the layer ``u = -(u0 / eps) sigma``);
    ``vs-implicit``: ``u0 k1 / (eps + c T h u0)``, its layer in the predicted sigma, at the joint's
    worst mobility ``h`` (the lightest configuration). The reciprocal of ``layer_bound / u0``.
    ``sta``: its deadbeat spring ``k1 / ((k1 T + k2) T h)``: where the model predicts sliding, the
    command is the acceleration ``nu = -sigma_free / ((k1 T + k2) T)`` that zeroes the predicted sigma
    (:mod:`scara_pin.controllers.super_twisting`), a torque ``H nu``.
    """
    if controller == "sta":
        k1, k2 = np.asarray(parameters["k1"], dtype=float), np.asarray(parameters["k2"], dtype=float)
        return k1 / ((k1 * control_period + k2) * control_period * np.asarray(mobility, dtype=float))
    if "boundary_layer" not in parameters:
        return None
    k1, k2 = np.asarray(parameters["k1"], dtype=float), np.asarray(parameters["k2"], dtype=float)
    u0 = np.asarray(parameters["switching_gain"], dtype=float)
    width = np.asarray(parameters["boundary_layer"], dtype=float) * np.ones_like(u0)
    if controller == "vs-implicit":
        width = width + (k1 * control_period + k2) * control_period * np.asarray(mobility, dtype=float) * u0
    with np.errstate(divide="ignore"):
        return np.where(width > 0, u0 * k1 / np.where(width > 0, width, 1.0), np.inf)
