"""Sampled-data closed loop: a controller at a fixed period with zero-order hold, a plant on ABA.

The controller runs every ``control_period`` and its torque is held constant until the next
tick (zero-order hold). Between ticks the plant, a :class:`~scara_pin.robot.Robot` that may
differ from the controller's model (``with_mass_scale``), is integrated by Pinocchio's ABA with
a fixed-step integrator: classical RK4 by default, ``plant_substeps`` steps per control period
(plant step = control_period / plant_substeps). Because the torque is constant over a tick, the
plant's right-hand side is smooth inside each step and RK4 keeps its fourth order.

Build and run are separate: a :class:`Simulation` can be inspected before :meth:`Simulation.run`.

Batches: :class:`BatchSimulation` runs many plants of one arm (other masses, payloads, friction,
sensor seeds) under one controller and reference in lockstep: every law, plant effect and
integrator step is one numpy operation on ``(batch, nv)`` arrays, the model calls one call on a
forest of the members (:mod:`scara_pin.dynamics`). It is the same loop as a single run's, on
arrays with a leading batch axis, so each member's result is bit for bit the one its plant gives
alone.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Sequence

import numpy as np

from .controllers import Controller
from .errors import DivergenceError, InvalidArgument, InvalidState
from .plant import Integrator, Plant
from .results import SimulationResult, build_result
from .robot import Robot, is_real_number
from .trajectories import Reference, Trajectory

# Integrator is re-exported from .plant.
__all__ = ["BatchSimulation", "Integrator", "Simulation", "physical_memory", "simulate", "tick_count"]


class Simulation:
    """A configured closed-loop run; call :meth:`run` to execute it.

    Args:
        plant: the simulated robot (may differ from ``controller.robot``), or a
            :class:`~scara_pin.plant.Plant` with effects (its own integrator is then used).
        controller: the controller, called once per control period.
        reference: the desired trajectory (joint coordinates of the plant).
        duration: simulated time [s], > 0.
        control_period: controller sampling period [s], > 0 (the paper: 1 ms).
        plant_substeps: plant integration steps per control period, >= 1.
        integrator: :class:`Integrator` or its name (``"rk4"``, ``"euler"``).
        initial_position: start joint coordinates; default ``reference.start``.
        initial_velocity: start joint velocity; default zero.
        metadata: extra facts saved with the result (scenario, command line ...).
        warnings: findings to show before the run (a scenario's: URDF, effort, gain coverage).
        allow_period_mismatch: run a law that predicts over its own control period (``vs-implicit``,
            ``sta``) at another period; refused unless this says so.

    Raises:
        InvalidArgument: a value of the wrong type or range, or a controller built for another
            control period than ``control_period`` (unless ``allow_period_mismatch``).
    """

    _batch: int | None = None

    def __init__(
        self,
        plant: Robot | Plant,
        controller: Controller,
        reference: Trajectory,
        *,
        duration: float,
        control_period: float = 1e-3,
        plant_substeps: int = 1,
        integrator: Integrator | str = Integrator.RK4,
        initial_position=None,
        initial_velocity=None,
        metadata: dict | None = None,
        warnings: list[str] | None = None,
        allow_period_mismatch: bool = False,
    ) -> None:
        Integrator.parse(integrator)  # checked even where a given Plant brings its own
        effects = _as_plant(plant, integrator, "plant")
        plant = effects.robot
        self._configure(effects, controller, reference, duration, control_period, plant_substeps)
        _check_period(controller, self.control_period, allow_period_mismatch)
        self.initial_q, self.initial_v = _initial_state(plant, reference, initial_position, initial_velocity)
        self.metadata = _with_robot(_checked_metadata(metadata), plant)
        self.warnings = _checked_warnings(warnings)

    def _configure(self, effects: Plant, controller, reference, duration, control_period, plant_substeps) -> None:
        """Check and keep what a single run and a batch have alike (the plant's rigid body checked its robot)."""
        plant = effects.robot
        if not isinstance(controller, Controller):
            raise InvalidArgument(f"controller must be a scara_pin Controller, got {type(controller).__name__}")
        if controller.robot.nv != plant.nv or controller.robot.joint_names != plant.joint_names:
            raise InvalidArgument(
                f"controller model joints {list(controller.robot.joint_names)} differ from the plant's "
                f"{list(plant.joint_names)}"
            )
        if not isinstance(reference, Trajectory):
            raise InvalidArgument(f"reference must be a Trajectory, got {type(reference).__name__}")
        if reference.nv != plant.nv:
            raise InvalidArgument(f"reference has {reference.nv} joints, the plant {plant.nv}")
        for name, value in (("duration", duration), ("control_period", control_period)):
            if not (is_real_number(value) and math.isfinite(value) and value > 0):
                raise InvalidArgument(f"{name} must be a finite number > 0 [s], got {value!r}")
        if control_period > duration:
            raise InvalidArgument(f"control_period {control_period} s is longer than the duration {duration} s")
        if isinstance(plant_substeps, bool) or not isinstance(plant_substeps, (int, np.integer)) or plant_substeps < 1:
            raise InvalidArgument(f"plant_substeps must be an integer >= 1, got {plant_substeps!r}")
        self.n_ticks = tick_count(float(duration), float(control_period), plant, effects.batch or 1)
        self.plant = plant
        self.effects = effects
        self.integrator = effects.rigid_body.integrator  # a given Plant brings its own
        self.controller = controller
        self.reference = reference
        self.duration = float(duration)
        self.control_period = float(control_period)
        self.plant_substeps = int(plant_substeps)
        self.plant_step = self.control_period / self.plant_substeps
        self._bounded = plant.bounded_joints
        self._bounded_q = plant.configuration_index[self._bounded]
        # Per bounded joint: a run ends once the joint is a whole joint range past a limit.
        span = plant.position_upper[self._bounded] - plant.position_lower[self._bounded]
        self._far_lower = plant.position_lower[self._bounded] - span
        self._far_upper = plant.position_upper[self._bounded] + span

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(plant={self.plant.name!r}, controller={self.controller.name!r}, "
            f"duration={self.duration}, control_period={self.control_period}, plant_step={self.plant_step}, "
            f"integrator={self.integrator.value})"
        )

    def run(self) -> SimulationResult:
        """Simulate and return the result; the controller is reset first.

        Raises:
            DivergenceError: the state became non-finite or a joint went a whole range past its
                limit; the message names the time and the joint.
        """
        logs = self._loop(self.initial_q, self.initial_v)
        return self._result(self.plant, logs, self.metadata)

    def _loop(self, initial_q: np.ndarray, initial_v: np.ndarray) -> _Logs:
        """The closed loop on one arm's state, (nq,) and (nv,), or a batch's, (batch, nq) and (batch, nv).

        The state's health (finite, within a joint range of the limits) is looked at every
        :data:`_CHECK_TICKS` ticks and when the controller refuses a non-finite state, to stop a
        diverging run early, and on the whole log at the end: a diverging plant is reported at
        the first tick it was non-finite or far past a limit.
        """
        controller, effects = self.controller, self.effects
        controller.reset(self._batch)
        wall_start = time.perf_counter()
        n = self.n_ticks + 1
        times = np.arange(n) * self.control_period
        ref = self.reference.sample_many(times)
        references = list(map(Reference, ref.q, ref.v, ref.a))
        clock = times.tolist()
        q, v = initial_q.copy(), initial_v.copy()
        has_sigma = controller.sigma is not None
        rows = _Rows(has_sigma)
        log_q, log_v, log_tau, log_sigma = rows.q.append, rows.v.append, rows.tau.append, rows.sigma.append
        sigma_record = controller.sigma_record
        h, substeps, period = self.plant_step, self.plant_substeps, self.control_period
        step, compute = effects.rigid_body.step, controller.compute
        effects.reset(q)
        ideal = effects.ideal
        for k in range(n):
            log_q(q)
            log_v(v)
            if k % _CHECK_TICKS == 0 and self._first_bad(q[None], v[None]) is not None:
                self._check(np.array(rows.q), np.array(rows.v), times)
            try:
                if ideal:
                    tau = compute(clock[k], q, v, references[k])
                else:
                    measured_q, measured_v = effects.measure(q, v, period)
                    tau = compute(clock[k], measured_q, measured_v, references[k])
            except InvalidState:  # a diverged plant is reported as such
                self._check(np.array(rows.q), np.array(rows.v), times)
                raise
            log_tau(tau)
            if has_sigma:
                log_sigma(sigma_record())
            if k == n - 1:
                break
            if ideal and substeps == 1:
                q, v = step(q, v, tau, h)
            elif ideal:
                for _ in range(substeps):
                    q, v = step(q, v, tau, h)
            else:
                q, v = effects.advance(q, v, effects.delay(tau), period, substeps)
        logs = _Logs(rows, times, ref, controller)
        self._check(logs.q, logs.v, times)
        logs.wall_time = time.perf_counter() - wall_start
        return logs

    def _first_bad(self, q: np.ndarray, v: np.ndarray) -> tuple[int, str] | None:
        """The first row of (ticks, [batch,] n) logs whose state is non-finite or far past a limit, and why."""
        count = q.shape[0]
        with np.errstate(invalid="ignore"):
            finite = np.isfinite(q).reshape(count, -1).all(axis=1) & np.isfinite(v).reshape(count, -1).all(axis=1)
            bad = ~finite
            if self._bounded_q.size:
                position = q[..., self._bounded_q]
                bad |= ((position < self._far_lower) | (position > self._far_upper)).reshape(count, -1).any(axis=1)
        if not bad.any():
            return None
        tick = int(np.flatnonzero(bad)[0])
        return tick, "a joint is a whole joint range past its limit" if finite[tick] else "the state is not finite"

    def _check(self, q: np.ndarray, v: np.ndarray, times: np.ndarray) -> None:
        """Raise DivergenceError at the first logged tick whose state is non-finite or far past a limit."""
        first = self._first_bad(q, v)
        if first is not None:
            tick, why = first
            self._diverged(times[tick], q[tick], v[tick], why)

    def _result(self, plant: Robot, logs: _Logs, metadata: dict, member=...) -> SimulationResult:
        """One arm's result from the logs (``member``: its row in a batch's)."""
        controller = self.controller
        q_log, v_log, tau_log = logs.q[:, member], logs.v[:, member], logs.tau[:, member]
        sigma_log = None if logs.sigma is None else logs.sigma[:, member]
        if member is not ...:  # a member's own arrays, as a single run has them
            q_log, v_log, tau_log = q_log.copy(), v_log.copy(), tau_log.copy()
            sigma_log = None if sigma_log is None else sigma_log.copy()
        ref = logs.reference
        return build_result(
            plant,
            controller=controller.name,
            t=logs.times,
            q=q_log,
            v=v_log,
            reference=Reference(ref.q, ref.v, ref.a),
            tau=tau_log,
            sigma=sigma_log,
            effort_limit=controller.robot.effort_limit,
            control_period=self.control_period,
            plant_step=self.plant_step,
            integrator=self.integrator.value,
            wall_time_s=logs.wall_time if self._batch is None else logs.wall_time / self._batch,
            parameters=controller.parameters(),
            metadata=metadata,
        )

    def _diverged(self, t: float, q: np.ndarray, v: np.ndarray | None, why: str) -> None:
        """Raise DivergenceError naming the time, the joints (and, in a batch, the members)."""
        plant = self.plant
        with np.errstate(invalid="ignore"):
            q, v = np.atleast_2d(q), None if v is None else np.atleast_2d(v)
            bad = np.zeros((q.shape[0], plant.nv), dtype=bool) if v is None else ~np.isfinite(v)
            bad |= ~np.isfinite(q[:, plant.configuration_index])
            if self._bounded.size:
                position = q[:, self._bounded_q]
                bad[:, self._bounded] |= (position < self._far_lower) | (position > self._far_upper)
        joints = [plant.joint_names[i] for i in np.flatnonzero(bad.any(axis=0))] or list(plant.joint_names)
        where = ""
        if self._batch is not None:
            where = f" in batch member(s) {np.flatnonzero(bad.any(axis=1)).tolist() or list(range(self._batch))}"
        raise DivergenceError(f"simulation diverged at t={t:.4f} s{where} on joint(s) {joints}: {why}")


class BatchSimulation(Simulation):
    """Plants of one arm in lockstep under one controller and reference; :meth:`run` gives a result each.

    Each member's result is bit for bit what :class:`Simulation` gives for that plant alone
    (same controller settings, same reference, same options): the loop is the same, on arrays
    with a leading batch axis.

    Args:
        plants: the members: robots of one kinematic structure, or :class:`~scara_pin.plant.Plant`
            objects with the same effects switched on (their values may differ).
        controller: the controller (reset for the batch when the run starts).
        reference: the desired trajectory every member follows.
        metadata: facts saved with every result, or one dict per member.
        Others as for :class:`Simulation`; the initial state is every member's.

    Raises:
        InvalidArgument: no plants, plants of other arms, or plants with other effects on.
    """

    def __init__(
        self,
        plants: Sequence[Robot | Plant],
        controller: Controller,
        reference: Trajectory,
        *,
        duration: float,
        control_period: float = 1e-3,
        plant_substeps: int = 1,
        integrator: Integrator | str = Integrator.RK4,
        initial_position=None,
        initial_velocity=None,
        metadata: dict | Sequence[dict] | None = None,
        warnings: list[str] | None = None,
        allow_period_mismatch: bool = False,
    ) -> None:
        if isinstance(plants, (Robot, Plant)) or not isinstance(plants, Sequence) or not plants:
            raise InvalidArgument("plants must be a non-empty sequence of Robot or Plant objects")
        Integrator.parse(integrator)
        members = [_as_plant(plant, integrator, f"batch member {index}") for index, plant in enumerate(plants)]
        effects = Plant.stack(members)
        self._batch = effects.batch
        self._configure(effects, controller, reference, duration, control_period, plant_substeps)
        _check_period(controller, self.control_period, allow_period_mismatch)
        for index, member in enumerate(members):
            if member.robot.joint_names != self.plant.joint_names:
                raise InvalidArgument(f"batch member {index} has joints {list(member.robot.joint_names)}")
        q, v = _initial_state(self.plant, reference, initial_position, initial_velocity)
        self.initial_q = np.repeat(q[None], len(members), axis=0)
        self.initial_v = np.repeat(v[None], len(members), axis=0)
        self.members = members
        if metadata is None or isinstance(metadata, dict):
            dicts = [metadata] * len(members)
        elif isinstance(metadata, Sequence) and not isinstance(metadata, str):
            dicts = [_checked_metadata(m) for m in metadata]
        else:
            raise InvalidArgument(f"metadata must be a dict or one dict per plant, got {type(metadata).__name__}")
        if len(dicts) != len(members):
            raise InvalidArgument(f"metadata: {len(dicts)} dicts for {len(members)} plants")
        self.member_metadata = [_with_robot(m, member.robot) for m, member in zip(dicts, members, strict=True)]
        self.metadata = self.member_metadata[0]
        self.warnings = _checked_warnings(warnings)

    @property
    def batch(self) -> int:
        """The member count."""
        return int(self._batch or 0)

    def run(self) -> list[SimulationResult]:  # type: ignore[override]
        """Simulate every member; their results in order. ``wall_time_s`` is the batch's per member.

        Raises:
            DivergenceError: a member's state became non-finite or a joint went a whole range past
                its limit; the message names the member(s), the time and the joint(s).
        """
        logs = self._loop(self.initial_q, self.initial_v)
        return [
            self._result(member.robot, logs, metadata, member=index)
            for index, (member, metadata) in enumerate(zip(self.members, self.member_metadata, strict=True))
        ]


_CHECK_TICKS = 256
"""Ticks between the looks at the state (finite, within a joint range of its limits)."""


class _Rows:
    """A run's per-tick rows as the loop appends them (an append costs less than writing a row)."""

    def __init__(self, has_sigma: bool) -> None:
        self.q: list[np.ndarray] = []
        self.v: list[np.ndarray] = []
        self.tau: list[np.ndarray] = []
        self.sigma: list[np.ndarray] = []
        self.has_sigma = has_sigma


class _Logs:
    """The per-tick logs of one run or a batch: (ticks, [batch,] n) arrays."""

    def __init__(self, rows: _Rows, times: np.ndarray, reference: Reference, controller: Controller) -> None:
        self.q = np.array(rows.q)
        self.v = np.array(rows.v)
        self.tau = np.array(rows.tau)
        self.sigma = controller.sigma_history(rows.sigma) if rows.has_sigma else None
        self.times = times
        self.reference = reference
        self.wall_time = 0.0


def _checked_metadata(metadata) -> dict | None:
    if metadata is not None and not isinstance(metadata, dict):
        raise InvalidArgument(f"metadata must be a dict, got {type(metadata).__name__}")
    return metadata


def _checked_warnings(warnings) -> list[str]:
    if warnings is None:
        return []
    if isinstance(warnings, str) or not isinstance(warnings, Sequence) or not all(isinstance(w, str) for w in warnings):
        raise InvalidArgument(f"warnings must be a list of strings, got {warnings!r}")
    return list(warnings)


def _check_period(controller: Controller, control_period: float, allowed) -> None:
    """Refuse a law that predicts over one period (it has a ``control_period``) run at another."""
    if not isinstance(allowed, (bool, np.bool_)):
        raise InvalidArgument(f"allow_period_mismatch must be true or false, got {allowed!r}")
    told = getattr(controller, "control_period", None)
    if told is not None and not np.isclose(told, control_period, rtol=1e-9, atol=0.0) and not allowed:
        raise InvalidArgument(
            f"controller '{controller.name}' predicts over a control period of {told:g} s but the simulation "
            f"runs at {control_period:g} s: build it with control_period={control_period:g} "
            "(or pass allow_period_mismatch=True to study the mismatch)"
        )


def _as_plant(plant, integrator: Integrator | str, what: str) -> Plant:
    """``plant`` as a :class:`Plant`: a robot becomes its ideal plant with ``integrator``."""
    if isinstance(plant, Plant):
        return plant
    if not isinstance(plant, Robot):
        raise InvalidArgument(f"{what} must be a scara_pin Robot or Plant, got {type(plant).__name__}")
    return Plant(plant, integrator=integrator)


def _initial_state(plant: Robot, reference: Trajectory, position, velocity) -> tuple[np.ndarray, np.ndarray]:
    """The checked start ``(q, v)``: ``reference.start`` at rest unless given."""
    start = reference.start if position is None else position
    return plant.check_state(plant.configuration(start), np.zeros(plant.nv) if velocity is None else velocity)


def _with_robot(metadata: dict | None, plant: Robot) -> dict:
    out = dict(metadata or {})
    out.setdefault(
        "robot",
        {"spec": plant.name if plant.source == "generated" else plant.source, "locked_joints": plant.locked_joints},
    )
    return out


def tick_count(duration: float, control_period: float, plant: Robot, batch: int = 1) -> int:
    """Ticks of a run, refused when their logs cannot fit in this machine's memory."""
    ratio = duration / control_period
    if not math.isfinite(ratio) or ratio > 1e15:
        raise InvalidArgument(
            f"duration {duration} s at a control period of {control_period} s is {ratio:.3g} ticks: too many to run"
        )
    ticks = round(ratio)
    # q, v, tau, sigma, saturated and the sampled reference (q, v, a), float64 each.
    per_tick = 8 * (plant.nq + 4 * plant.nv) * batch + 8 * 3 * plant.nv
    needed = (ticks + 1) * per_tick
    available = physical_memory()
    if needed > 0.5 * available:
        raise InvalidArgument(
            f"duration {duration} s at a control period of {control_period} s is {ticks} ticks; their logs need "
            f"{needed / 2**30:.3g} GiB, more than half of this machine's {available / 2**30:.3g} GiB: "
            "shorten the run or lengthen the period"
        )
    return ticks


def physical_memory() -> float:
    """Bytes of physical memory (a large default where the system does not say)."""
    try:
        return float(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return 64.0 * 2**30


def simulate(plant: Robot, controller: Controller, reference: Trajectory, **options) -> SimulationResult:
    """Build a :class:`Simulation` and run it (options as for :class:`Simulation`)."""
    return Simulation(plant, controller, reference, **options).run()
