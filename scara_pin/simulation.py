"""Sampled-data closed loop: a controller at a fixed period with zero-order hold, a plant on ABA.

The controller runs every ``control_period`` and its torque is held constant until the next
tick (zero-order hold). Between ticks the plant, a :class:`~scara_pin.robot.Robot` that may
differ from the controller's model (``with_mass_scale``), is integrated by Pinocchio's ABA with
a fixed-step integrator: classical RK4 by default, ``plant_substeps`` steps per control period
(plant step = control_period / plant_substeps). Because the torque is constant over a tick, the
plant's right-hand side is smooth inside each step and RK4 keeps its fourth order.

Build and run are separate: a :class:`Simulation` can be inspected before :meth:`Simulation.run`.
"""

from __future__ import annotations

import math
import os
import time

import numpy as np

from .controllers import Controller
from .errors import DivergenceError, InvalidArgument
from .plant import Integrator, Plant
from .results import SimulationResult, limit_violations
from .robot import Requirement, Robot, is_real_number
from .trajectories import Reference, Trajectory

__all__ = ["Integrator", "Simulation", "simulate"]  # Integrator re-exported from .plant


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
    """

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
    ) -> None:
        if isinstance(plant, Plant):
            effects: Plant | None = plant
            plant = plant.robot
        else:
            effects = None
        plant.check_complete((Requirement.DYNAMICS,))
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
        self.integrator = Integrator.parse(integrator)
        self.n_ticks = _tick_count(float(duration), float(control_period), plant)
        self.plant = plant
        self.effects = effects if effects is not None else Plant(plant, integrator=self.integrator)
        self.integrator = self.effects.rigid_body.integrator  # a given Plant brings its own
        self.controller = controller
        self.reference = reference
        self.duration = float(duration)
        self.control_period = float(control_period)
        self.plant_substeps = int(plant_substeps)
        self.plant_step = self.control_period / self.plant_substeps
        start = reference.start if initial_position is None else initial_position
        velocity = np.zeros(plant.nv) if initial_velocity is None else initial_velocity
        self.initial_q, self.initial_v = plant.check_state(plant.configuration(start), velocity)
        self.metadata = dict(metadata or {})
        self.warnings = list(warnings or [])
        self.metadata.setdefault(
            "robot",
            {
                "spec": plant.name if plant.source == "generated" else plant.source,
                "locked_joints": plant.locked_joints,
            },
        )
        self._divergence_bounds()

    def _divergence_bounds(self) -> None:
        """Per bounded joint: a run ends once the joint is a whole joint range past a limit."""
        plant = self.plant
        self._bounded = plant.bounded_joints
        self._bounded_q = plant.configuration_index[self._bounded]
        span = plant.position_upper[self._bounded] - plant.position_lower[self._bounded]
        self._far_lower = plant.position_lower[self._bounded] - span
        self._far_upper = plant.position_upper[self._bounded] + span

    def __repr__(self) -> str:
        return (
            f"Simulation(plant={self.plant.name!r}, controller={self.controller.name!r}, duration={self.duration}, "
            f"control_period={self.control_period}, plant_step={self.plant_step}, integrator={self.integrator.value})"
        )

    def run(self) -> SimulationResult:
        """Simulate and return the result; the controller is reset first.

        Raises:
            DivergenceError: the state became non-finite or a joint went a whole range past its
                limit; the message names the time and the joint.
        """
        plant, controller = self.plant, self.controller
        controller.reset()
        n = self.n_ticks + 1
        times = np.arange(n) * self.control_period
        ref = self.reference.sample_many(times)
        nq, nv = plant.nq, plant.nv
        q_log = np.empty((n, nq))
        v_log = np.empty((n, nv))
        tau_log = np.empty((n, nv))
        has_sigma = controller.sigma is not None
        sigma_log = np.empty((n, nv))
        q, v = self.initial_q.copy(), self.initial_v.copy()
        h = self.plant_step
        substeps = self.plant_substeps
        continuous = plant.has_continuous
        step = self.effects.rigid_body.step
        bounded_q, far_lo, far_hi = self._bounded_q, self._far_lower, self._far_upper
        ref_q, ref_v, ref_a = ref.q, ref.v, ref.a
        effects = self.effects
        effects.reset(q)
        ideal = effects.ideal
        period = self.control_period
        wall_start = time.perf_counter()
        for k in range(n):
            q_log[k] = q
            v_log[k] = v
            if ideal:
                tau = controller.compute(times[k], q, v, Reference(ref_q[k], ref_v[k], ref_a[k]))
            else:
                measured_q, measured_v = effects.measure(q, v, period)
                tau = controller.compute(times[k], measured_q, measured_v, Reference(ref_q[k], ref_v[k], ref_a[k]))
            tau_log[k] = tau
            if has_sigma:
                sigma_log[k] = controller.sigma
            if k == n - 1:
                break
            if ideal:
                for _ in range(substeps):
                    q, v = step(q, v, tau, h)
            else:
                q, v = effects.advance(q, v, effects.delay(tau), period, substeps)
            if not math.isfinite(q.sum() + v.sum()):
                self._diverged(times[k + 1], q, v, "the state is not finite")
            if bounded_q.size:
                position = q[bounded_q]
                if (position < far_lo).any() or (position > far_hi).any():
                    self._diverged(times[k + 1], q, v, "a joint is a whole joint range past its limit")
        wall_time = time.perf_counter() - wall_start
        position = q_log if not continuous else self._unwrapped_coordinates(q_log, ref_q[0])
        return SimulationResult(
            robot=plant.name,
            controller=controller.name,
            joint_names=plant.joint_names,
            joint_kinds=tuple(k.value for k in plant.joint_kinds),
            t=times,
            q=q_log,
            position=position,
            v=v_log,
            reference=Reference(ref_q, ref_v, ref_a),
            tau=tau_log,
            saturated=np.abs(tau_log) >= controller.robot.effort_limit,
            sigma=sigma_log if has_sigma else None,
            effort_limit=np.array(controller.robot.effort_limit),
            control_period=self.control_period,
            plant_step=self.plant_step,
            integrator=self.integrator.value,
            wall_time_s=wall_time,
            parameters=controller.parameters(),
            metadata=self.metadata,
            joint_limit_violations=limit_violations(
                plant.joint_names, position, times, plant.position_lower, plant.position_upper
            ),
        )

    def _unwrapped_coordinates(self, q_log: np.ndarray, desired_start: np.ndarray) -> np.ndarray:
        """Joint coordinates over time, continuous joints unwrapped and on the reference's turn."""
        plant = self.plant
        position = np.array([plant.coordinates(row) for row in q_log])
        for j in plant.continuous_joints:
            angle = np.unwrap(position[:, j])
            turns = np.round((desired_start[j] - angle[0]) / (2 * np.pi))
            position[:, j] = angle + 2 * np.pi * turns
        return position

    def _diverged(self, t: float, q: np.ndarray, v: np.ndarray, why: str) -> None:
        plant = self.plant
        with np.errstate(invalid="ignore"):
            bad = ~np.isfinite(v)
            if plant.has_continuous:
                bad |= ~np.isfinite(q[plant.configuration_index])
            else:
                bad |= ~np.isfinite(q)
            if self._bounded.size:
                position = q[self._bounded_q]
                bad[self._bounded] |= (position < self._far_lower) | (position > self._far_upper)
        joints = [plant.joint_names[i] for i in np.flatnonzero(bad)] or list(plant.joint_names)
        raise DivergenceError(f"simulation diverged at t={t:.4f} s on joint(s) {joints}: {why}")


