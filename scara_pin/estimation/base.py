"""The velocity estimator interface: joint velocities from sampled joint positions.

A drive that reports positions only leaves the velocity to the loop; the simulated plant's
encoder (:class:`~scara_pin.plant.Encoder`) and the control loop use the same estimator objects,
so a simulation estimates as the robot will. An estimator sees joint coordinates (Pinocchio's
``nv`` coordinates: the angle of a continuous joint, not its (cos, sin) pair), one sample at a
time, each ``dt`` after the last (a real loop's period varies), on ``(nv,)`` arrays or on
``(batch, nv)`` arrays for a lockstep batch (:meth:`VelocityEstimator.stack`). Differences on
continuous joints are taken the short way round, so an angle that wraps at pi is no jump.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Sequence
from typing import Any, ClassVar, TypeVar

import numpy as np

from ..errors import InvalidArgument, InvalidState
from ..robot import Robot, wrap_angle

__all__ = ["VelocityEstimator", "per_joint"]

Self = TypeVar("Self", bound="VelocityEstimator")


def per_joint(name: str, value: Any, nv: int, *, positive: bool = True) -> np.ndarray:
    """``value`` as ``nv`` finite numbers (a scalar is broadcast), read-only; > 0 (or >= 0) each.

    Raises:
        InvalidArgument: not numbers, the wrong count, not finite, or out of sign.
    """
    if isinstance(value, (str, bytes, bool)) or value is None:
        raise InvalidArgument(f"{name} must be a number or one number per joint, got {value!r}")
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidArgument(f"{name} must be a number or one number per joint, got {value!r}") from None
    if array.ndim == 0:
        array = np.full(nv, float(array))
    if array.shape != (nv,):
        raise InvalidArgument(f"{name} must be a scalar or have {nv} entries (one per joint), got shape {array.shape}")
    if not np.all(np.isfinite(array)) or np.any(array < 0) or (positive and np.any(array == 0)):
        relation = "> 0" if positive else ">= 0"
        raise InvalidArgument(f"{name} must be finite and {relation} for every joint, got {array.tolist()}")
    array.flags.writeable = False
    return array


class VelocityEstimator(abc.ABC):
    """Joint velocities from joint positions sampled one at a time.

    Call :meth:`reset` at the first position (or with none: the first :meth:`update` then starts
    the estimator at rest there and returns zero), then :meth:`update` with each new sample and
    the time since the last one.

    Args:
        nv: the number of joint coordinates.
        continuous: indices of the continuous joints (angles whose differences wrap at pi).

    Raises:
        InvalidArgument: ``nv`` not a whole number > 0, or a continuous index outside ``0 .. nv-1``.
    """

    name: ClassVar[str]
    """The registry's name for the estimator (:data:`~scara_pin.estimation.ESTIMATORS`)."""

    def __init__(self, nv: int, *, continuous: Sequence[int] | np.ndarray = ()) -> None:
        if isinstance(nv, bool) or not isinstance(nv, (int, np.integer)) or nv < 1:
            raise InvalidArgument(f"an estimator's nv must be a whole number >= 1, got {nv!r}")
        self.nv = int(nv)
        try:
            indices = np.array(continuous, dtype=int).reshape(-1)
        except (TypeError, ValueError):
            raise InvalidArgument(f"continuous must be joint indices, got {continuous!r}") from None
        if np.any(indices < 0) or np.any(indices >= self.nv):
            raise InvalidArgument(f"continuous joint indices {indices.tolist()} must lie in 0 .. {self.nv - 1}")
        indices.flags.writeable = False
        self.continuous = indices
        self.batch: int | None = None

    @classmethod
    def for_robot(cls: type[Self], robot: Robot, **parameters: Any) -> Self:
        """The estimator for ``robot``'s joints (its count and continuous joints), with ``parameters``."""
        return cls(robot.nv, continuous=robot.continuous_joints, **parameters)

    @classmethod
    def stack(cls: type[Self], members: Sequence[Self]) -> Self:
        """One estimator for a lockstep batch: each member's parameters as a row, on ``(batch, nv)`` arrays.

        Raises:
            InvalidArgument: no members, members of other kinds, joint counts or settings that
                cannot share one batch.
        """
        members = list(members)
        if not members:
            raise InvalidArgument("a batch of estimators needs at least one member")
        first = members[0]
        for index, member in enumerate(members):
            if type(member) is not type(first):
                raise InvalidArgument(
                    f"batch member {index} estimates by {type(member).name!r}, member 0 by {type(first).name!r}"
                )
            if member.batch is not None:
                raise InvalidArgument(f"batch member {index} is a batch itself")
            if member.nv != first.nv or not np.array_equal(member.continuous, first.continuous):
                raise InvalidArgument(f"batch member {index} has other joints than member 0")
        out = cls._stacked(members)
        out.batch = len(members)
        out.reset()
        return out

    @classmethod
    @abc.abstractmethod
    def _stacked(cls: type[Self], members: list[Self]) -> Self:
        """The batch of checked ``members`` (same kind and joints): their parameters as rows."""

    def reset(self, position: np.ndarray | None = None) -> None:
        """Start again at rest at ``position`` (nv, or (batch, nv)); None: at the next sample.

        Raises:
            InvalidState: a position of the wrong shape or not finite.
        """
        self._skipped = 0.0
        self._reset(None if position is None else self._position(position, finite=True))

    def update(self, position: np.ndarray, dt: float) -> np.ndarray:
        """The velocity (nv, or (batch, nv)) [rad/s or m/s] at the sample ``position``, ``dt`` [s] after the last.

        A sample with a non-finite entry (a corrupt frame) gives NaN and is left out: the next
        sample is taken as ``dt`` after the last one taken in plus the skipped samples' ``dt``.

        Raises:
            InvalidArgument: ``dt`` not a finite number > 0.
            InvalidState: a position of the wrong shape.
        """
        if not (isinstance(dt, (float, int, np.floating, np.integer)) and 0.0 < dt < math.inf):
            raise InvalidArgument(f"an estimator's dt must be a finite number of seconds > 0, got {dt!r}")
        position = self._position(position)
        if not np.isfinite(position).all():
            self._skipped += dt
            return np.full_like(position, math.nan)
        if self._skipped:
            dt, self._skipped = dt + self._skipped, 0.0
        return self._update(position, dt).copy()

    def update_unchecked(self, position: np.ndarray, dt: float) -> np.ndarray:
        """:meth:`update` without its checks, for a caller that owns its samples (the simulated encoder).

        ``position`` must be a finite float array of the estimator's shape that the caller does not
        change afterwards, and ``dt`` a float > 0: nothing here checks it (a tick's checks cost as
        much as the difference itself). The array returned may be the estimator's own state: read
        it, do not change it.
        """
        return self._update(position, dt)

    @abc.abstractmethod
    def _reset(self, position: np.ndarray | None) -> None:
        """Start at rest at ``position`` (a checked copy), or at the next sample (None)."""

    @abc.abstractmethod
    def _update(self, position: np.ndarray, dt: float) -> np.ndarray:
        """The estimate at ``position`` (a checked, finite copy), ``dt`` [s] after the last sample taken in.

        May return an array of the estimator's state (:meth:`update` copies it).
        """

    def _position(self, position, *, finite: bool = False) -> np.ndarray:
        """``position`` as a float copy of the estimator's shape (finite, if asked)."""
        try:
            out = np.array(position, dtype=float)
        except (TypeError, ValueError):
            raise InvalidState(f"an estimator's position must be numbers, got {position!r}") from None
        expected = (self.nv,) if self.batch is None else (self.batch, self.nv)
        if out.shape != expected:
            raise InvalidState(f"an estimator's position must have shape {expected}, got {out.shape}")
        if finite and not np.isfinite(out).all():
            raise InvalidState(f"an estimator's starting position must be finite, got {out.tolist()}")
        return out

    def _difference(self, position: np.ndarray, previous: np.ndarray) -> np.ndarray:
        """``position - previous``, the short way round on continuous joints."""
        difference = position - previous
        if self.continuous.size:
            difference[..., self.continuous] = wrap_angle(difference[..., self.continuous])
        return difference
