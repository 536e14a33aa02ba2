"""Excitation moves for identification: finite Fourier series from rest to rest, optimised for the regressor.

:class:`FourierExcitation` is a :class:`~scara_pin.trajectories.Trajectory` like any move:
per joint ``j``, with ``w = 2 pi f`` the base frequency and ``k = 1 .. H`` the harmonics,

``q_j(t) = center_j + sum_k S_jk sin(k w t) + C_jk (cos(k w t) - 1)``,

so ``q(0) = center`` and the motion repeats every ``1 / f``. Rest at the ends (and at every whole
period) is two linear conditions per joint, ``v(0) = w sum_k k S_jk = 0`` and
``a(0) = -w^2 sum_k k^2 C_jk = 0``; :func:`rest_projection` enforces them on any coefficients.

:func:`design_excitation` chooses the coefficients that minimise the condition number of the
base regressor (:mod:`scara_pin.identification.regressor`, friction and armature columns
included) sampled along one period, as Swevers et al. (1997) do. Each candidate is first scaled to
fill the joint limits it is allowed (a share of the position range around the centre, of the
velocity limit and of an acceleration limit), so the search only chooses the shape; the nominal
model's torque along the samples must stay within a share of the working effort limits (a
penalty in the search). The result is then checked as any move by the project's feasibility code
(:func:`scara_pin.feasibility.effort_demand` on the nominal model, every millisecond) and shrunk
in amplitude until it fits.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from ..errors import InvalidArgument, InvalidReference
from ..feasibility import EFFORT_SHARE, effort_demand
from ..robot import Robot, is_real_number
from ..trajectories import Reference, Trajectory
from ..trajectories.base import _times
from ._threads import single_thread
from .regressor import BaseParameters, base_parameters, parameter_vector, prismatic_mask, regressor

__all__ = ["ExcitationDesign", "FourierExcitation", "design_excitation", "rest_projection"]


def _harmonics(count: int) -> np.ndarray:
    return np.arange(1, count + 1, dtype=float)


def rest_projection(sine: np.ndarray, cosine: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The nearest coefficients (least change, per joint) that start and end at rest.

    Removes from each joint's sine row its component along ``k`` (so ``sum k S_k = 0``) and
    from its cosine row its component along ``k^2`` (so ``sum k^2 C_k = 0``).
    """
    sine, cosine = np.array(sine, dtype=float), np.array(cosine, dtype=float)
    k = _harmonics(sine.shape[-1])
    sine -= np.outer(sine @ k / (k @ k), k)
    k2 = k * k
    cosine -= np.outer(cosine @ k2 / (k2 @ k2), k2)
    return sine, cosine


