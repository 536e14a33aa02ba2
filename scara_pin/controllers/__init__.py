"""Controllers behind one interface: ``compute(t, q, v, ref) -> tau`` and ``reset()``."""

from .base import Controller, Gain, per_joint_gain
from .computed_torque import ComputedTorqueController
from .implicit import ImplicitSlidingMode
from .pd import PDController, PDGravityController
from .pid import PIDController
from .sliding_mode import EquivalentControlSlidingMode, SlidingModeController
from .super_twisting import SuperTwistingController

CONTROLLERS: dict[str, type[Controller]] = {
    cls.name: cls
    for cls in (
        SlidingModeController,
        ImplicitSlidingMode,
        EquivalentControlSlidingMode,
        SuperTwistingController,
        PDController,
        PIDController,
        PDGravityController,
        ComputedTorqueController,
    )
}
"""The registry: controller classes by the name the CLI and scenario files use. Each class
declares its gains (:attr:`Controller.gains`); everything else reads them from here."""

__all__ = [
    "CONTROLLERS",
    "ComputedTorqueController",
    "Controller",
    "EquivalentControlSlidingMode",
    "Gain",
    "ImplicitSlidingMode",
    "PDController",
    "PDGravityController",
    "PIDController",
    "SlidingModeController",
    "SuperTwistingController",
    "per_joint_gain",
]
