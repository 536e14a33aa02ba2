"""Estimating an arm's parameters from a recorded move: filtering, least squares, physical consistency.

The filter (:class:`ZeroPhaseFilter`): the logged positions and the torque that acted are both
low-passed by the same Butterworth filter run forwards and backwards (:func:`scipy.signal.filtfilt`:
zero phase, the magnitude response squared, order ``2 n``), then velocities and accelerations are
central differences (:func:`numpy.gradient`) of the filtered positions. Filtering the torque
alike keeps the equation ``tau = Y(q, v, a) theta`` consistent on the low-passed signals (the
filter is linear; the regressor's nonlinearity in ``q, v`` is slow at the excitation's frequencies).
One column is not slow: the Coulomb column ``sgn(v)`` steps at every reversal, where the torque
that balanced it was smeared by the filter over tens of milliseconds. That column is therefore
filtered too (parallel filtering: ``filter(sgn(v))``, the same filter on both sides of the
equation), which took the SCARA's armature error from 5 % to 3 % on the realistic plant.
The first and last ``edge`` seconds, where the filter's start-up transients sit, are dropped.

Rows: each sample gives one equation per joint. Joint ``j``'s equation is dropped where
``|v_j|`` is below ``velocity_threshold`` (0.1 rad/s, 0.01 m/s): there the real friction has a
breakaway (Stribeck) part the identified form ``viscous v + coulomb sgn(v) + offset`` does not
have, and at rest (sticking) its torque is anything within the breakaway level. The filtered
torque carries that friction into the neighbouring samples too, as far as the filter reaches
(:meth:`ZeroPhaseFilter.reach`: where its impulse response stays above 1 % of its peak, 0.09 s
at 20 Hz), so the equations within ``guard`` (default that reach) of a dropped sample are dropped
as well. The held-out validation keeps every moving sample (``guard = 0``).

Estimators on the base regressor ``W`` (:class:`~scara_pin.identification.regressor.BaseParameters`):
:func:`least_squares` (ordinary, and weighted by each joint's residual variance as Gautier's
two-step method does), each parameter's standard deviation from ``sigma^2 (W' W)^-1``; and
:func:`consistent_estimate`, the full parameters nearest the data with every body's 4 x 4
pseudo-inertia positive semidefinite (Wensing, Kim and Slotine 2017) and friction and armature
non-negative, a semidefinite program solved by cvxpy with Clarabel (the ``identify`` extra).
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np
import scipy.linalg
import scipy.ndimage
import scipy.signal

from ..errors import InvalidArgument, InvalidLog, MissingDependency, NotIdentifiable
from ..robot import Robot, is_real_number
from .regressor import BaseParameters, prismatic_mask, regressor

__all__ = [
    "IdentificationData",
    "LeastSquares",
    "MotionLog",
    "ZeroPhaseFilter",
    "check_excited",
    "consistent_estimate",
    "data_regressor",
    "least_squares",
    "prepare",
    "pseudo_inertia",
]

MINIMUM_SAMPLES = 50
"""A log shorter than this (after the filter's edges) is refused as truncated."""

SOLVER_TOLERANCES = {"tol_gap_abs": 1e-11, "tol_gap_rel": 1e-11, "tol_feas": 1e-11, "tol_ktratio": 1e-9}
"""Clarabel's stopping tolerances for the consistent estimate. At its defaults (1e-8) the solve
stopped where a parameter of 0.002-0.5 % of the largest was still several percent off (on the
Panda's simulated log without friction or sensing effects the consistent base parameters missed
1 % on 10 of 48 where the least-squares ones missed on none); at these, on none. With the
regularisation at 1e-8 (it was 1e-6, which pulled the UR5's exact-data estimate 1.9e-4 of the
largest parameter towards the prior) the exact-data estimate is within 1.1e-7 of it."""


class MotionLog(NamedTuple):
    """A recorded move: what identification needs, whoever recorded it.

    Attributes:
        t: sample times, uniformly spaced [s].
        position: joint coordinates, ``(samples, nv)`` [rad or m] (as measured).
        torque: the torque that acted at each sample, ``(samples, nv)`` [N m or N].
        commanded: the torque the controller wrote (it may differ by the drive's delay and lag).
    """

    t: np.ndarray
    position: np.ndarray
    torque: np.ndarray
    commanded: np.ndarray

    def check(self, nv: int) -> None:
        """Refuse a log that is not finite, truncated, or not sampled uniformly.

        Raises:
            InvalidLog: naming what is wrong.
        """
        t = np.asarray(self.t, dtype=float)
        if t.ndim != 1 or t.size < MINIMUM_SAMPLES:
            raise InvalidLog(f"the log has {t.size} samples; identification needs at least {MINIMUM_SAMPLES}")
        for label, array in (("position", self.position), ("torque", self.torque), ("commanded", self.commanded)):
            array = np.asarray(array, dtype=float)
            if array.shape != (t.size, nv):
                raise InvalidLog(f"the log's {label} has shape {array.shape}, expected ({t.size}, {nv}) (truncated?)")
            bad = ~np.isfinite(array)
            if bad.any():
                row = int(np.flatnonzero(bad.any(axis=1))[0])
                raise InvalidLog(f"the log's {label} is not finite at sample {row} (t = {t[row]:.6g} s)")
        if not np.all(np.isfinite(t)):
            raise InvalidLog("the log's times are not finite")
        steps = np.diff(t)
        if np.any(steps <= 0) or np.ptp(steps) > 1e-6 * steps.mean():
            raise InvalidLog("the log's times must increase in equal steps (resample it first)")


@dataclasses.dataclass(frozen=True)
class ZeroPhaseFilter:
    """Butterworth low-pass run forwards and backwards, then central differences.

    Attributes:
        cutoff: the Butterworth cutoff [Hz] (of one pass; the two passes give -6 dB there). 20 Hz
            by measurement (SCARA, UR5, Panda on the realistic plant, both friction forms): against
            10 Hz the held-out torque error fell 1.5-2x (the filter smears a reversal less; the
            regressor evaluated on filtered states departs less from the filtered equation) and no
            more base parameters missed 1 %; the encoder's 400 000 counts a turn stay far below it.
        order: the Butterworth order of one pass.
        edge: seconds dropped at each end (the filter's start-up transients).
    """

    cutoff: float = 20.0
    order: int = 4
    edge: float = 0.5

    def __post_init__(self) -> None:
        if not (is_real_number(self.cutoff) and 0 < self.cutoff < math.inf):
            raise InvalidArgument(f"filter cutoff must be a finite number > 0 [Hz], got {self.cutoff!r}")
        if isinstance(self.order, bool) or not isinstance(self.order, int) or not 1 <= self.order <= 8:
            raise InvalidArgument(f"filter order must be a whole number in 1..8, got {self.order!r}")
        if not (is_real_number(self.edge) and 0 <= self.edge < math.inf):
            raise InvalidArgument(f"filter edge must be a finite number >= 0 [s], got {self.edge!r}")

    def describe(self) -> str:
        """The filter in one line."""
        return (
            f"Butterworth order {self.order}, cutoff {self.cutoff:g} Hz, filtfilt (zero phase) on the positions, the "
            f"torque and the Coulomb column; central differences; {self.edge:g} s dropped at each end"
        )

    def reach(self, period: float) -> float:
        """How far [s] one sample spreads: where the zero-phase impulse response exceeds 1 % of its peak."""
        b, a = self._coefficients(period)
        half = max(math.ceil(8.0 / (self.cutoff * period)), 8)  # 8 cutoff periods: past the 1 % tail of order 8
        impulse = np.zeros(2 * half + 1)
        impulse[half] = 1.0
        response = np.abs(scipy.signal.filtfilt(b, a, impulse))
        return float(np.flatnonzero(response > 0.01 * response.max()).max() - half) * period

    def _coefficients(self, period: float) -> tuple[np.ndarray, np.ndarray]:
        """The Butterworth ``(b, a)`` at a sample ``period`` [s]."""
        nyquist = 0.5 / period
        if self.cutoff >= nyquist:
            raise InvalidArgument(f"filter cutoff {self.cutoff:g} Hz must be below the log's Nyquist {nyquist:g} Hz")
        return scipy.signal.butter(self.order, self.cutoff / nyquist)

    def apply(self, period: float, signal: np.ndarray) -> np.ndarray:
        """``signal`` (samples along axis 0) low-passed without phase lag."""
        b, a = self._coefficients(period)
        return scipy.signal.filtfilt(
            b, a, signal, axis=0, padtype="odd", padlen=min(3 * max(len(a), len(b)), signal.shape[0] - 1)
        )

    def differentiate(self, period: float, position: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Filtered positions, velocities and accelerations of ``position`` sampled every ``period`` [s]."""
        q = self.apply(period, position)
        v = np.gradient(q, period, axis=0)
        return q, v, np.gradient(v, period, axis=0)


class IdentificationData(NamedTuple):
    """A log turned into equations: states, torques and which joint's equation counts at each sample.

    Attributes:
        t: the kept samples' times [s].
        position, velocity, acceleration: filtered states ``(samples, nv)``.
        torque: the filtered torque that acted ``(samples, nv)``.
        rows: ``(samples, nv)`` booleans: joint j's equation at sample k is used.
        filter: how the states were obtained.
        direction: the Coulomb column, ``sgn(v)`` through the same filter as the torque
            ``(samples, nv)``; ``None``: ``sgn(velocity)`` (exact data, nothing filtered).
        guard: the seconds around a joint's slow samples whose equations were dropped too.
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    torque: np.ndarray
    rows: np.ndarray
    filter: ZeroPhaseFilter
    direction: np.ndarray | None = None
    guard: float = 0.0


def prepare(
    robot: Robot,
    log: MotionLog,
    *,
    filter: ZeroPhaseFilter | None = None,
    velocity_threshold: float = 0.1,
    decimation: int = 5,
    guard: float | None = None,
) -> IdentificationData:
    """Filter a log, differentiate it and choose its equations (see the module docstring).

    Args:
        robot: the arm (joint kinds: the threshold is a tenth in m/s on prismatic joints).
        log: the recorded move.
        filter: default :class:`ZeroPhaseFilter` ().
        velocity_threshold: below this speed a joint's equation is dropped [rad/s].
        decimation: keep every n-th sample after filtering (the filter removed what lies above
            the new Nyquist frequency; neighbouring samples add no information, only cost).
        guard: a joint's equations this close [s] to one of its dropped samples are dropped too
            (default the filter's :meth:`~ZeroPhaseFilter.reach`; 0 keeps every moving sample).

    Raises:
        InvalidArgument: a guard that is not a finite number >= 0.
        InvalidLog: a log that is not finite, truncated or not uniformly sampled.
        NotIdentifiable: the guard leaves a joint that moved no equation (named).
    """
    log.check(robot.nv)
    filter = ZeroPhaseFilter() if filter is None else filter
    if isinstance(decimation, bool) or not isinstance(decimation, int) or decimation < 1:
        raise InvalidArgument(f"decimation must be a whole number >= 1, got {decimation!r}")
    if guard is not None and not (is_real_number(guard) and 0 <= guard < math.inf):
        raise InvalidArgument(f"guard must be a finite number >= 0 [s], got {guard!r}")
    t = np.asarray(log.t, dtype=float)
    period = float(np.mean(np.diff(t)))
    q, v, a = filter.differentiate(period, np.asarray(log.position, dtype=float))
    torque = filter.apply(period, np.asarray(log.torque, dtype=float))
    direction = filter.apply(period, np.sign(v))
    edge = math.ceil(filter.edge / period)
    kept = np.arange(edge, t.size - edge, decimation)
    if kept.size < MINIMUM_SAMPLES:
        raise InvalidLog(
            f"the log keeps {kept.size} samples after dropping {filter.edge:g} s at each end and decimating by "
            f"{decimation}; identification needs at least {MINIMUM_SAMPLES} (the log is {t[-1] - t[0]:.3g} s long)"
        )
    threshold = velocity_threshold * np.where(prismatic_mask(robot), 0.1, 1.0)
    slow = np.abs(v) < threshold
    seconds = filter.reach(period) if guard is None else guard
    reach = round(seconds / period)
    if reach > 0 and slow.any():  # widen every slow stretch by the reach, at the full rate
        guarded = scipy.ndimage.maximum_filter1d(slow, size=2 * reach + 1, axis=0, mode="constant", cval=False)
        lost = [j for j in range(robot.nv) if guarded[kept, j].all() and not slow[kept, j].all()]
        if lost:
            names = [robot.joint_names[j] for j in lost]
            raise NotIdentifiable(
                f"every moving sample of {names} lies within the {seconds:g} s guard of a slow one (the arm reverses "
                "or rests too often for the filter's reach): give a slower excitation (a lower base frequency) or a "
                "smaller guard"
            )
        slow = guarded
    rows = ~slow[kept]
    return IdentificationData(t[kept], q[kept], v[kept], a[kept], torque[kept], rows, filter, direction[kept], seconds)


def data_regressor(robot: Robot, data: IdentificationData) -> np.ndarray:
    """The full regressor at the data's states, with its filtered Coulomb column where it has one."""
    return regressor(robot, data.position, data.velocity, data.acceleration, direction=data.direction)


def base_system(
    base: BaseParameters, robot: Robot, data: IdentificationData
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(W, tau, joint)``: the base regressor's used rows, their torques and which joint each row is."""
    full = data_regressor(robot, data)
    mask = data.rows
    joints = np.broadcast_to(np.arange(robot.nv), mask.shape)[mask]
    return base.columns(full)[mask], data.torque[mask], joints


def full_system(robot: Robot, data: IdentificationData) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(Y, tau, joint)`` as :func:`base_system` with every full parameter's column."""
    full = data_regressor(robot, data)
    mask = data.rows
    joints = np.broadcast_to(np.arange(robot.nv), mask.shape)[mask]
    return full[mask], data.torque[mask], joints


def check_excited(matrix: np.ndarray, names, *, tolerance: float = 1e-6) -> None:
    """Refuse a regressor that leaves some parameters unexcited, naming them.

    The columns are scaled to unit norm and factored by pivoted QR; the pivots past the
    numerical rank (``|R_ii| <= tolerance |R_00|``), and columns that are zero, are the parameters
    this log cannot tell apart from the others.

    Raises:
        NotIdentifiable: listing those parameters.
    """
    if matrix.shape[0] < matrix.shape[1]:
        raise NotIdentifiable(
            f"the log gives {matrix.shape[0]} equations for {matrix.shape[1]} parameters (too short, or its joints "
            "hardly moved)"
        )
    norms = np.linalg.norm(matrix, axis=0)
    dead = norms <= 1e-12 * max(float(norms.max(initial=0.0)), 1e-300)
    scaled = matrix / np.where(dead, 1.0, norms)
    _, r, pivots = scipy.linalg.qr(scaled, mode="economic", pivoting=True)
    diagonal = np.abs(np.diag(r))
    weak = set(pivots[diagonal <= tolerance * diagonal[0]].tolist()) | set(np.flatnonzero(dead).tolist())
    if weak:
        listed = [names[i] for i in sorted(weak)]
        raise NotIdentifiable(
            f"the log does not excite {len(listed)} parameter(s) enough to identify them: {listed} "
            "(a joint that did not move, or a move too short or too slow)"
        )


class LeastSquares(NamedTuple):
    """A least-squares estimate of the base parameters.

    Attributes:
        values: the estimate.
        std: each value's standard deviation (from the residuals).
        residual_rms: per joint, the RMS of the equations' residuals [N m or N].
        weights: per joint, the weight its equations had (1 for ordinary least squares).
        condition: the (weighted) regressor's condition number.
    """

    values: np.ndarray
    std: np.ndarray
    residual_rms: np.ndarray
    weights: np.ndarray
    condition: float

    @property
    def relative_std(self) -> np.ndarray:
        """``std / |value|`` (inf where a value is zero)."""
        with np.errstate(divide="ignore"):
            return self.std / np.abs(self.values)


def least_squares(
    matrix: np.ndarray, torque: np.ndarray, joint: np.ndarray, nv: int, *, weighted: bool = False
) -> LeastSquares:
    """Ordinary (or per-joint weighted) least squares on the rows of ``matrix``.

    Weighted: each joint's rows are divided by that joint's residual standard deviation of an
    ordinary fit first, and the covariance is then ``(W' S^-1 W)^-1``.

    Args:
        matrix: ``(rows, parameters)``.
        torque: ``(rows,)``.
        joint: which joint each row is (``(rows,)`` ints).
        nv: joints.
        weighted: weight the joints as above.
    """
    rows, count = matrix.shape
    weights = np.ones(nv)
    if weighted:
        first = least_squares(matrix, torque, joint, nv)
        weights = 1.0 / np.maximum(first.residual_rms, 1e-12 * max(float(first.residual_rms.max()), 1e-300))
    scaled_matrix = matrix * weights[joint][:, None]
    scaled_torque = torque * weights[joint]
    q, r = np.linalg.qr(scaled_matrix)
    values = scipy.linalg.solve_triangular(r, q.T @ scaled_torque)
    residual = torque - matrix @ values
    residual_rms = np.array(
        [math.sqrt(np.mean(residual[joint == j] ** 2)) if np.any(joint == j) else 0.0 for j in range(nv)]
    )
    scaled_residual = residual * weights[joint]
    variance = float(scaled_residual @ scaled_residual) / max(rows - count, 1)
    r_inverse = scipy.linalg.solve_triangular(r, np.eye(count))
    std = np.sqrt(variance * np.sum(r_inverse**2, axis=1))
    singular = np.linalg.svd(r, compute_uv=False)
    return LeastSquares(values, std, residual_rms, weights, float(singular[0] / max(singular[-1], 1e-300)))


def pseudo_inertia(parameters: np.ndarray) -> np.ndarray:
    """A body's 4 x 4 pseudo-inertia ``[[tr(I)/2 1 - I, h], [h', m]]`` from its ten dynamic parameters.

    Positive semidefinite exactly when some mass distribution has these parameters (Wensing et al. 2017).
    """
    m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz = parameters
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    out = np.empty((4, 4))
    out[:3, :3] = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    out[:3, 3] = out[3, :3] = (hx, hy, hz)
    out[3, 3] = m
    return out


def _cvxpy():
    try:
        import cvxpy
    except ImportError:
        raise MissingDependency(
            "the physically consistent estimate needs cvxpy and Clarabel: pip install scara_pin[identify]"
        ) from None
    return cvxpy


def consistent_estimate(
    robot: Robot,
    matrix: np.ndarray,
    torque: np.ndarray,
    joint: np.ndarray,
    prior: np.ndarray,
    *,
    weights: np.ndarray | None = None,
    regularisation: float = 1e-8,
    margin: float = 0.0,
) -> np.ndarray:
    """The full parameters nearest the data with physically consistent bodies and non-negative friction.

    Minimises ``|S (Y theta - tau)|^2 + rho |D (theta - prior)|^2`` subject to every body's
    pseudo-inertia ``>= margin`` (PSD), armature, viscous and Coulomb friction ``>= 0``. The
    small regularisation (``rho``: ``regularisation`` times the data term's scale, ``D`` scaling each
    parameter by its column's norm) only picks, among the parameter sets the data cannot tell apart,
    the one nearest ``prior`` (the nominal model); the base parameters it gives are the data's.

    Args:
        robot: the arm (its body count).
        matrix: ``Y``, the full regressor's used rows ``(rows, parameters)``.
        torque: ``(rows,)``.
        joint: the joint of each row.
        prior: the full parameter vector to stay near where the data says nothing.
        weights: per-joint row weights (a weighted fit's); default 1.
        regularisation: ``rho`` relative.
        margin: the smallest eigenvalue each pseudo-inertia must have [kg m^2].

    Raises:
        MissingDependency: cvxpy is not installed (``pip install scara_pin[identify]``).
        NotIdentifiable: the solver found no solution.
    """
    cp = _cvxpy()
    nv = robot.nv
    bodies = robot.model.njoints - 1
    count = matrix.shape[1]
    row_weight = np.ones(matrix.shape[0]) if weights is None else np.asarray(weights)[joint]
    # The data term through a QR: |S(Y x - tau)|^2 = |R x - Q' S tau|^2 + constant, a count x count problem.
    q, r = np.linalg.qr(matrix * row_weight[:, None])
    target = q.T @ (torque * row_weight)
    norms = np.linalg.norm(matrix, axis=0)
    scale = np.where(norms > 0, norms, 1.0)
    size = float(np.linalg.norm(target)) or 1.0
    theta = cp.Variable(count)
    objective = cp.sum_squares((r @ theta - target) / size) + regularisation * cp.sum_squares(
        cp.multiply(scale / size, theta - prior)
    )
    constraints = []
    for body in range(bodies):
        p = theta[10 * body : 10 * body + 10]
        trace_half = 0.5 * (p[4] + p[6] + p[9])
        matrix_4 = cp.bmat(
            [
                [trace_half - p[4], -p[5], -p[7], p[1]],
                [-p[5], trace_half - p[6], -p[8], p[2]],
                [-p[7], -p[8], trace_half - p[9], p[3]],
                [p[1], p[2], p[3], p[0]],
            ]
        )
        constraints.append(matrix_4 - margin * np.eye(4) >> 0)
    inertial = 10 * bodies
    constraints.append(theta[inertial : inertial + 3 * nv] >= 0)  # armature, viscous, Coulomb
    problem = cp.Problem(cp.Minimize(objective), constraints)
    try:
        problem.solve(solver=cp.CLARABEL, **SOLVER_TOLERANCES)
    except cp.error.SolverError as exc:  # pragma: no cover - the solver's own failure
        raise NotIdentifiable(f"the physically consistent estimate failed: {exc}") from None
    if theta.value is None or problem.status not in ("optimal", "optimal_inaccurate"):
        raise NotIdentifiable(f"the physically consistent estimate found no solution (solver status {problem.status})")
    return np.array(theta.value, dtype=float)