class FourierExcitation(Trajectory):
    """A periodic finite Fourier series move that starts and ends at rest on ``center``.

    Args:
        center: joint coordinates at the start and the end, size nv [rad or m].
        sine: ``S``, shape ``(nv, harmonics)`` [rad or m].
        cosine: ``C``, shape ``(nv, harmonics)`` [rad or m].
        base_frequency: ``f`` [Hz], > 0; the period is ``1 / f``.
        periods: whole periods the move lasts (>= 1).
        robot: if given, the centre must be inside its limits.

    Raises:
        InvalidReference: shapes, a coefficient that is not finite, ``f <= 0``, or coefficients
            that do not start at rest (see :func:`rest_projection`).
    """

    def __init__(self, center, sine, cosine, base_frequency: float, *, periods: int = 1, robot: Robot | None = None):
        super().__init__(center, center, robot)
        sine, cosine = np.array(sine, dtype=float), np.array(cosine, dtype=float)
        if sine.ndim != 2 or sine.shape != cosine.shape or sine.shape[0] != self.nv or sine.shape[1] < 1:
            raise InvalidReference(
                f"sine and cosine must have shape ({self.nv}, harmonics), got {sine.shape} and {cosine.shape}"
            )
        if not (np.all(np.isfinite(sine)) and np.all(np.isfinite(cosine))):
            raise InvalidReference("Fourier coefficients must be finite")
        if not (is_real_number(base_frequency) and 0 < base_frequency < math.inf):
            raise InvalidReference(f"base_frequency must be a finite number > 0 [Hz], got {base_frequency!r}")
        if isinstance(periods, bool) or not isinstance(periods, int) or periods < 1:
            raise InvalidReference(f"periods must be a whole number >= 1, got {periods!r}")
        k = _harmonics(sine.shape[1])
        scale = max(float(np.abs(sine).max()), float(np.abs(cosine).max()), 1e-300)
        if np.abs(sine @ k).max() > 1e-9 * scale * k.sum() or np.abs(cosine @ (k * k)).max() > 1e-9 * scale * (k @ k):
            raise InvalidReference(
                "the excitation does not start at rest: needs sum_k k S_jk = 0 and sum_k k^2 C_jk = 0 per joint "
                "(scara_pin.identification.rest_projection gives the nearest coefficients that do)"
            )
        self.sine, self.cosine = sine, cosine
        self.sine.flags.writeable = False
        self.cosine.flags.writeable = False
        self.base_frequency = float(base_frequency)
        self.periods = periods
        self._duration = periods / self.base_frequency

    @property
    def duration(self) -> float:
        """``periods / base_frequency`` [s]."""
        return self._duration

    @property
    def harmonics(self) -> int:
        """The number of harmonics ``H``."""
        return int(self.sine.shape[1])

    def sample_many(self, times) -> Reference:
        """The reference at each of ``times`` [s]; before 0 and after the end, at rest on the centre."""
        times = _times(times)
        inside = ((times >= 0.0) & (times < self.duration))[:, None]
        w = 2.0 * math.pi * self.base_frequency
        kw = w * _harmonics(self.harmonics)
        phase = np.outer(np.where(inside[:, 0], times, 0.0), kw)  # (N, H)
        sin, cos = np.sin(phase), np.cos(phase)
        q = self._start + sin @ self.sine.T + (cos - 1.0) @ self.cosine.T
        v = (cos * kw) @ self.sine.T - (sin * kw) @ self.cosine.T
        a = -(sin * kw**2) @ self.sine.T - (cos * kw**2) @ self.cosine.T
        return Reference(np.where(inside, q, self._start), np.where(inside, v, 0.0), np.where(inside, a, 0.0))


class ExcitationDesign(NamedTuple):
    """What :func:`design_excitation` found.

    Attributes:
        trajectory: the optimised move.
        condition_before: the base regressor's condition number of the starting guess (scaled into the limits).
        condition_after: that of the optimised move.
        evaluations: how many candidates the search evaluated.
        seconds: how long the design took (wall clock) [s].
        peak_effort_share: the nominal model's peak torque on the final move, share of each working limit.
        base: the base parameters the condition number is of.
    """

    trajectory: FourierExcitation
    condition_before: float
    condition_after: float
    evaluations: int
    seconds: float
    peak_effort_share: np.ndarray
    base: BaseParameters


def _per_joint(name: str, value, nv: int) -> np.ndarray:
    array = np.asarray(value, dtype=float) * np.ones(nv)
    if array.shape != (nv,) or not np.all(np.isfinite(array)) or np.any(array <= 0):
        raise InvalidArgument(f"{name} must be a number or {nv} numbers, finite and > 0, got {value!r}")
    return array


def default_center(robot: Robot) -> np.ndarray:
    """The middle of each bounded joint's range (0 for continuous joints)."""
    lower, upper = robot.position_lower, robot.position_upper
    bounded = np.isfinite(lower) & np.isfinite(upper)
    return np.where(bounded, 0.5 * (np.where(bounded, lower, 0) + np.where(bounded, upper, 0)), 0.0)


