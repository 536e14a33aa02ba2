"""A grid of scenarios: controllers x plant mass scales, on one robot, move and plant preset.

Every cell is the same scenario but for the controller (with its default gains, or the base
scenario's gains for the base scenario's own controller) and the plant's mass scale; the model in
the controller stays nominal. Rows carry ``controller``, ``mass_scale``, ``plant`` and the metric
keys of ``simulate --json``.
"""

from __future__ import annotations

import concurrent.futures
from collections.abc import Sequence
from typing import Any

from ..controllers import CONTROLLERS
from ..errors import InvalidArgument
from ..robot import is_real_number
from ..scenario import Scenario
from .runner import map_tasks, run_scenario

__all__ = ["compare", "grid"]


def grid(base: Scenario, controllers: Sequence[str], mass_scales: Sequence[float]) -> list[Scenario]:
    """The scenarios of the grid, controller-major.

    Raises:
        InvalidArgument: an unknown controller or a mass scale that is not a number > 0.
    """
    unknown = [name for name in controllers if name not in CONTROLLERS]
    if unknown or not controllers:
        raise InvalidArgument(f"unknown controllers {unknown}; known: {', '.join(CONTROLLERS)}")
    bad = [m for m in mass_scales if not (is_real_number(m) and m > 0)]
    if bad or not mass_scales:
        raise InvalidArgument(f"mass scales must be numbers > 0, got {list(mass_scales)}")
    cells = []
    for controller in controllers:
        for mass in mass_scales:
            cells.append(base.with_controller(controller, mass_scale=float(mass)))
    return cells


def compare(
    base: Scenario,
    controllers: Sequence[str],
    mass_scales: Sequence[float],
    executor: concurrent.futures.Executor | None = None,
) -> list[dict[str, Any]]:
    """Run the grid; one row per cell, in the grid's order."""
    cells = grid(base, controllers, mass_scales)
    rows = map_tasks(run_scenario, [cell.as_dict() for cell in cells], executor)
    plant = base.plant.get("preset", "ideal") + (" (changed)" if set(base.plant) - {"preset"} else "")
    return [
        {"controller": cell.controller, "mass_scale": cell.mass_scale, "plant": plant, **row}
        for cell, row in zip(cells, rows, strict=True)
    ]