def _tick_count(duration: float, control_period: float, plant: Robot) -> int:
    """Ticks of a run, refused when their logs cannot fit in this machine's memory."""
    ratio = duration / control_period
    if not math.isfinite(ratio) or ratio > 1e15:
        raise InvalidArgument(
            f"duration {duration} s at a control period of {control_period} s is {ratio:.3g} ticks: too many to run"
        )
    ticks = round(ratio)
    # q, v, tau, sigma, saturated and the sampled reference (q, v, a), float64 each.
    per_tick = 8 * (plant.nq + 7 * plant.nv)
    needed = (ticks + 1) * per_tick
    available = _physical_memory()
    if needed > 0.5 * available:
        raise InvalidArgument(
            f"duration {duration} s at a control period of {control_period} s is {ticks} ticks; their logs need "
            f"{needed / 2**30:.3g} GiB, more than half of this machine's {available / 2**30:.3g} GiB: "
            "shorten the run or lengthen the period"
        )
    return ticks


def _physical_memory() -> float:
    """Bytes of physical memory (a large default where the system does not say)."""
    try:
        return float(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return 64.0 * 2**30


def simulate(plant: Robot, controller: Controller, reference: Trajectory, **options) -> SimulationResult:
    """Build a :class:`Simulation` and run it (options as for :class:`Simulation`)."""
    return Simulation(plant, controller, reference, **options).run()