def design_excitation(
    robot: Robot,
    *,
    base_frequency: float = 0.1,
    harmonics: int = 5,
    periods: int = 1,
    center=None,
    position_share: float = 0.8,
    max_excursion: float = 1.2,
    velocity_share: float = 0.8,
    acceleration_limit=10.0,
    effort_share: float = EFFORT_SHARE,
    samples: int = 100,
    max_evaluations: int = 3000,
    seed: int = 0,
    progress: Callable[[int, float], None] | None = None,
) -> ExcitationDesign:
    """A Fourier excitation for ``robot`` with a well-conditioned base regressor, inside its limits.

    Args:
        robot: the arm (its nominal model: the limits, and the torque the move may need).
        base_frequency: ``f`` [Hz]; the move lasts ``periods / f``.
        harmonics: ``H``.
        periods: whole periods the move repeats (averaging noise; the design is of one).
        center: the rest configuration (default :func:`default_center`).
        position_share: share of the distance from the centre to each position limit the move may use.
        max_excursion: largest excursion from the centre [rad] (a tenth of it in m for prismatic joints).
        velocity_share: share of each velocity limit (the working ones).
        acceleration_limit: per joint [rad/s^2] (a tenth of it in m/s^2 for prismatic joints).
        effort_share: share of each working effort limit the nominal torque may need.
        samples: points per period the condition number is taken on.
        max_evaluations: the search's budget of candidates.
        seed: the starting guess's seed.
        progress: called with ``(evaluations, best condition number)`` about every 100 evaluations.

    Raises:
        InvalidArgument: a bad argument, or no move of this shape fits the limits (gravity alone
            needs more than the effort share at the centre, say).
    """
    nv = robot.nv
    if not (is_real_number(base_frequency) and 0 < base_frequency < math.inf):
        raise InvalidArgument(f"base_frequency must be a finite number > 0 [Hz], got {base_frequency!r}")
    if isinstance(periods, bool) or not isinstance(periods, int) or periods < 1:
        raise InvalidArgument(f"periods must be a whole number >= 1, got {periods!r}")
    for name, value in (("position_share", position_share), ("velocity_share", velocity_share)):
        if not (is_real_number(value) and 0 < value <= 1):
            raise InvalidArgument(f"{name} must be a number in (0, 1], got {value!r}")
    if not (is_real_number(effort_share) and 0 < effort_share <= 1):
        raise InvalidArgument(f"effort_share must be a number in (0, 1], got {effort_share!r}")
    if isinstance(harmonics, bool) or not isinstance(harmonics, int) or harmonics < 2:
        raise InvalidArgument(
            f"harmonics must be a whole number >= 2 (one is used up by the rest conditions), got {harmonics!r}"
        )
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 10:
        raise InvalidArgument(f"samples must be a whole number >= 10, got {samples!r}")
    started = time.perf_counter()
    unit = np.where(prismatic_mask(robot), 0.1, 1.0)
    center = default_center(robot) if center is None else np.asarray(center, dtype=float)
    if center.shape != (nv,) or not np.all(np.isfinite(center)):
        raise InvalidArgument(f"center must be {nv} finite joint coordinates, got {center!r}")
    lower, upper = robot.position_lower, robot.position_upper
    if np.any((center < lower) | (center > upper)):
        raise InvalidArgument(f"center {center.tolist()} is outside the position limits")
    room_up = np.minimum(position_share * (upper - center), max_excursion * unit)
    room_down = np.minimum(position_share * (center - lower), max_excursion * unit)
    if np.any(room_up <= 0) or np.any(room_down <= 0):
        stuck = [robot.joint_names[i] for i in np.flatnonzero((room_up <= 0) | (room_down <= 0))]
        raise InvalidArgument(f"the centre leaves joints {stuck} no room to move both ways; give another center")
    velocity_limit = velocity_share * robot.working_limits().velocity
    acceleration = _per_joint("acceleration_limit", acceleration_limit, nv) * unit
    effort = robot.working_limits().effort
    base = base_parameters(robot)
    theta = parameter_vector(robot)
    period = 1.0 / float(base_frequency)
    times = np.arange(samples) * (period / samples)
    w = 2.0 * math.pi * base_frequency
    kw = w * _harmonics(harmonics)
    phase = np.outer(times, kw)
    sin, cos = np.sin(phase), np.cos(phase)
    evaluations = 0
    best_value = math.inf
    best_x = np.zeros(2 * nv * harmonics)

    def shaped(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Coefficients from the search variables, at rest at the ends, scaled to fill the kinematic limits."""
        sine, cosine = rest_projection(
            x[: nv * harmonics].reshape(nv, harmonics), x[nv * harmonics :].reshape(nv, harmonics)
        )
        excursion = sin @ sine.T + (cos - 1.0) @ cosine.T
        velocity = (cos * kw) @ sine.T - (sin * kw) @ cosine.T
        accel = -(sin * kw**2) @ sine.T - (cos * kw**2) @ cosine.T
        with np.errstate(divide="ignore"):
            fill = np.min(
                [
                    room_up / np.maximum(excursion.max(axis=0), 1e-12),
                    room_down / np.maximum(-excursion.min(axis=0), 1e-12),
                    velocity_limit / np.maximum(np.abs(velocity).max(axis=0), 1e-12),
                    acceleration / np.maximum(np.abs(accel).max(axis=0), 1e-12),
                ],
                axis=0,
            )
        fill = fill[:, None]
        return sine * fill, cosine * fill, center + excursion * fill.T, velocity * fill.T, accel * fill.T

    def objective(x: np.ndarray) -> float:
        nonlocal evaluations, best_value, best_x
        _, _, q, v, a = shaped(x)
        full = regressor(robot, q, v, a)
        stacked = base.columns(full).reshape(-1, base.size)
        singular = np.linalg.svd(stacked, compute_uv=False)
        condition = singular[0] / max(singular[-1], 1e-300)
        torque = full @ theta
        # 3 % inside the share: the samples here are sparser than the feasibility check's milliseconds.
        excess = np.maximum(np.abs(torque).max(axis=0) / effort - 0.97 * effort_share, 0.0)
        value = math.log(condition) + 1e4 * float(np.sum(excess**2))
        evaluations += 1
        if value < best_value:
            best_value, best_x = value, x.copy()
        if progress is not None and evaluations % 100 == 0:
            progress(evaluations, math.exp(best_value))
        return value

    rng = np.random.default_rng(seed)
    weight = np.tile(np.repeat(1.0 / _harmonics(harmonics)[None, :], nv, 0).ravel(), 2)  # smooth starts
    with single_thread():
        # Random starts, then a (1+1) evolution strategy with the 1/5 success rule: the objective
        # is only piecewise smooth (the fill factor is a minimum over limits), where finite-difference
        # gradients stall.
        starts = [rng.standard_normal(weight.size) * weight for _ in range(max(1, min(20, max_evaluations // 10)))]
        values = [objective(x) for x in starts]
        current = starts[int(np.argmin(values))]
        value = min(values)
        condition_before = _condition(robot, base, *shaped(starts[0])[2:])
        step = 0.3
        while evaluations < max_evaluations:
            if step < 1e-3:  # converged here: a fresh, wide step from the best (restarts find other basins)
                step = 0.3
            size = float(np.sqrt(np.mean(current**2)))
            candidate = current + step * size * rng.standard_normal(current.size)
            trial = objective(candidate)
            if trial <= value:
                current, value, step = candidate, trial, step * 1.5
            else:
                step *= 1.5**-0.25
    sine, cosine, *_ = shaped(best_x)
    trajectory = FourierExcitation(center, sine, cosine, base_frequency, periods=periods, robot=robot)
    share = effort_demand(robot, trajectory).share
    for _ in range(40):  # the feasibility check samples every millisecond; shrink until it fits
        if np.all(share <= effort_share):
            break
        sine, cosine = 0.95 * sine, 0.95 * cosine
        trajectory = FourierExcitation(center, sine, cosine, base_frequency, periods=periods, robot=robot)
        share = effort_demand(robot, trajectory).share
    else:
        worst = robot.joint_names[int(np.argmax(share))]
        raise InvalidArgument(
            f"no excitation of this shape fits {effort_share:.0%} of the effort limits: joint {worst} needs "
            f"{share.max():.0%} even at a fifth of the amplitude (gravity at the centre?); give another center"
        )
    q_final = trajectory.sample_many(times)
    condition_after = _condition(robot, base, q_final.q, q_final.v, q_final.a)
    return ExcitationDesign(
        trajectory, condition_before, condition_after, evaluations, time.perf_counter() - started, share, base
    )


def _condition(robot: Robot, base: BaseParameters, q, v, a) -> float:
    stacked = base.columns(regressor(robot, q, v, a)).reshape(-1, base.size)
    singular = np.linalg.svd(stacked, compute_uv=False)
    return float(singular[0] / max(singular[-1], 1e-300))
