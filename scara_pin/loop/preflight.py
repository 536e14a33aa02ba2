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
from ..trajectories import Trajectory

__all__ = ["CHATTER_SWINGS_PER_SECOND", "HardwareWarning", "chatter_rate", "preflight"]

CHATTER_SWINGS_PER_SECOND = 2.0
"""A law chatters when its torque's total variation on the ideal plant exceeds this many full
effort ranges (``2 x effort limit``) per second on some joint. The paper's ``vs`` at 1 ms: 51 on
joint 1; ``vs-implicit`` with the same gains: 0.03."""

CHATTERING_FREE = ("vs-implicit", "sta")


class HardwareWarning(UserWarning):
    """A finding of :func:`preflight`: the run may go ahead, but the user should know."""


def chatter_rate(controller: Controller, reference: Trajectory, control_period: float) -> np.ndarray:
    """Full effort ranges per second the law's torque sweeps on its own model, per joint.

    The law runs on the ideal plant (its own model, exact sensors) over the reference and a tenth
    of it held at the goal; the rate is ``TV(u) / (2 effort_limit duration)``.
    """
    from ..simulation import Simulation  # the loop sits downstream of the simulator

    robot = controller.robot
    duration = max(reference.duration * 1.1, 10 * control_period)
    result = Simulation(robot, controller, reference, duration=duration, control_period=control_period).run()
    controller.reset()
    variation = np.abs(np.diff(result.tau, axis=0)).sum(axis=0)
    return variation / (2.0 * np.asarray(robot.effort_limit) * duration)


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
    parameters = controller.parameters()
    if "switching_gain" in parameters:
        u0 = np.asarray(parameters["switching_gain"], dtype=float)
        limit = np.asarray(robot.effort_limit)
        for i in np.flatnonzero(u0 > limit):
            findings.append(
                f"{controller.name}: joint {robot.joint_names[i]}'s switching gain {u0[i]:.4g} is above its effort "
                f"limit {limit[i]:.4g}: the drive clamps it, so the law is not the one its gains say"
            )
    rate = chatter_rate(controller, reference, control_period)
    worst = int(np.argmax(rate))
    if rate[worst] > CHATTER_SWINGS_PER_SECOND:
        alternatives = ", ".join(name for name in CHATTERING_FREE if name != controller.name)
        findings.append(
            f"{controller.name} chatters at a control period of {control_period * 1e3:.3g} ms: on its own model its "
            f"torque sweeps {rate[worst]:.3g} full effort ranges a second on joint {robot.joint_names[worst]} "
            f"(above {CHATTER_SWINGS_PER_SECOND:g}); before a real arm, use {alternatives} (chattering-free at this "
            "period), widen the boundary layer, or add a scara_pin.safety.TorqueRateLimit"
        )
    return findings
