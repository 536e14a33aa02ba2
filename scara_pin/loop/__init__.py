"""One control loop for simulation and hardware: drivers, the guarded tick, the pre-run checks."""

from .control_loop import ControlLoop, LoopResult, Pacing
from .driver import Driver, Measurement, SimulatedDriver
from .preflight import (
    CHATTER_SWINGS_PER_SECOND,
    HardwareWarning,
    chatter_rate,
    chattering_finding,
    preflight,
    switching_gain_findings,
    torque_sweep_rate,
)

__all__ = [
    "CHATTER_SWINGS_PER_SECOND",
    "ControlLoop",
    "Driver",
    "HardwareWarning",
    "LoopResult",
    "Measurement",
    "Pacing",
    "SimulatedDriver",
    "chatter_rate",
    "chattering_finding",
    "preflight",
    "switching_gain_findings",
    "torque_sweep_rate",
]
