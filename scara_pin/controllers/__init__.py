"""Controllers behind one interface: ``compute(t, q, v, ref) -> tau`` and ``reset()``."""

from .base import Controller, per_joint_gain
from .computed_torque import ComputedTorqueController
from .pd import PDController, PDGravityController
from .pid import PIDController
from .sliding_mode import EquivalentControlSlidingMode, SlidingModeController

CONTROLLERS = {
    "vs": SlidingModeController,
    "vs-eq": EquivalentControlSlidingMode,
    "pd": PDController,
    "pid": PIDController,
    "pdg": PDGravityController,
    "ct": ComputedTorqueController,
}
"""Controller classes by the name the CLI and scenario files use."""

__all__ = [
    "CONTROLLERS",
    "ComputedTorqueController",
    "Controller",
    "EquivalentControlSlidingMode",
    "PDController",
    "PDGravityController",
    "PIDController",
    "SlidingModeController",
    "per_joint_gain",
]
