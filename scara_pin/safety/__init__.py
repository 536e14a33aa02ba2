"""Safety between the law's torque and the drive: guards that trip, a safe state that holds.

Each guard (:class:`Guard`) checks one condition of one tick (:class:`TickView`) and returns a
:class:`Trip` (a value: guard, reason, joint, time) or None. The control loop
(:class:`scara_pin.loop.ControlLoop`) runs them in order after the law; the first trip puts it in
its :class:`SafeState` for good: it never resumes on its own. The position guard and the braking
safe state read one :class:`Braking` model: the guard trips where the stop it predicts still fits,
and the safe state stops the arm there.
"""

from .base import Guard, TickView, Trip
from .braking import Braking, BrakingPlan
from .defaults import GUARDS, default_guards
from .limits import PositionGuard, VelocityGuard
from .safe_state import SafeCommand, SafeState
from .torque_rate import TorqueRateLimit
from .tracking import TrackingGuard, tracking_tolerance
from .watchdog import FiniteGuard, StaleStateGuard

__all__ = [
    "GUARDS",
    "Braking",
    "BrakingPlan",
    "FiniteGuard",
    "Guard",
    "PositionGuard",
    "SafeCommand",
    "SafeState",
    "StaleStateGuard",
    "TickView",
    "TorqueRateLimit",
    "TrackingGuard",
    "Trip",
    "VelocityGuard",
    "default_guards",
    "tracking_tolerance",
]
