"""A scenario: everything that defines a run (robot, reference, controller, plant, periods).

The package, upstream first: ``checks`` (each value's type and range), ``reference`` (the
reference spec, its defaults and its plan), ``building`` (controller, findings, simulation, loop,
batch), ``model`` (the :class:`Scenario` dataclass), ``files`` (plain data and TOML files).
"""

from .building import build_batch
from .files import SHIPPED_SCENARIOS, load_scenario, scenario_from_dict, shipped_scenarios
from .model import GAIN_NAMES, Scenario
from .reference import (
    DEFAULT_ACCELERATION_RATE,
    DEFAULT_JERK_RATE,
    DEFAULT_SPEED_FRACTION,
    DEFAULT_TRAVEL_FRACTION,
    TRAJECTORY_KINDS,
    ReferencePlan,
    ReferenceSpec,
    default_reference,
)

__all__ = [
    "DEFAULT_ACCELERATION_RATE",
    "DEFAULT_JERK_RATE",
    "DEFAULT_SPEED_FRACTION",
    "DEFAULT_TRAVEL_FRACTION",
    "GAIN_NAMES",
    "SHIPPED_SCENARIOS",
    "TRAJECTORY_KINDS",
    "ReferencePlan",
    "ReferenceSpec",
    "Scenario",
    "build_batch",
    "default_reference",
    "load_scenario",
    "scenario_from_dict",
    "shipped_scenarios",
]
