"""The filtered difference: what most drives compute, and what the simulated encoder has always used.

The backward difference of two samples, ``d_k = (q_k - q_{k-1}) / dt``, low-passed by a first-order
filter of cutoff ``fc`` discretised exactly for a held input, ``v_k = a v_{k-1} + (1 - a) d_k`` with
``a = exp(-2 pi fc dt)``. For a steady sample period ``T`` its transfer function from positions is
``V(z) = (1 - a)(1 - z^-1) / (T (1 - a z^-1))``: the exact derivative times ``(1 - a)(1 - z^-1) /
(j w T (1 - a z^-1))``, whose delay at low frequency is ``T / 2`` (the difference) plus
``a T / (1 - a)`` (the filter; about ``1 / (2 pi fc)``). On a ramp it is exact once the filter has
settled; on any other signal it trades that delay against noise.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence

import numpy as np

from ..errors import InvalidArgument
from ..robot import is_real_number
from .base import VelocityEstimator

__all__ = ["FilteredDifference"]


class FilteredDifference(VelocityEstimator):
    """The backward difference of positions, optionally low-passed (first order).

    Args:
        nv: the number of joint coordinates.
        cutoff: the low-pass cutoff [Hz], > 0; None: the raw difference.
        continuous: indices of the continuous joints.

    Raises:
        InvalidArgument: a cutoff that is not a finite number > 0 (or None).
    """

    name = "difference"

    def __init__(self, nv: int, cutoff: float | None = None, *, continuous: Sequence[int] | np.ndarray = ()) -> None:
        super().__init__(nv, continuous=continuous)
        if cutoff is not None and not (is_real_number(cutoff) and math.isfinite(cutoff) and cutoff > 0):
            raise InvalidArgument(f"the difference's cutoff must be a number > 0 [Hz] or None, got {cutoff!r}")
        self.cutoff = None if cutoff is None else float(cutoff)
        self._cutoffs: list[float] | None = None  # a batch's, per member
        self._weights: dict[float, tuple[float | np.ndarray, float | np.ndarray]] = {}
        self.reset()

    @classmethod
    def _stacked(cls, members: list[FilteredDifference]) -> FilteredDifference:
        cutoffs = [member.cutoff for member in members]
        if len({cutoff is None for cutoff in cutoffs}) != 1:
            raise InvalidArgument("a batch's differences must all be low-passed or none of them")
        out = copy.copy(members[0])
        out._cutoffs = None if cutoffs[0] is None else [float(c) for c in cutoffs if c is not None]
        out._weights = {}
        return out

    def _reset(self, position: np.ndarray | None) -> None:
        self._last = position
        self._velocity = None if position is None else np.zeros_like(position)

    def filter_weight(self, dt: float) -> tuple[float | np.ndarray, float | np.ndarray]:
        """``(a, 1 - a)``, ``a = exp(-2 pi fc dt)`` (columns, one row per member, for a batch), kept per ``dt``.

        ``1 - a`` by ``expm1``: for a cutoff far below the sampling rate the subtraction would cancel.
        """
        weight = self._weights.get(dt)
        if weight is None:
            cutoffs = [float(self.cutoff or 0.0)] if self._cutoffs is None else self._cutoffs
            exponents = [-2.0 * math.pi * cutoff * dt for cutoff in cutoffs]
            keep, take = [math.exp(x) for x in exponents], [-math.expm1(x) for x in exponents]
            if self._cutoffs is None:
                weight = (keep[0], take[0])
            else:
                weight = (np.array(keep)[:, None], np.array(take)[:, None])
            if len(self._weights) < 64:  # a steady loop has a handful of periods; a jittery one is not cached
                self._weights[dt] = weight
        return weight

    def _update(self, position: np.ndarray, dt: float) -> np.ndarray:
        if self._last is None or self._velocity is None:
            velocity = np.zeros_like(position)
        else:
            velocity = self._difference(position, self._last) / dt
            if self.cutoff is not None:
                weight = self._weights.get(dt)
                keep, take = self.filter_weight(dt) if weight is None else weight
                velocity = keep * self._velocity + take * velocity
        self._last = position
        self._velocity = velocity
        return velocity
