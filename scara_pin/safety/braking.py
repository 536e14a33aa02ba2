"""How the safety layer stops the arm: one braking model for the position guard and the safe state.

The position guard (:class:`~scara_pin.safety.PositionGuard`) asks a :class:`Braking` how far
each joint needs to stop; the braking safe state (:class:`~scara_pin.safety.SafeCommand`) asks
the same object for the torque that stops it there. Both read one model:

* the torque acts ``latency`` seconds after the state it was computed from (the drive's
  computation delay plus its torque lag); until then the arm coasts at ``v``;
* then every joint decelerates at the constant rate ``v / T`` (a straight line in velocity
  space: all joints stop together after ``T``). That takes the torque ``G(q) - H(q) v / T``
  (the Coriolis term aside), and ``T`` is the shortest time in which no joint ``j`` needs more
  than a fraction ``f`` of the effort it has left over gravity,

      ``T = max_j |(H(q) v)_j| / (f (effort_j - |G_j(q)|))``,

  rounded up to whole control periods (the drive holds each tick's torque: no stop is shorter
  than a tick, and a stop of whole ticks at a constant deceleration is exactly realisable);

  the fraction ``1 - f`` is left for the feedback below, the Coriolis torques and a model error;
* the friction the model believes in (:attr:`~scara_pin.Robot.friction`, zero unless given or
  identified) counts: its offset is held like gravity, and its Coulomb part brakes a moving joint
  ``j`` to the end of the stop where the braking torque pushes against its motion (``(H v)_j``
  of the sign of ``v_j``), so ``effort_j - |G_j|`` above becomes ``effort_j - |G_j + offset_j|``
  and ``f`` of it plus ``coulomb_j`` there (the viscous part fades with the speed: not counted);
* so joint ``i`` stops ``D_i = |v_i| (latency + T / 2)`` from where it was, and is held there.

For one joint ``i`` moving alone, ``T = |v_i| / a_i`` (before the rounding) and
``D_i = |v_i| latency + v_i^2 / (2 a_i)``
with ``a_i = min_j f (effort_j - |G_j|) / |H_ji|``: the deceleration its own effort allows against
its own inertia (``j = i``, ``f (effort - |G|) / H_ii``), or less where holding another joint ``j``
against the coupling torque ``H_ji a_i`` would take more than the fraction of that joint's.
A moving joint whose effort cannot beat gravity cannot brake (its distance is infinite); a joint
that cannot, elsewhere, does not slow the others (it is lost either way).

The safe state follows that plan rather than a law of its own: each tick it commands, through
the model's inverse dynamics ``H(q) a + C(q, v) v + G(q)``, the plan's deceleration for the
moment the torque will act (the mean over that tick: the last tick of a stop asks only for what
is left, so nothing chatters at zero speed) plus a critically damped feedback on the plan's
position and velocity, plus the model's friction at the plan's mean velocity over that tick
(the braking leaves the friction its part; unknown friction brakes harder, and the stop falls
short). The feedback makes the stop land where the guard predicted on a plant
that is heavier, rubs or lags (it uses the effort the fraction left), and it is the stiff,
damped hold once the arm has stopped. Its bandwidth is set by the latency: a loop that acts
``latency + one period`` late keeps a good phase margin below a fifth of the inverse.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..errors import InvalidArgument
from ..robot import Robot, is_real_number, wrap_angle

__all__ = ["Braking", "BrakingPlan"]

HOLD_BANDWIDTH_FACTOR = 0.3
"""The plan's feedback bandwidth is this over ``latency + control_period`` [rad/s]."""


