"""The control loop: one tick's code for a simulated arm and a real one.

Each tick reads the measured state from a :class:`~scara_pin.loop.Driver`, estimates the
velocity where the drive gives none, samples the reference at the measured time, runs the law,
lets the guards shape and check the torque (:mod:`scara_pin.safety`), writes it and logs the tick.
The loop is paced by the driver (a read that waits for the next state, as a drive's cyclic frame
or a ROS subscription does) or by the monotonic clock at a fixed rate; either way the law gets
the measured time, not ``k T``, so an overrun does not shift the reference.

It logs into the same :class:`~scara_pin.results.SimulationResult` a simulation gives, so
``scara-pin view``, ``--plot``, the metrics and the npz/CSV files serve a log from a real arm
alike; the loop's own figures (overruns, compute time, trips) are in its ``metadata["loop"]``.
"""

from __future__ import annotations

import enum
import math
import threading
import time
import warnings
from collections.abc import Sequence
from types import EllipsisType
from typing import NamedTuple

import numpy as np

from ..controllers import Controller
from ..errors import InvalidArgument, InvalidState
from ..metrics import with_tool_path
from ..results import SimulationResult, build_result
from ..robot import is_real_number
from ..safety import Guard, SafeCommand, SafeState, TickView, Trip, default_guards
from ..simulation import tick_count
from ..trajectories import Reference, Trajectory
from .preflight import HardwareWarning, preflight

__all__ = ["ControlLoop", "LoopResult", "Pacing"]


class Pacing(enum.Enum):
    """What sets the loop's rhythm.

    * ``DRIVER``: each tick waits for the driver's next state (up to one control period; a read
      that times out is a stale tick).
    * ``CLOCK``: ticks at a fixed rate on the monotonic clock; each tick takes the newest state.
    """

    DRIVER = "driver"
    CLOCK = "clock"

    @classmethod
    def parse(cls, value: Pacing | str) -> Pacing:
        """The pacing named ``value``, or InvalidArgument listing them."""
        try:
            return cls(value)
        except ValueError:
            raise InvalidArgument(f"unknown pacing {value!r}; known: {[p.value for p in cls]}") from None


class LoopResult(NamedTuple):
    """What a run of the loop gives.

    Attributes:
        result: the log (measured ``t``, ``q``, ``v``; the written ``tau``; the law's ``sigma``,
            NaN where the law did not run), one row per tick that had a fresh state.
        trips: the guards' trips, in order (at most one per trip-and-reset).
        overruns: ticks whose work (read to write) took longer than a control period, or, paced
            by the clock, that ended after the next tick was due.
        late_states: fresh states that came more than 1.5 periods after the previous one.
        stale_ticks: ticks without a fresh state.
        compute_time: each logged tick's work from the read's return to the write's [s].
        warnings: what the pre-run checks found.
    """

    result: SimulationResult
    trips: tuple[Trip, ...]
    overruns: int
    late_states: int
    stale_ticks: int
    compute_time: np.ndarray
    warnings: tuple[str, ...]

    @property
    def tripped(self) -> bool:
        """Whether any guard tripped."""
        return bool(self.trips)


