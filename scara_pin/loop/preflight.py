"""What a hardware user must hear before the first run of a law on a real arm.

:func:`preflight` checks a controller, its reference and the loop's period before the loop runs:

* a law that predicts over its own tick (``vs-implicit``, ``sta``: they take ``control_period``)
  told another period than the loop's is refused unless the user allows it;
* a switching gain above the effort limit is named (the drive would clamp it: the law is not the
  one its gains say);
* a law whose torque chatters on its own model (the ideal plant, no friction, no noise) is named
  with the chattering-free laws: the paper's ``vs`` at 1 ms switches between +-u0 every tick for
  the first 0.67 s of its move, which no gearbox should be asked to take.
"""

from __future__ import annotations

import numpy as np

from ..controllers import Controller
from ..errors import InvalidArgument
from ..plant import PlantSpec
from ..simulation import Simulation
from ..trajectories import Trajectory

__all__ = [
    "CHATTER_SWINGS_PER_SECOND",
    "HardwareWarning",
    "chatter_rate",
    "chattering_finding",
    "preflight",
    "switching_gain_findings",
    "torque_sweep_rate",
]

CHATTER_SWINGS_PER_SECOND = 2.0
"""A law chatters when its torque's total variation on the ideal plant exceeds this many full
effort ranges (``2 x effort limit``) per second on some joint. The paper's ``vs`` at 1 ms: 51 on
joint 1; ``vs-implicit`` with the same gains: 0.03."""

CHATTERING_FREE = ("vs-implicit", "sta")


class HardwareWarning(UserWarning):
    """A finding of :func:`preflight`: the run may go ahead, but the user should know."""


def chatter_rate(controller: Controller, reference: Trajectory, control_period: float) -> np.ndarray:
    """Full effort ranges per second the law's torque sweeps on its own model, per joint.

    The law runs on the ideal plant (its own model, exact sensors, and the computation delay the law
    is told of) over the reference and a tenth of it held at the goal; see :func:`torque_sweep_rate`.
    """
    robot = controller.robot
    duration = max(reference.duration * 1.1, 10 * control_period)
    # A law told of a computation delay (vs-implicit's delay_ticks) predicts over it: its own
    # model then includes that delay.
    plant = PlantSpec(delay_ticks=int(getattr(controller, "delay_ticks", 0))).build(robot)
    # Run at the period asked for: whether the law may run at it is preflight's to decide.
    result = Simulation(
        plant, controller, reference, duration=duration, control_period=control_period, allow_period_mismatch=True
    ).run()
    controller.reset()
    return torque_sweep_rate(result.tau, robot.effort_limit, result.sim_time_s)


def torque_sweep_rate(tau: np.ndarray, effort_limit, duration: float) -> np.ndarray:
    """``TV(u) / (2 effort_limit duration)`` per joint: full effort ranges a second of a torque log (ticks x nv)."""
    variation = np.abs(np.diff(tau, axis=0)).sum(axis=0)
    return variation / (2.0 * np.asarray(effort_limit, dtype=float) * duration)


def chattering_finding(
    controller_name: str, rate: np.ndarray, joint_names, control_period: float, where: str = "on its own model"
) -> str | None:
    """The warning for a law whose torque sweeps ``rate`` (per joint) effort ranges a second ``where``, or None."""
    worst = int(np.argmax(rate))
    if rate[worst] <= CHATTER_SWINGS_PER_SECOND:
        return None
    alternatives = ", ".join(name for name in CHATTERING_FREE if name != controller_name)
    return (
        f"{controller_name} chatters at a control period of {control_period * 1e3:.3g} ms: {where} its "
        f"torque sweeps {rate[worst]:.3g} full effort ranges a second on joint {joint_names[worst]} "
        f"(above {CHATTER_SWINGS_PER_SECOND:g}); before a real arm, use {alternatives} (chattering-free at this "
        "period), widen the boundary layer, or add a scara_pin.safety.TorqueRateLimit"
    )


def switching_gain_findings(controller: Controller) -> list[str]:
    """Joints whose switching gain ``u0`` is above the effort limit (the torque is clamped: not the law's)."""
    parameters = controller.parameters()
    if "switching_gain" not in parameters:
        return []
    robot = controller.robot
    u0 = np.asarray(parameters["switching_gain"], dtype=float)
    limit = np.asarray(robot.effort_limit)
    return [
        f"{controller.name}: joint {robot.joint_names[i]}'s switching gain {u0[i]:.4g} is above its effort "
        f"limit {limit[i]:.4g}: the drive clamps it, so the law is not the one its gains say"
        for i in np.flatnonzero(u0 > limit)
    ]


def preflight(
    controller: Controller, reference: Trajectory, control_period: float, allow_period_mismatch: bool = False
) -> list[str]:
    """The findings for a run of ``controller`` on ``reference`` at ``control_period`` [s].

    Raises:
        InvalidArgument: the law assumes another control period (unless ``allow_period_mismatch``).
    """
    robot = controller.robot
    findings = []
    assumed = getattr(controller, "control_period", None)
    if assumed is not None and not np.isclose(assumed, control_period, rtol=1e-9, atol=0.0):
        message = (
            f"{controller.name} predicts over a control period of {assumed} s but the loop runs at {control_period} s"
        )
        if not allow_period_mismatch:
            raise InvalidArgument(f"{message}: build it with control_period={control_period}, or allow the mismatch")
        findings.append(message)
    findings += switching_gain_findings(controller)
    rate = chatter_rate(controller, reference, control_period)
    finding = chattering_finding(controller.name, rate, robot.joint_names, control_period)
    if finding is not None:
        findings.append(finding)
    return findings