class BrakingPlan(NamedTuple):
    """A stop planned from one measured state (joint coordinates, per joint).

    Attributes:
        t: when the state was measured [s].
        position: joint coordinates then [rad or m].
        velocity: joint velocity then [rad/s or m/s].
        latency: how long the arm coasts before the braking acts [s].
        stop_time: how long it then decelerates, every joint at ``velocity / stop_time`` [s].
    """

    t: float
    position: np.ndarray
    velocity: np.ndarray
    latency: float
    stop_time: float

    @property
    def stop_position(self) -> np.ndarray:
        """Where each joint comes to rest [rad or m] (continuous joints: not wrapped)."""
        return self.position + self.velocity * (self.latency + self.stop_time / 2.0)

    def sample(self, elapsed: float) -> tuple[np.ndarray, np.ndarray]:
        """Planned ``(position, velocity)`` ``elapsed`` seconds after :attr:`t`."""
        coast = min(max(elapsed, 0.0), self.latency)
        braking = min(max(elapsed - self.latency, 0.0), self.stop_time)
        if braking >= self.stop_time:  # stopped (or a plan that stops at once)
            return self.position + self.velocity * (coast + self.stop_time / 2.0), np.zeros_like(self.velocity)
        left = 1.0 - braking / self.stop_time
        position = self.position + self.velocity * (coast + braking * (1.0 + left) / 2.0)
        return position, self.velocity * left


