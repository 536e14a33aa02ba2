"""What the control loop talks to: a driver that reads the measured state and writes the torque.

A :class:`Driver` is anything with ``read`` and ``write`` (and the two attributes below): a
vendor SDK's cyclic frame, a ROS topic pair (:mod:`scara_pin.ros`), a test double, or
:class:`SimulatedDriver`, the project's plant behind the same two calls.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np

from ..errors import InvalidArgument
from ..plant import Integrator, Plant
from ..results import SimulationResult, limit_violations, logged_positions
from ..robot import Robot, is_real_number

__all__ = ["Driver", "Measurement", "SimulatedDriver"]


class Measurement(NamedTuple):
    """One measured state.

    Attributes:
        t: when it was measured [s], on the driver's clock (a drive's stamp, or the monotonic clock).
        q: configuration, size nq (Pinocchio's: (cos, sin) pairs for continuous joints).
        v: joint velocity, size nv, when the drive measures it; None otherwise.
    """

    t: float
    q: np.ndarray
    v: np.ndarray | None


@runtime_checkable
class Driver(Protocol):
    """The interface of a robot (or a simulated one) to the control loop.

    Attributes:
        joint_names: the joints read and written, in the controller model's order.
        measures_velocity: whether :meth:`read` gives velocities (else the loop estimates them).
    """

    joint_names: tuple[str, ...]
    measures_velocity: bool

    def read(self, timeout: float) -> Measurement | None:
        """The newest state not read before, waiting up to ``timeout`` [s] for one (0: do not wait).

        Returns None when no new state came in time (the loop's stale-state watchdog counts these).
        """
        ...

    def write(self, torque: np.ndarray) -> None:
        """Command ``torque`` (size nv) [N m or N], held until the next write."""
        ...


class SimulatedDriver:
    """The project's plant (ideal or with effects) behind the :class:`Driver` calls.

    In lockstep (``realtime=False``) every :meth:`write` holds the torque for one control period
    (:meth:`Plant.delay` and :meth:`Plant.advance`, the calls :class:`~scara_pin.simulation.Simulation`
    makes) and :meth:`read` returns at once the state at ``t = k * control_period`` as the
    plant's sensors give it (:meth:`Plant.measure`). A loop run in lockstep with it therefore
    gives :class:`~scara_pin.simulation.Simulation`'s result bit for bit.

    With ``realtime=True`` the plant runs on the wall clock from the first :meth:`read` (which
    falls in the middle of period 0): a read
    steps it to the last whole period before now (under the torque last written) and returns that
    period's state, waiting for the next one if it was read already. A torque written within its
    period acts over that whole period, as in lockstep; a write that comes after its period ended
    acts from the next one (a late tick is one tick of delay, as on a real drive).

    Args:
        plant: a :class:`~scara_pin.robot.Robot` (the ideal plant) or a :class:`~scara_pin.plant.Plant`.
        control_period: the period of one write [s].
        plant_substeps: plant integration steps per period.
        integrator: the rigid-body integrator for a bare robot (a Plant brings its own).
        initial_position: joint coordinates at the start (size nv).
        initial_velocity: joint velocity at the start (default zero).
        realtime: step by the wall clock instead of by the writes.
        measures_velocity: report the plant's (measured) velocity; False: positions only, as
            drives without a velocity output do (the loop then needs an estimator).

    Attributes:
        true_t, true_q, true_v: the plant's true state at each read (lists), for comparing what
            the loop measured with what happened.
        applied_torque: per control period stepped, the mean torque the rigid body felt over it
            (after the plant's delay and actuator lag): what a drive's current sensor would report.
    """

    def __init__(
        self,
        plant: Robot | Plant,
        *,
        control_period: float = 1e-3,
        plant_substeps: int = 1,
        integrator: Integrator | str = Integrator.RK4,
        initial_position,
        initial_velocity=None,
        realtime: bool = False,
        measures_velocity: bool = True,
    ) -> None:
        Integrator.parse(integrator)
        if isinstance(plant, Robot):
            plant = Plant(plant, integrator=integrator)
        if not isinstance(plant, Plant) or plant.batch is not None:
            raise InvalidArgument(f"plant must be a scara_pin Robot or a single Plant, got {type(plant).__name__}")
        if not (is_real_number(control_period) and 0 < control_period < math.inf):
            raise InvalidArgument(f"control_period must be a finite number > 0 [s], got {control_period!r}")
        if isinstance(plant_substeps, bool) or not isinstance(plant_substeps, int) or plant_substeps < 1:
            raise InvalidArgument(f"plant_substeps must be a whole number >= 1, got {plant_substeps!r}")
        for name, flag in (("realtime", realtime), ("measures_velocity", measures_velocity)):
            if not isinstance(flag, bool):
                raise InvalidArgument(f"{name} must be true or false, got {flag!r}")
        self.measures_velocity = measures_velocity
        robot = plant.robot
        velocity = np.zeros(robot.nv) if initial_velocity is None else initial_velocity
        self._q0, self._v0 = robot.check_state(robot.configuration(initial_position), velocity)
        self.plant = plant
        self.robot = robot
        self.joint_names = robot.joint_names
        self.control_period = float(control_period)
        self.plant_substeps = plant_substeps
        self.plant_step = self.control_period / plant_substeps
        self.integrator = plant.rigid_body.integrator.value
        self.realtime = realtime
        self.reset()

    def reset(self) -> None:
        """Back to the initial state at t = 0 (the wall clock restarts at the next read)."""
        self._q, self._v = self._q0.copy(), self._v0.copy()
        self.plant.reset(self._q)
        self._tick = 0  # the period the plant is at
        self._read_tick = -1  # the last period whose state was read
        self._held = np.zeros(self.robot.nv)
        self._clock_start: float | None = None
        self.true_t: list[float] = []
        self.true_q: list[np.ndarray] = []
        self.true_v: list[np.ndarray] = []
        self.applied_torque: list[np.ndarray] = []

    @property
    def latency(self) -> float:
        """From a state to the torque computed from it acting [s]: the plant's delay and torque lag.

        ``delay_ticks`` control periods (a torque written at a tick acts from that many ticks on)
        plus the slowest joint's actuator time constant (a first-order lag's torque arrives, in
        the mean, one time constant late); 0 for the ideal plant, whose written torque acts over
        the period just read. The loop's braking model plans with it
        (:class:`~scara_pin.safety.Braking`).
        """
        plant = self.plant
        delay = 0 if plant.delay_line is None else plant.delay_line.ticks
        lag = 0.0 if plant.actuator is None else float(np.max(plant.actuator.time_constant, initial=0.0))
        return delay * self.control_period + lag

    @property
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The plant's true ``(q, v)`` now (copies)."""
        return self._q.copy(), self._v.copy()

    def _advance(self, torque: np.ndarray) -> None:
        """One control period on under ``torque``."""
        plant = self.plant
        acting = plant.delay(torque)
        lag = plant.actuator
        start = np.zeros(0) if lag is None else lag.torque.copy()
        self._q, self._v = plant.advance(self._q, self._v, acting, self.control_period, self.plant_substeps)
        if lag is not None:  # T tau' = command - tau: the period's mean is command - T (tau_end - tau_start) / period
            acting = acting - lag.time_constant * (lag.torque - start) / self.control_period
        self.applied_torque.append(np.array(acting, dtype=float))
        self._tick += 1

    def _wall_tick(self) -> int:
        if self._clock_start is None:
            # Half a period back: a loop that reads once a period then reads mid-period, where a
            # little jitter does not make it read the same period twice or skip one.
            self._clock_start = time.monotonic() - 0.5 * self.control_period
        return int((time.monotonic() - self._clock_start) / self.control_period)

    def read(self, timeout: float = 0.0) -> Measurement | None:
        """The state of the current period, once (see the class); None if it was read already."""
        if self.realtime:
            deadline = time.monotonic() + max(float(timeout), 0.0)
            while True:
                now_tick = self._wall_tick()
                while self._tick < now_tick:
                    self._advance(self._held)
                if self._tick > self._read_tick:
                    break
                wait = deadline - time.monotonic()
                if wait <= 0:
                    return None
                next_tick = self._clock_start + (self._tick + 1) * self.control_period  # type: ignore[operator]
                time.sleep(max(min(wait, next_tick - time.monotonic()), 0.0))
        elif self._tick == self._read_tick:
            return None
        self._read_tick = self._tick
        t = self._tick * self.control_period
        q, v = self._q, self._v
        self.true_t.append(t)
        self.true_q.append(q)
        self.true_v.append(v)
        measured_q, measured_v = self.plant.measure(q, v, self.control_period)
        return Measurement(t, measured_q, measured_v if self.measures_velocity else None)

    def write(self, torque: np.ndarray) -> None:
        """Hold ``torque`` (lockstep: for the period just read, stepping the plant)."""
        if self.realtime:
            now_tick = self._wall_tick()
            while self._tick < now_tick:  # the periods that ended before this write ran on the old torque
                self._advance(self._held)
            self._held = np.array(torque, dtype=float)
        else:
            self._advance(torque)

    def true_result(self, result: SimulationResult) -> SimulationResult:
        """``result`` (a loop's log of a run on this driver) with the plant's true states instead of the measured.

        For a run in lockstep, this is the result :class:`~scara_pin.simulation.Simulation` gives
        for the same plant, controller and reference (its logs hold the true state).
        """
        n = len(result.t)
        if len(self.true_q) < n:
            raise InvalidArgument(f"the driver logged {len(self.true_q)} states, the result has {n} ticks")
        q = np.array(self.true_q[:n])
        position = logged_positions(self.robot, q, result.reference.q[0])
        violations = limit_violations(
            self.robot.joint_names, position, result.t, self.robot.position_lower, self.robot.position_upper
        )
        return dataclasses.replace(
            result, q=q, position=position, v=np.array(self.true_v[:n]), joint_limit_violations=violations
        )
