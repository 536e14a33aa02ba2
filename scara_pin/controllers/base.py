"""The controller interface: one call, ``compute(t, q, v, ref) -> tau``, plus ``reset()``."""

from __future__ import annotations

import abc
import math

import numpy as np

from ..errors import InvalidGain, InvalidState
from ..robot import Robot
from ..trajectories import Reference

__all__ = ["Controller", "per_joint_gain"]


def per_joint_gain(name: str, value, nv: int, *, allow_zero: bool = False) -> np.ndarray:
    """``value`` (scalar or size nv) as a finite per-joint array, > 0 (or >= 0 if allowed).

    Raises:
        InvalidGain: wrong length, not finite, or the wrong sign; the message names the gain.
    """
    array = np.asarray(value, dtype=float)
    if array.ndim == 0:
        array = np.full(nv, float(array))
    if array.shape != (nv,):
        raise InvalidGain(f"gain {name} must be a scalar or have {nv} entries (one per joint), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise InvalidGain(f"gain {name} must be finite, got {array}")
    if allow_zero and not np.all(array >= 0):
        raise InvalidGain(f"gain {name} must be >= 0 for every joint, got {array}")
    if not allow_zero and not np.all(array > 0):
        raise InvalidGain(f"gain {name} must be > 0 for every joint, got {array}")
    array.flags.writeable = False
    return array


class Controller(abc.ABC):
    """A joint-torque controller for one robot.

    Subclasses implement :meth:`_control`; :meth:`compute` limits the result to the URDF
    effort limits; :attr:`saturated` tells which joints sat at a limit. Everything a controller needs besides
    the state comes in at construction.

    Args:
        robot: the model the controller uses (may differ from the simulated plant).
    """

    name = "controller"

    def __init__(self, robot: Robot) -> None:
        robot.check_complete()
        self.robot = robot
        self._limit = np.array(robot.effort_limit, dtype=float)
        self._negative_limit = -self._limit
        self._state_shapes = ((robot.nq,), (robot.nv,))
        # Without continuous joints the position error is a plain difference (the fast path).
        self._plain_error = not robot.has_continuous
        self._last_tau = np.zeros(robot.nv)

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: Reference) -> np.ndarray:
        """Joint torques for the current state, limited to the effort limits.

        Args:
            t: time [s].
            q: measured configuration (size nq; (cos, sin) pairs for continuous joints).
            v: measured joint velocity (size nv) [rad/s or m/s].
            ref: desired motion at ``t`` in joint coordinates (size nv each).

        Returns:
            Torques [N m or N], size nv, with ``|tau| <= effort_limit``.

        Raises:
            InvalidState: the state has the wrong size, or the torque came out non-finite
                (a NaN or inf in the state or reference).
        """
        if not (isinstance(q, np.ndarray) and isinstance(v, np.ndarray)):
            q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        if (q.shape, v.shape) != self._state_shapes:
            raise InvalidState(
                f"state must have q of shape {self._state_shapes[0]} and v of shape {self._state_shapes[1]}, "
                f"got {q.shape} and {v.shape}"
            )
        tau = self._control(t, q, v, ref)
        if not math.isfinite(tau @ tau):
            raise InvalidState(f"non-finite torque at t={t}: check q, v and the reference for NaN or inf")
        np.maximum(tau, self._negative_limit, out=tau)
        np.minimum(tau, self._limit, out=tau)
        self._last_tau = tau
        return tau

    @abc.abstractmethod
    def _control(self, t: float, q: np.ndarray, v: np.ndarray, ref: Reference) -> np.ndarray:
        """Unlimited torque command; a fresh array the caller may keep."""

    def reset(self) -> None:  # noqa: B027 - stateless controllers need no reset
        """Forget internal state (integrators, previous time); stateless controllers do nothing."""

    @property
    def saturated(self) -> np.ndarray:
        """Which joints were at their effort limit at the last :meth:`compute`."""
        return np.abs(self._last_tau) >= self._limit

    @property
    def sigma(self) -> np.ndarray | None:
        """The sliding variable of the last call, for sliding-mode controllers; else ``None``."""
        return None

    def parameters(self) -> dict[str, list[float] | bool | str]:
        """The controller's gains and options, as plain lists (for saving with a result)."""
        return {"name": self.name}
