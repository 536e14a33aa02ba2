"""The small box-constrained QP behind the implicit sliding-mode law and the friction projection.

Both are projections onto a box through a symmetric positive definite matrix: the implicit law's
switched torque (:mod:`scara_pin.controllers.implicit`) and the dry-friction impulse of a
time-stepping plant (:func:`scara_pin.plant.effects.project_box_velocity`). One tested solver
serves both: an exact active-set method on a few small Cholesky solves.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import dposv as _dposv

__all__ = ["solve_box_qp", "solve_spd"]


def solve_spd(matrix: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """``matrix^-1 rhs`` for a symmetric positive definite ``matrix``, by LAPACK's Cholesky (dposv).

    scipy's thin LAPACK wrapper costs about 2 us on a 2 x 2 where ``numpy.linalg.solve`` costs 9:
    at a 1 kHz tick that is the difference.
    """
    _, solution, info = _dposv(matrix, rhs)
    if info != 0:  # not positive definite to working precision: the general solver
        return np.linalg.solve(matrix, rhs)
    return solution


def solve_box_qp(matrix: np.ndarray, linear: np.ndarray, bound: np.ndarray) -> np.ndarray:
    """``argmin 1/2 x' A x + b' x`` over ``|x_i| <= bound_i``, ``A`` symmetric positive definite.

    An active-set method: solve with the free coordinates, fix those past a bound at it, free
    those whose gradient points inwards, until the KKT conditions hold; projected Gauss-Seidel
    finishes the rare case that cycles.
    """
    n = linear.size
    x = solve_spd(matrix, -linear)  # the usual case: no bound is active
    if (np.abs(x) <= bound).all():
        return x
    at_bound = np.where(np.abs(x) > bound, np.sign(x), 0.0)  # -1, 0 (free) or +1
    for _ in range(3 * n + 3):
        free = at_bound == 0
        x = at_bound * bound
        if free.any():
            rhs = -(linear[free] + matrix[np.ix_(free, ~free)] @ x[~free])
            x[free] = solve_spd(matrix[np.ix_(free, free)], rhs)
        gradient = matrix @ x + linear
        over = free & (np.abs(x) > bound)
        inward = (~free) & (at_bound * gradient > 0)  # at +bound a positive gradient wants x smaller
        if not over.any() and not inward.any():
            return x
        at_bound[over] = np.sign(x[over])
        at_bound[inward] = 0.0
    x = np.clip(x, -bound, bound)
    for _ in range(500):
        previous = x.copy()
        for i in range(n):
            residual = linear[i] + matrix[i] @ x - matrix[i, i] * x[i]
            x[i] = min(max(-residual / matrix[i, i], -bound[i]), bound[i])
        if np.abs(x - previous).max() <= 1e-14 * max(float(bound.max()), 1.0):
            break
    return x