class ControlLoop:
    """Runs a controller against a driver, guarded; build it, then :meth:`run`.

    Args:
        controller: the law.
        reference: the desired motion (the law gets ``reference.sample(t)`` at the measured time).
        driver: the arm (:class:`~scara_pin.loop.Driver`); its joints must be the controller's.
        control_period: the loop's period [s] (a law that predicts over its tick must assume it).
        pacing: :class:`Pacing` or its name.
        guards: the guards, checked in order; None: :func:`~scara_pin.safety.default_guards`
            (every guard whose bound the URDF or the law gives); ``[]``: none.
        safe_state: what a trip commands (:class:`~scara_pin.safety.SafeState`): ``"damping"``
            (gravity-compensated damping within the effort limits) or ``"zero"``.
        damping_time: the safe damping's velocity time constant [s].
        estimator: a velocity estimator (:mod:`scara_pin.estimation`) for drives without
            velocities (``reset(position)``, ``update(position, dt) -> velocity``); required then.
        stale_periods: the default stale-state watchdog's bound [periods].
        give_up_after: end the run after this long without a fresh state [s] (None: wait until
            :meth:`stop`).
        check: run the pre-run checks (:func:`~scara_pin.loop.preflight`), which warn
            (:class:`~scara_pin.loop.HardwareWarning`) about a law that will chatter or a
            switching gain above the effort limit.
        allow_period_mismatch: let a law that assumes another control period run anyway.
        final_torque: ``"zero"`` (default) or ``"safe"``: what the loop writes when a run ends.
        duration: how long :meth:`run` runs by default [s] (None: until :meth:`stop`).
        tool_frame: the frame whose path the log carries (:func:`~scara_pin.metrics.tool_path`;
            default the robot's tool).
        metadata: facts saved with the log.

    Raises:
        InvalidArgument: a bad argument (the message names it and what is allowed).
    """

    def __init__(
        self,
        controller: Controller,
        reference: Trajectory,
        driver,
        *,
        control_period: float = 1e-3,
        pacing: Pacing | str = Pacing.DRIVER,
        guards: Sequence[Guard] | None = None,
        safe_state: SafeState | str = SafeState.DAMPING,
        damping_time: float = 0.02,
        estimator=None,
        stale_periods: int = 3,
        give_up_after: float | None = 10.0,
        check: bool = True,
        allow_period_mismatch: bool = False,
        final_torque: str = "zero",
        duration: float | None = None,
        tool_frame: str | None = None,
        metadata: dict | None = None,
    ) -> None:
        if not isinstance(controller, Controller):
            raise InvalidArgument(f"controller must be a scara_pin Controller, got {type(controller).__name__}")
        robot = controller.robot
        if not isinstance(reference, Trajectory):
            raise InvalidArgument(f"reference must be a Trajectory, got {type(reference).__name__}")
        if reference.nv != robot.nv:
            raise InvalidArgument(f"reference has {reference.nv} joints, the controller's model {robot.nv}")
        if not all(callable(getattr(driver, name, None)) for name in ("read", "write")):
            raise InvalidArgument(f"driver must have read(timeout) and write(torque), got {type(driver).__name__}")
        names = tuple(getattr(driver, "joint_names", ()))
        if names != robot.joint_names:
            raise InvalidArgument(f"driver joints {list(names)} differ from the controller's {list(robot.joint_names)}")
        if not (is_real_number(control_period) and 0 < control_period < math.inf):
            raise InvalidArgument(f"control_period must be a finite number > 0 [s], got {control_period!r}")
        if give_up_after is not None and not (is_real_number(give_up_after) and 0 < give_up_after < math.inf):
            raise InvalidArgument(f"give_up_after must be a finite number > 0 [s] or None, got {give_up_after!r}")
        if final_torque not in ("zero", "safe"):
            raise InvalidArgument(f"final_torque must be 'zero' or 'safe', got {final_torque!r}")
        if not getattr(driver, "measures_velocity", True) and estimator is None:
            raise InvalidArgument(
                f"driver {type(driver).__name__} measures no velocity: give an estimator (scara_pin.estimation)"
            )
        if estimator is not None and not all(callable(getattr(estimator, n, None)) for n in ("reset", "update")):
            raise InvalidArgument(
                f"estimator must have reset(position) and update(position, dt), got {type(estimator).__name__}"
            )
        self.controller = controller
        self.reference = reference
        self.driver = driver
        self.control_period = float(control_period)
        self.pacing = Pacing.parse(pacing)
        if guards is None:
            guards = default_guards(controller, reference, self.control_period, stale_periods=stale_periods)
        guards = list(guards)
        for guard in guards:
            if not isinstance(guard, Guard):
                raise InvalidArgument(f"guards must be scara_pin.safety Guard objects, got {type(guard).__name__}")
        self.guards = guards
        self.safe = SafeCommand(robot, safe_state, damping_time=damping_time)
        self.estimator = estimator
        self.give_up_after = None if give_up_after is None else float(give_up_after)
        self.final_torque = final_torque
        self.duration = self._duration(duration)
        self.tool_frame = robot.model.frames[robot.frame_id(tool_frame)].name  # UnknownFrame now, not after a run
        self.metadata = dict(metadata or {})
        self.warnings: list[str] = []
        if check:
            self.warnings = preflight(controller, reference, self.control_period, allow_period_mismatch)
            for finding in self.warnings:
                warnings.warn(finding, HardwareWarning, stacklevel=2)
        self._stop = threading.Event()
        self._reset_requested = threading.Event()
        self._tripped: Trip | None = None

    def __repr__(self) -> str:
        return (
            f"ControlLoop(controller={self.controller.name!r}, driver={type(self.driver).__name__}, "
            f"control_period={self.control_period}, pacing={self.pacing.value}, "
            f"guards={[g.name for g in self.guards]}, safe_state={self.safe.state.value})"
        )

    def stop(self) -> None:
        """End the run after the current tick (safe to call from another thread or a signal handler)."""
        self._stop.set()

    def reset_trip(self) -> None:
        """The user's acknowledgement of a trip: the law runs again from the next fresh state."""
        self._reset_requested.set()

    @property
    def trip(self) -> Trip | None:
        """The trip the loop is in, or None."""
        return self._tripped

    def _duration(self, duration) -> float | None:
        """A run's duration, checked: a finite number > 0 whose log fits in memory, or None (until stop())."""
        if duration is None:
            return None
        if not (is_real_number(duration) and 0 < duration < math.inf):
            raise InvalidArgument(f"duration must be a finite number > 0 [s] or None, got {duration!r}")
        tick_count(float(duration), self.control_period, self.controller.robot)  # its log must fit in memory
        return float(duration)

    def run(self, duration: float | EllipsisType | None = ...) -> LoopResult:
        """Run until the measured time reaches ``duration`` [s] (None: until :meth:`stop`; default :attr:`duration`).

        The run also ends after :attr:`give_up_after` seconds without a fresh state. When it
        ends, the loop writes zero torque (``final_torque="safe"``: the safe state's) once; it
        does so too before an exception leaves it (Ctrl-C, a driver's error), which it re-raises.
        For a clean stop that keeps the log, call :meth:`stop` (from a signal handler, say).
        """
        duration = self.duration if duration is ... else self._duration(duration)
        controller, reference, driver, robot = self.controller, self.reference, self.driver, self.controller.robot
        period = self.control_period
        end = math.inf if duration is None else float(duration) - 0.5 * period
        paced_by_driver = self.pacing is Pacing.DRIVER
        guards, estimator, safe = self.guards, self.estimator, self.safe
        shapers = [g for g in guards if type(g).limit is not Guard.limit]
        controller.reset()
        for guard in guards:
            guard.reset()
        self._stop.clear()
        self._reset_requested.clear()
        self._tripped = None
        has_sigma = controller.sigma is not None
        plain = not robot.has_continuous
        rows_t: list[float] = []
        rows_q: list[np.ndarray] = []
        rows_v: list[np.ndarray] = []
        rows_tau: list[np.ndarray] = []
        rows_ref: list[Reference] = []
        records: list = []
        compute: list[float] = []
        trips: list[Trip] = []
        overruns = late = stale = 0
        last = np.zeros(robot.nv)
        t0: float | None = None
        t_prev: float | None = None
        known: tuple | None = None  # the last fresh (t, q, position, v, reference)
        silent_since = time.monotonic()
        deadline = time.perf_counter()
        try:
            while not self._stop.is_set():
                if paced_by_driver:
                    measurement = driver.read(period)
                else:
                    deadline += period
                    _sleep_until(deadline)
                    measurement = driver.read(0.0)
                began = time.perf_counter()
                fresh = measurement is not None and (t0 is None or t_prev is None or measurement.t - t0 > t_prev)
                if self._reset_requested.is_set():
                    self._reset_requested.clear()
                    self._tripped = None
                    controller.reset()
                    for guard in guards:
                        guard.reset()
                if not fresh:
                    stale += 1
                    if self.give_up_after is not None and time.monotonic() - silent_since > self.give_up_after:
                        break
                    if known is None or self._tripped is not None:
                        continue  # nothing known yet, or safe already: silence until states come back
                    known_t, known_q, known_position, known_v, known_ref = known
                    view = TickView(
                        known_t + period, period, False, known_q, known_position, known_v, known_ref, None, last
                    )
                    trip = _first_trip(guards, view)
                    if trip is not None:
                        trips.append(trip)
                        self._tripped = trip
                        last = safe.torque(known_q, None)  # held against gravity, velocity unknown
                        driver.write(last)
                    continue
                silent_since = time.monotonic()
                if t0 is None:
                    t0 = measurement.t
                t = measurement.t - t0
                dt = period if t_prev is None else t - t_prev
                if t_prev is not None and dt > 1.5 * period:
                    late += 1
                q = np.array(measurement.q, dtype=float)  # the loop's own copy: a driver may reuse its buffer
                if q.shape != (robot.nq,):
                    raise InvalidState(f"the driver's q has shape {q.shape}, the model needs ({robot.nq},)")
                position = q if plain else robot.coordinates(q)
                if measurement.v is not None:
                    v = np.array(measurement.v, dtype=float)
                    if v.shape != (robot.nv,):
                        raise InvalidState(f"the driver's v has shape {v.shape}, the model needs ({robot.nv},)")
                elif t_prev is None:
                    estimator.reset(position)
                    v = np.zeros(robot.nv)
                else:
                    v = estimator.update(position, dt)
                t_prev = t
                ref = reference.sample(t)
                known = (t, q, position, v, ref)
                record = None
                if self._tripped is None:
                    try:
                        law = controller.compute(t, q, v, ref)
                    except InvalidState:  # a non-finite torque: the finite guard names the state's fault
                        law = None
                    if has_sigma and law is not None:
                        record = controller.sigma_record()
                    view = TickView(t, dt, True, q, position, v, ref, law, last)
                    trip = _first_trip(guards, view)
                    if trip is None and law is not None:
                        tau = law
                        for guard in shapers:
                            tau = guard.limit(view, tau)
                    else:  # whatever the guards: a torque that is not finite is never written
                        trip = trip or Trip(
                            "finite", "the law gave no finite torque for this state", None, t, math.nan, 0.0
                        )
                        trips.append(trip)
                        self._tripped = trip
                if self._tripped is not None:
                    finite = np.isfinite(v).all() and np.isfinite(q).all()
                    tau = safe.torque(q, v) if finite else safe.torque(_finite_configuration(q, rows_q), None)
                driver.write(tau)
                last = tau
                work = time.perf_counter() - began
                compute.append(work)
                if paced_by_driver:
                    overruns += work > period
                elif time.perf_counter() > deadline + period:
                    overruns += 1
                    deadline = time.perf_counter()  # do not try to catch up: the next tick is a period on
                rows_t.append(t)
                rows_q.append(q)
                rows_v.append(v)
                rows_tau.append(tau)
                rows_ref.append(ref)
                records.append(record)
                if t >= end:
                    break
        except BaseException:  # Ctrl-C or a drive's error: the drive must not keep the law's last torque
            if known is not None:
                self._write_final(known[1], rows_q)
            raise
        if known is not None:
            self._write_final(known[1], rows_q)
        if not rows_t:
            raise InvalidState("the loop got no state from the driver: nothing to log")
        result = self._result(rows_t, rows_q, rows_v, rows_tau, rows_ref, records, has_sigma, trips, compute)
        stats = {"overruns": overruns, "late_states": late, "stale_ticks": stale}
        result.metadata["loop"].update(stats)
        return LoopResult(result, tuple(trips), overruns, late, stale, np.array(compute), tuple(self.warnings))

    def _write_final(self, q: np.ndarray, logged: list[np.ndarray]) -> None:
        """The command a run ends on: zero torque, or the safe state's held against gravity."""
        if self.final_torque == "zero":
            self.driver.write(np.zeros(self.controller.robot.nv))
        else:
            self.driver.write(self.safe.torque(_finite_configuration(q, logged), None))

    def _result(self, rows_t, rows_q, rows_v, rows_tau, rows_ref, records, has_sigma, trips, compute):
        controller, robot = self.controller, self.controller.robot
        t = np.array(rows_t)
        q = np.array(rows_q)
        v = np.array(rows_v)
        tau = np.array(rows_tau)
        reference = Reference(
            np.array([r.q for r in rows_ref]), np.array([r.v for r in rows_ref]), np.array([r.a for r in rows_ref])
        )
        sigma = None
        if has_sigma:
            computed = [r for r in records if r is not None]
            sigma = np.full((len(records), robot.nv), np.nan)
            if computed:
                sigma[[r is not None for r in records]] = controller.sigma_history(computed)
        work = np.array(compute)
        metadata = dict(self.metadata)
        metadata.setdefault("robot", {"spec": robot.name if robot.source == "generated" else robot.source})
        metadata["loop"] = {
            "pacing": self.pacing.value,
            "driver": type(self.driver).__name__,
            "guards": [g.describe() for g in self.guards],
            "safe_state": self.safe.state.value,
            "trips": [trip.as_dict() for trip in trips],
            "compute_time_us": {
                "median": float(np.median(work) * 1e6),
                "p99": float(np.percentile(work, 99) * 1e6),
                "max": float(work.max() * 1e6),
            },
            "warnings": list(self.warnings),
        }
        result = build_result(
            robot,
            controller=controller.name,
            t=t,
            q=q,
            v=v,
            reference=reference,
            tau=tau,
            sigma=sigma,
            effort_limit=robot.effort_limit,
            control_period=self.control_period,
            plant_step=float(getattr(self.driver, "plant_step", self.control_period)),
            integrator=str(getattr(self.driver, "integrator", "hardware")),
            wall_time_s=float(work.sum()),
            parameters=controller.parameters(),
            metadata=metadata,
        )
        return with_tool_path(result, robot, self.tool_frame)


def _finite_configuration(q: np.ndarray, logged: list[np.ndarray]) -> np.ndarray:
    """``q`` where it is finite, else the last finite logged configuration (for the safe torque)."""
    if np.isfinite(q).all():
        return q
    for earlier in reversed(logged):
        if np.isfinite(earlier).all():
            return earlier
    return np.nan_to_num(q)


def _first_trip(guards: Sequence[Guard], view: TickView) -> Trip | None:
    for guard in guards:
        trip = guard.check(view)
        if trip is not None:
            return trip
    return None


def _sleep_until(deadline: float) -> None:
    """Sleep most of the wait, spin the rest (sleep overshoots by ~0.1 ms)."""
    wait = deadline - time.perf_counter()
    if wait > 3e-4:
        time.sleep(wait - 2e-4)
    while time.perf_counter() < deadline:
        pass