class Braking:
    """The braking model the position guard and the braking safe state share (see the module).

    Args:
        robot: the controller's model (inertia, gravity, effort limits).
        control_period: the loop's period [s].
        latency: from a state to the torque computed from it acting at the joints [s], >= 0:
            the drive's computation delay plus its torque lag. Default one period (the torque
            computed from a state acts from the drive's next cycle). A
            :class:`~scara_pin.loop.SimulatedDriver` states its own
            (:attr:`~scara_pin.loop.SimulatedDriver.latency`), which the loop uses.
        brake_fraction: ``f``, the part of the effort left over gravity that braking plans on, in (0, 1].

    Attributes:
        hold_stiffness, hold_damping: the plan's feedback gains ``omega^2`` [1/s^2] and ``2 omega`` [1/s].
    """

    def __init__(self, robot: Robot, *, control_period: float, latency=None, brake_fraction=0.5) -> None:
        if not (is_real_number(control_period) and 0 < control_period < math.inf):
            raise InvalidArgument(f"control_period must be a finite number > 0 [s], got {control_period!r}")
        latency = control_period if latency is None else latency
        if not (is_real_number(latency) and 0 <= latency < math.inf):
            raise InvalidArgument(f"braking latency must be a finite number >= 0 [s], got {latency!r}")
        if not (is_real_number(brake_fraction) and 0 < brake_fraction <= 1):
            raise InvalidArgument(f"brake_fraction must be a number in (0, 1], got {brake_fraction!r}")
        self.robot = robot
        self.control_period = float(control_period)
        self.latency = float(latency)
        self.brake_fraction = float(brake_fraction)
        bandwidth = HOLD_BANDWIDTH_FACTOR / (self.latency + self.control_period)
        self.hold_stiffness = bandwidth * bandwidth
        self.hold_damping = 2.0 * bandwidth
        self._model, self._data = robot.model, robot.model.createData()
        self._effort = np.array(robot.effort_limit, dtype=float)
        self.friction = robot.friction
        self._continuous = robot.continuous_joints if robot.has_continuous else None

    def __repr__(self) -> str:
        return (
            f"Braking({self.robot.name!r}, control_period={self.control_period}, latency={self.latency}, "
            f"brake_fraction={self.brake_fraction})"
        )

    def _static(self, q: np.ndarray) -> np.ndarray:
        """The torque holding the arm at rest at ``q``: gravity and the model friction's offset [N m or N]."""
        return pin.computeGeneralizedGravity(self._model, self._data, q) + self.friction.offset

    def _stop(self, q: np.ndarray, v: np.ndarray) -> tuple[float, np.ndarray]:
        """``T`` [s] before its rounding to whole ticks, and which joints cannot hold gravity."""
        upper = pin.crba(self._model, self._data, q)  # the upper triangle of H
        momentum = np.triu(upper) @ v + np.triu(upper, 1).T @ v
        room = self.brake_fraction * (self._effort - np.abs(self._static(q)))
        able = room > 0.0
        # The model's Coulomb friction brakes a joint moving the way its braking torque pushes
        # against, to the end of the stop (its viscous part fades with the speed: not counted).
        helps = (v != 0.0) & (np.sign(momentum) == np.sign(v))
        capacity = room + np.where(helps, self.friction.coulomb, 0.0)
        need = np.abs(momentum[able]) / capacity[able]
        return (float(need.max()) if need.size else 0.0), ~able

    def _whole_ticks(self, stop_time: float) -> float:
        # The drive holds each tick's torque: no stop is shorter than a tick, and a stop of whole
        # ticks at a constant deceleration is exactly what it can do.
        if stop_time <= 0.0:
            return 0.0
        ticks = stop_time / self.control_period
        return math.ceil(ticks - 1e-9 * max(ticks, 1.0)) * self.control_period

    def stop_time(self, q: np.ndarray, v: np.ndarray) -> float:
        """``T`` [s]: how long the braking from ``(q, v)`` takes once it acts, in whole ticks (0 at rest)."""
        return self._whole_ticks(self._stop(q, np.asarray(v, dtype=float))[0])

    def stopping_distance(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Each joint's distance to stop from ``(q, v)``, ``|v_i| (latency + T / 2)`` [rad or m].

        Infinite for a moving joint whose effort cannot beat gravity.
        """
        return self.stopping_distances(q, v)[0]

    def stopping_distances(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`stopping_distance`, and a bound on it that does not jump as ``T`` rounds up a tick.

        The bound takes ``T`` as its value before the rounding plus one tick: the position guard
        extrapolates it from tick to tick.
        """
        v = np.asarray(v, dtype=float)
        raw, unable = self._stop(q, v)
        speed = np.abs(v)
        distance = speed * (self.latency + 0.5 * self._whole_ticks(raw))
        bound = speed * (self.latency + 0.5 * (raw + self.control_period))
        moving = unable & (v != 0.0)
        distance[moving] = math.inf
        bound[moving] = math.inf
        return distance, bound

    def plan(self, t: float, q: np.ndarray, v: np.ndarray) -> BrakingPlan:
        """The stop from the measured state ``(q, v)`` at ``t`` [s]."""
        v = np.array(v, dtype=float)
        return BrakingPlan(float(t), self.robot.coordinates(q), v, self.latency, self.stop_time(q, v))

    def torque(
        self, plan: BrakingPlan, t: float, q: np.ndarray, v: np.ndarray, feedback_velocity: np.ndarray | None = None
    ) -> np.ndarray:
        """The torque that keeps the arm on ``plan`` at the measured ``(q, v)`` at ``t``, within the effort limits.

        ``feedback_velocity``: the velocity the feedback damps (default ``v``; the safe state gives
        the difference of the last two measured positions, which lags a filtered velocity less).
        """
        elapsed = t - plan.t
        position, velocity = plan.sample(elapsed)
        # The mean planned acceleration over the tick this torque will act in.
        acting = elapsed + self.latency
        feedforward = (plan.sample(acting + self.control_period)[1] - plan.sample(acting)[1]) / self.control_period
        error = self.robot.coordinates(q) - position
        if self._continuous is not None:
            error[self._continuous] = wrap_angle(error[self._continuous])
        damped = v if feedback_velocity is None else feedback_velocity
        command = feedforward - self.hold_stiffness * error - self.hold_damping * (damped - velocity)
        tau = pin.rnea(self._model, self._data, q, v, command)
        # The model's friction at the plan's mean velocity over that tick: the braking leaves to the
        # friction what the plan counted on it for (and the coast is kept at speed), and at rest
        # only the offset is left (at the planned velocity, not the measured: nothing flips with noise).
        planned = 0.5 * (plan.sample(acting)[1] + plan.sample(acting + self.control_period)[1])
        tau += self.friction.feedforward(planned)
        return np.clip(tau, -self._effort, self._effort)

    def hold(self, q: np.ndarray) -> np.ndarray:
        """Gravity (and the model friction's offset) held at ``q``, within the effort limits.

        For a state whose velocity is unknown.
        """
        tau = self._static(q)
        return np.clip(tau, -self._effort, self._effort)
