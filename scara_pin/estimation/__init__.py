"""Velocity from positions: the estimators a loop uses when its drive reports positions only.

The simulated plant's encoder uses the same objects (:class:`~scara_pin.plant.Encoder`), so a
simulation estimates as the robot will. Each estimator has one call, ``update(position, dt) ->
velocity``, after ``reset(position)`` (:class:`VelocityEstimator`).
"""

from typing import Any

from ..errors import InvalidArgument
from ..robot import Robot
from .base import VelocityEstimator, per_joint
from .difference import FilteredDifference
from .kalman import ConstantAccelerationKalman
from .levant import LEVANT_GAINS, LevantDifferentiator, acceleration_bound
from .quality import EstimateQuality, estimate_quality

ESTIMATORS: dict[str, type[VelocityEstimator]] = {
    cls.name: cls for cls in (FilteredDifference, LevantDifferentiator, ConstantAccelerationKalman)
}
"""The registry: estimator classes by the name scenario files and the CLI use."""


def estimator_for(robot: Robot, name: str, **parameters: Any) -> VelocityEstimator:
    """The estimator ``name`` (:data:`ESTIMATORS`) for ``robot``'s joints, with ``parameters``.

    Raises:
        InvalidArgument: an unknown name (the message lists the known ones) or bad parameters.
    """
    try:
        cls = ESTIMATORS[name]
    except (KeyError, TypeError):
        raise InvalidArgument(f"unknown velocity estimator {name!r}; known: {', '.join(ESTIMATORS)}") from None
    try:
        return cls.for_robot(robot, **parameters)
    except TypeError as exc:  # an unknown parameter name
        raise InvalidArgument(f"velocity estimator {name!r}: {exc}") from None


__all__ = [
    "ESTIMATORS",
    "LEVANT_GAINS",
    "ConstantAccelerationKalman",
    "EstimateQuality",
    "FilteredDifference",
    "LevantDifferentiator",
    "VelocityEstimator",
    "acceleration_bound",
    "estimate_quality",
    "estimator_for",
    "per_joint",
]
