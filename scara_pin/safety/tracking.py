"""The tracking-error fault: the arm is not where the law was told to keep it."""

from __future__ import annotations

import numpy as np

from ..controllers import Controller
from ..controllers.base import per_joint_gain
from ..errors import InvalidGain
from ..robot import JointKind, Robot
from ..trajectories import Trajectory
from ..tuning import tracking_tolerance as promised_tolerance
from .base import Guard, TickView, Trip

__all__ = ["TrackingGuard", "tracking_tolerance"]

TOLERANCE_LAYER_FACTOR = 10.0
"""The default fault bound is this many times the tolerance the law's gains promise."""
TOLERANCE_SPAN_FRACTION = 0.1
"""... or this fraction of the joint's travel in the move, whichever is larger."""
TOLERANCE_FLOOR = {JointKind.PRISMATIC: 0.005}
"""... and never below 0.02 rad (5 mm on prismatic joints)."""
_REVOLUTE_FLOOR = 0.02


def tracking_tolerance(
    controller: Controller, reference: Trajectory, control_period: float = 1e-3, samples: int = 200
) -> np.ndarray:
    """The default tracking-error fault bound per joint [rad or m] for ``controller`` on ``reference``.

    The largest of: ten times the tolerance the law's gains promise
    (:func:`scara_pin.tuning.tracking_tolerance`: a sliding-mode law's layer bound, ``eps / k1`` for
    ``vs``; none for the classical laws), so that a fault is not a transient; 10 % of the joint's
    travel in the move (the largest ``|q_d(t) - q_d(0)|``); 0.02 rad (5 mm).
    """
    robot = controller.robot
    times = np.linspace(0.0, reference.duration, samples)
    desired = reference.sample_many(times).q
    span = np.abs(desired - desired[0]).max(axis=0)
    floor = np.array([TOLERANCE_FLOOR.get(kind, _REVOLUTE_FLOOR) for kind in robot.joint_kinds])
    tolerance = np.maximum(TOLERANCE_SPAN_FRACTION * span, floor)
    period = getattr(controller, "control_period", control_period)  # a law's own, where it has one
    promised = promised_tolerance(controller.name, robot, reference, controller.parameters(), period)
    if promised is not None:
        tolerance = np.maximum(tolerance, TOLERANCE_LAYER_FACTOR * promised)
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
