"""The conditional friction integral every sliding-mode law carries (``vs``, ``vs-eq``, ``vs-implicit``, ``sta``).

Inside its boundary layer a sliding-mode law is a spring whose stiffness the sampled loop caps
(:func:`scara_pin.tuning.loop_design`); a joint whose friction exceeds the spring's force lags until
the error makes up the difference (SO-101's wrist roll: 0.6 rad on the realistic plant with ``vs``).
The implicit super-twisting is no better: its integral state follows the torque the model predicts
sigma+ = 0 with, so a disturbance the model does not know is never integrated. Friction is a bounded
disturbance, piecewise constant in sign, so each law adds a conditional integral torque ``I`` that
estimates it (Seshagiri and Khalil 2005, sliding mode with integral action, in the super-twisting's
relay form): each tick

    I <- clip(I - T R sgn(sigma), -B, B)    (at RELEASE_FACTOR R where the step shrinks |I|)

on the sigma the law acts on, over the time ``T`` since its last tick (the loop's own clock: a real
loop's jitter included), integrated only while the law's torque with ``I`` is inside the effort limit
(the drive is not saturated: no windup; a law whose own switched term is at ``u0`` still integrates,
else a joint held outside its layer by friction stays there: xArm 7's wrist 0.02 rad off under
``vs-eq``, SO-101's 0.017) and
the joint's error is beyond the deadband ``delta`` (below it the integral holds: on a joint without
friction the relay would only dither it, and through the coupling shake the joints that carry it:
Alicia-D's base swept 9.3 effort ranges a second on its own model under ``vs-implicit`` without the
deadband, 1.6 with it),
bounded by ``B`` (the friction it is there to cancel). The relay ramps the torque at ``R`` [N m/s]
whatever the error's size: a small error builds the breakaway in ``B / R``, where a linear integral of
the same loop would need the error first (a linear one at the stiffest stable rate left SO-101's wrist
0.22 rad off under ``vs-implicit``).
"""

from __future__ import annotations

import numpy as np

from .base import Gain

__all__ = ["INTEGRAL_GAINS", "RELEASE_FACTOR", "FrictionIntegral", "WithFrictionIntegral"]

RELEASE_FACTOR = 4.0
"""How much faster than ``R`` the integral unwinds (a step that shrinks ``|I|``) than it builds.

Dry friction drops when a joint breaks free (breakaway to sliding, a third of the breakaway on the
realistic preset), faster than any sampled loop can follow, and the joint lurches at
:func:`scara_pin.tuning.stick_slip_lurch` while ``I`` still holds the breakaway. Unwinding at ``R``
left a light joint hunting around its goal in stick-slip (xArm 7's wrist +-0.02 rad under
``vs-eq``, SO-101's 0.017); at 4 R every catalog arm's final error is below 0.01 rad under every
sliding-mode law on the realistic plant (measured at 1, 2, 3, 4 and 10: 2 and 3 left four to six
arm-law pairs at 0.0104-0.0124; 10 raised the largest error to 0.057, SO-101's wrist under ``vs-eq``).
"""

INTEGRAL_GAINS = (
    Gain(
        "integral_rate",
        "integral-rate",
        "rate of the friction integral, >= 0 (0 = none) [N m/s or N/s]",
        allow_zero=True,
    ),
    Gain("integral_bound", "integral-bound", "bound of the friction integral, >= 0 [N m or N]", allow_zero=True),
    Gain(
        "integral_deadband",
        "integral-deadband",
        "error below which the friction integral holds, >= 0 [rad or m]",
        allow_zero=True,
    ),
)
"""The integral's three gains, declared once for every law that carries it (module doc)."""


class FrictionIntegral:
    """``I <- clip(I - T R sgn(sigma), -B, B)`` where the drive is not saturated and ``|e| > delta`` (module doc).

    Args:
        rate: ``R`` per joint, >= 0 [N m/s or N/s] (validated by the law's declared gain).
        bound: ``B`` per joint, >= 0 [N m or N].
        deadband: ``delta`` per joint, >= 0 [rad or m].
    """

    def __init__(self, rate: np.ndarray, bound: np.ndarray, deadband: np.ndarray) -> None:
        self._rate = np.asarray(rate, dtype=float)
        self._bound = np.asarray(bound, dtype=float)
        self._deadband = np.asarray(deadband, dtype=float)
        self.enabled = bool(np.any((self._rate > 0) & (self._bound > 0)))
        self.value = np.zeros_like(self._rate)
        self._last_time: float | None = None

    def reset(self, zeros: np.ndarray) -> None:
        """Start from no integral torque, shaped as ``zeros`` (one arm or a batch), and no last tick."""
        self.value = zeros
        self._last_time = None

    def add(self, t: float, torque: np.ndarray, sigma: np.ndarray, error: np.ndarray, limit: np.ndarray) -> np.ndarray:
        """Advance to time ``t`` [s] and return ``torque + I`` (a fresh array); the first tick after a reset holds.

        Args:
            t: this tick's time [s] (the loop's clock); a tick at or before the last one holds.
            torque: the law's torque without the integral [N m or N].
            sigma: the sliding variable the integral acts on (its sign sets the direction).
            error: the position error it acts on (the deadband is on its size).
            limit: the effort limit per joint: where ``|torque + I|`` reaches it, the integral holds.
        """
        elapsed = 0.0 if self._last_time is None else max(float(t) - self._last_time, 0.0)
        self._last_time = float(t)
        active = np.abs(torque + self.value) < limit
        moving = active & (np.abs(error) > self._deadband)
        step = np.where(moving, (elapsed * self._rate) * np.sign(sigma), 0.0)
        step = np.where(step * self.value > 0, RELEASE_FACTOR * step, step)  # unwinding: RELEASE_FACTOR
        self.value = np.clip(self.value - step, -self._bound, self._bound)
        return torque + self.value


class WithFrictionIntegral:
    """What a law that carries the integral shares: its three gains, validated, and ``friction_integral``.

    For :class:`~scara_pin.controllers.Controller` subclasses that declare :data:`INTEGRAL_GAINS`.
    """

    _friction_integral: FrictionIntegral

    def _init_friction_integral(self, rate, bound, deadband) -> None:
        """Validate the declared gains (``_gain`` names the offending one) and build the integral."""
        self.integral_rate = self._gain("integral_rate", rate)  # type: ignore[attr-defined]
        self.integral_bound = self._gain("integral_bound", bound)  # type: ignore[attr-defined]
        self.integral_deadband = self._gain("integral_deadband", deadband)  # type: ignore[attr-defined]
        self._friction_integral = FrictionIntegral(self.integral_rate, self.integral_bound, self.integral_deadband)

    @property
    def friction_integral(self) -> np.ndarray:
        """The friction integral's torque ``I`` [N m or N] (a copy; zeros where it is off)."""
        return self._friction_integral.value.copy()
