"""The tracking-error fault: the arm is not where the law was told to keep it."""

from __future__ import annotations

import numpy as np

from ..controllers import Controller
from ..controllers.base import per_joint_gain
from ..errors import InvalidGain
from ..robot import JointKind, Robot
from ..trajectories import Trajectory
from .base import Guard, TickView, Trip

__all__ = ["TrackingGuard", "tracking_tolerance"]

TOLERANCE_LAYER_FACTOR = 10.0
"""The default fault bound is this many times a sliding-mode law's own bound ``eps / k1``."""
TOLERANCE_SPAN_FRACTION = 0.1
"""... or this fraction of the joint's travel in the move, whichever is larger."""
TOLERANCE_FLOOR = {JointKind.PRISMATIC: 0.005}
"""... and never below 0.02 rad (5 mm on prismatic joints)."""
_REVOLUTE_FLOOR = 0.02


def tracking_tolerance(controller: Controller, reference: Trajectory, samples: int = 200) -> np.ndarray:
    """The default tracking-error fault bound per joint [rad or m] for ``controller`` on ``reference``.

    The largest of: ``10 eps / k1`` for laws with a boundary layer ``eps > 0`` (inside its layer a
    sliding-mode law keeps ``|e| <= eps / k1``, so ten times that is a fault, not a transient);
    10 % of the joint's travel in the move (the largest ``|q_d(t) - q_d(0)|``); 0.02 rad (5 mm).
    """
    robot = controller.robot
    times = np.linspace(0.0, reference.duration, samples)
    desired = reference.sample_many(times).q
    span = np.abs(desired - desired[0]).max(axis=0)
    floor = np.array([TOLERANCE_FLOOR.get(kind, _REVOLUTE_FLOOR) for kind in robot.joint_kinds])
    tolerance = np.maximum(TOLERANCE_SPAN_FRACTION * span, floor)
    parameters = controller.parameters()
    if "boundary_layer" in parameters and "k1" in parameters:
        layer = np.asarray(parameters["boundary_layer"], dtype=float) / np.asarray(parameters["k1"], dtype=float)
        tolerance = np.maximum(tolerance, TOLERANCE_LAYER_FACTOR * layer)
    return tolerance


class TrackingGuard(Guard):
    """Trips when a joint's position error exceeds its bound.

    Args:
        robot: the controller's model (continuous joints' errors are wrapped).
        tolerance: the bound per joint (or one for all), > 0 [rad or m]; see :func:`tracking_tolerance`.
    """

    name = "tracking"

    def __init__(self, robot: Robot, tolerance) -> None:
        try:
            self.tolerance = per_joint_gain("tracking tolerance", tolerance, robot.nv)
        except InvalidGain as exc:
            raise InvalidGain(str(exc).replace("gain tracking tolerance", "tracking tolerance")) from None
        self._robot = robot

    def check(self, tick: TickView) -> Trip | None:
        """The trip this tick causes, if any (see :meth:`Guard.check`)."""
        if not tick.fresh:
            return None
        error = self._robot.position_error(tick.q, tick.reference.q)
        over = np.abs(error) > self.tolerance
        if not over.any():
            return None
        i = int(np.flatnonzero(over)[0])
        return Trip(
            self.name,
            f"position error {error[i]:.4g} exceeds {self.tolerance[i]:.4g}",
            self._robot.joint_names[i],
            tick.t,
            float(error[i]),
            float(self.tolerance[i]),
        )

    def describe(self) -> str:
        """One line for the pre-run summary."""
        return f"tracking: position error within {np.array2string(self.tolerance, precision=3)}"
